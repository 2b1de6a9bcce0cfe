//! Finding a robot description by name or path.

use std::path::Path;

use anyhow::{Context, bail};
use delta_core::robot::RobotDescription;

/// The file a description comes from, for tools that write it back: the path itself, or the file
/// in `assets/robots/` (here or in the checkout this binary was built from) for a name.
pub fn file(spec: &str) -> anyhow::Result<std::path::PathBuf> {
    let path = Path::new(spec);
    if spec.ends_with(".toml") || spec.contains(std::path::MAIN_SEPARATOR) || path.is_file() {
        return Ok(path.to_owned());
    }
    for dir in [
        Path::new("assets/robots").to_owned(),
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/robots"),
    ] {
        let candidate = dir.join(format!("{spec}.toml"));
        if candidate.is_file() {
            return Ok(candidate);
        }
    }
    bail!("no file for robot `{spec}`: give the path of its TOML")
}

/// Loads `spec`: a path to a TOML file, or the name of a built-in robot or of a file in
/// `assets/robots/`.
pub fn load(spec: &str) -> anyhow::Result<RobotDescription> {
    let path = Path::new(spec);
    let looks_like_path = spec.ends_with(".toml") || spec.contains(std::path::MAIN_SEPARATOR);
    if looks_like_path || path.is_file() {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read robot description {spec}"))?;
        return RobotDescription::from_toml(&text).with_context(|| format!("in {spec}"));
    }
    let asset = Path::new("assets/robots").join(format!("{spec}.toml"));
    if asset.is_file() {
        let text = std::fs::read_to_string(&asset)
            .with_context(|| format!("cannot read {}", asset.display()))?;
        return RobotDescription::from_toml(&text)
            .with_context(|| format!("in {}", asset.display()));
    }
    match RobotDescription::builtin(spec) {
        Some(robot) => Ok(robot?),
        None => {
            let known: Vec<_> = RobotDescription::builtin_names().collect();
            bail!(
                "unknown robot `{spec}`: not a file, and not a built-in robot ({})",
                known.join(", ")
            )
        }
    }
}

//! The robots that ship with delta-teleop, and the one way to find a robot description: by the
//! name of a shipped robot, or by the path of a TOML file.
//!
//! Every program that takes `--robot` (the server, its tools, the app's `--snapshot`) resolves it
//! here, so a name means the same robot everywhere. The shipped descriptions are compiled in from
//! `assets/robots/*.toml`, so a name works from any directory; a path is read from the file system.
//! That reading is why this is a crate of its own: `delta-core` does no I/O, and the app may not
//! depend on the server.
//!
//! ```
//! let robot = delta_assets::resolve("vca-delta").expect("shipped");
//! assert_eq!(robot.name, "vca-delta");
//! let unknown = delta_assets::resolve("no-such-robot").expect_err("not shipped");
//! assert!(unknown.to_string().contains("vca-delta"), "names the shipped robots");
//! ```

use std::path::{Path, PathBuf};

use delta_core::robot::{DescriptionError, RobotDescription};

/// The robot used when none is named: the VCA paper's delta.
pub const DEFAULT: &str = "vca-delta";

/// The shipped robots: name, and the text of `assets/robots/NAME.toml`.
const SHIPPED: &[(&str, &str)] = &[
    ("vca-delta", include_str!("../robots/vca-delta.toml")),
    ("haptic-delta", include_str!("../robots/haptic-delta.toml")),
];

/// The force-feedback paper's robot: geared DC motors and a platform force sensor.
pub const HAPTIC: &str = "haptic-delta";

/// Why no description came out of a name or path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AssetError {
    /// The file could not be read.
    #[error("cannot read robot description {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The text is not a valid description.
    #[error("invalid robot description {origin}")]
    Invalid {
        /// The file's path, or the shipped robot's name.
        origin: String,
        /// What is wrong, naming the field.
        #[source]
        source: DescriptionError,
    },
    /// Neither a file nor a shipped robot.
    #[error(
        "unknown robot `{name}`: not a file, and not a shipped robot ({}); give a shipped name or the path of a .toml file",
        shipped.join(", ")
    )]
    Unknown {
        /// What was asked for.
        name: String,
        /// The shipped robots' names.
        shipped: Vec<&'static str>,
    },
    /// A shipped robot whose source file is not where this build found it (a binary moved away
    /// from its checkout): there is no file to write to.
    #[error(
        "shipped robot `{name}` has no source file at {} (is this binary still in its checkout?); give the path of a .toml file",
        path.display()
    )]
    NoSourceFile {
        /// The shipped robot's name.
        name: String,
        /// Where its file was when this was built.
        path: PathBuf,
    },
}

/// The names of the shipped robots.
pub fn shipped_names() -> impl Iterator<Item = &'static str> {
    SHIPPED.iter().map(|(name, _)| *name)
}

/// The shipped robot called `name`, if there is one.
pub fn shipped(name: &str) -> Option<Result<RobotDescription, AssetError>> {
    SHIPPED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(n, text)| parse(text, n))
}

/// The description `name_or_path` stands for.
///
/// Anything that looks like a path (it ends in `.toml` or contains a path separator) is read as a
/// file. Otherwise a shipped robot's name wins; failing that, an existing file of that name is read.
/// Anything else is [`AssetError::Unknown`], which lists the shipped names.
pub fn resolve(name_or_path: &str) -> Result<RobotDescription, AssetError> {
    resolve_with_text(name_or_path).map(|(robot, _)| robot)
}

/// [`resolve`], with the TOML text it was read from (its comments and layout kept): what a
/// recording carries so that it replays the robot it was made with.
pub fn resolve_with_text(name_or_path: &str) -> Result<(RobotDescription, String), AssetError> {
    if looks_like_path(name_or_path) {
        return read(Path::new(name_or_path));
    }
    if let Some((name, text)) = SHIPPED.iter().find(|(n, _)| *n == name_or_path) {
        return parse(text, name).map(|robot| (robot, (*text).to_owned()));
    }
    let path = Path::new(name_or_path);
    if path.is_file() {
        return read(path);
    }
    Err(AssetError::Unknown {
        name: name_or_path.to_owned(),
        shipped: shipped_names().collect(),
    })
}

/// The file `name_or_path` is read from, for a tool that writes the description back (`tune
/// --write`): a path is itself; a shipped robot's name is its TOML in the checkout this crate was
/// built from.
pub fn source_file(name_or_path: &str) -> Result<PathBuf, AssetError> {
    if looks_like_path(name_or_path) {
        return Ok(PathBuf::from(name_or_path));
    }
    if shipped(name_or_path).is_some() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("robots")
            .join(format!("{name_or_path}.toml"));
        return if path.is_file() {
            Ok(path)
        } else {
            Err(AssetError::NoSourceFile {
                name: name_or_path.to_owned(),
                path,
            })
        };
    }
    let path = Path::new(name_or_path);
    if path.is_file() {
        return Ok(path.to_owned());
    }
    Err(AssetError::Unknown {
        name: name_or_path.to_owned(),
        shipped: shipped_names().collect(),
    })
}

fn looks_like_path(spec: &str) -> bool {
    spec.ends_with(".toml") || spec.contains('/') || spec.contains(std::path::MAIN_SEPARATOR)
}

fn read(path: &Path) -> Result<(RobotDescription, String), AssetError> {
    let text = std::fs::read_to_string(path).map_err(|source| AssetError::Read {
        path: path.to_owned(),
        source,
    })?;
    parse(&text, &path.display().to_string()).map(|robot| (robot, text))
}

fn parse(text: &str, origin: &str) -> Result<RobotDescription, AssetError> {
    RobotDescription::from_toml(text).map_err(|source| AssetError::Invalid {
        origin: origin.to_owned(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use std::error::Error as _;

    use super::*;

    fn temp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("delta-assets-{}-{name}", std::process::id()))
    }

    #[test]
    fn every_shipped_robot_loads_and_matches_its_file() {
        for name in shipped_names() {
            let robot = resolve(name).expect("shipped robot loads");
            assert_eq!(robot.name, name);
            let file = source_file(name).expect("source file in this checkout");
            assert_eq!(resolve(file.to_str().expect("utf-8")).expect("file"), robot);
            let (again, text) = resolve_with_text(name).expect("with its text");
            assert_eq!(again, robot);
            assert_eq!(
                RobotDescription::from_toml(&text).expect("the text loads"),
                robot
            );
        }
        assert_eq!(shipped_names().collect::<Vec<_>>(), [DEFAULT, HAPTIC]);
        assert_eq!(
            resolve(DEFAULT).expect("default"),
            RobotDescription::vca_delta(),
            "delta-core's built-in robot for tests is the shipped one"
        );
        assert_eq!(
            resolve(HAPTIC).expect("haptic"),
            RobotDescription::haptic_delta(),
            "and so is its haptic one"
        );
    }

    #[test]
    fn a_path_is_read_and_its_faults_name_the_file_and_field() {
        let good = temp("good.toml");
        std::fs::write(&good, SHIPPED[0].1).expect("write");
        assert_eq!(
            resolve(good.to_str().expect("utf-8")).expect("read").name,
            "vca-delta"
        );
        let bad = temp("bad.toml");
        std::fs::write(&bad, SHIPPED[0].1.replace("l2 = 0.200", "l2 = 0.050")).expect("write");
        let e = resolve(bad.to_str().expect("utf-8")).expect_err("too short");
        assert!(matches!(&e, AssetError::Invalid { origin, .. } if origin.contains("bad.toml")));
        let field = e
            .source()
            .and_then(|s| s.downcast_ref::<DescriptionError>())
            .and_then(DescriptionError::field);
        assert_eq!(field, Some("geometry.l2"));
        let missing = temp("missing.toml");
        assert!(matches!(
            resolve(missing.to_str().expect("utf-8")),
            Err(AssetError::Read { path, .. }) if path == missing
        ));
        for f in [good, bad] {
            let _ = std::fs::remove_file(f);
        }
    }

    #[test]
    fn an_unknown_name_lists_the_shipped_ones() {
        let e = resolve("no-such-robot").expect_err("unknown");
        assert!(
            matches!(&e, AssetError::Unknown { name, shipped } if name == "no-such-robot" && shipped == &[DEFAULT, HAPTIC])
        );
        let message = e.to_string();
        assert!(
            message.contains("no-such-robot")
                && message.contains("vca-delta")
                && message.contains("haptic-delta"),
            "{message}"
        );
        assert!(matches!(
            source_file("no-such-robot"),
            Err(AssetError::Unknown { .. })
        ));
    }
}

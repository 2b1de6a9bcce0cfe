//! `delta-server report --out DIR`: the papers' experiments, run on the simulator far faster than
//! real time, written as CSV (the numbers), PNG (the figures) and `summary.json` (the headline
//! figures that the tests and notes quote). Each paper's figures run on its own robot: the VCA
//! paper's (Figs. 7-9, the current limit) on `--robot` (vca-delta), the force-feedback paper's
//! (Figs. 14-17) on `--haptic-robot` (haptic-delta); the output names both.

mod fig7;
mod fig8;
mod fig9;
mod haptic;
mod limit;
mod plot;

use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;
use serde_json::{Map, Value};

/// Runs every scenario, the VCA paper's on `vca_robot` and the force-feedback paper's on
/// `haptic_robot`, and writes the results into `out`.
pub fn run(vca_robot: &str, haptic_robot: &str, out: &Path) -> anyhow::Result<ExitCode> {
    let robot = delta_assets::resolve(vca_robot)?;
    let haptic_robot = delta_assets::resolve(haptic_robot)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut summary = Map::new();
    // `robot` stays the VCA paper's, as before the haptic robot existed.
    summary.insert("robot".into(), Value::from(robot.name.clone()));
    summary.insert(
        "robots".into(),
        serde_json::json!({
            "vca_paper": robot.name,
            "haptic_paper": haptic_robot.name,
        }),
    );
    println!(
        "VCA paper (Figs. 7-9, current limit) on {}; force-feedback paper (Figs. 14-17) on {}",
        robot.name, haptic_robot.name
    );
    summary.insert("fig7".into(), fig7::write(&robot, out)?);
    summary.insert("fig8".into(), fig8::write(&robot, out)?);
    summary.insert("fig9".into(), fig9::write(&robot, out)?);
    summary.insert("haptics".into(), haptic::write(&haptic_robot, out)?);
    summary.insert("current_limit".into(), limit::write(&robot)?);
    let path = out.join("summary.json");
    let text = serde_json::to_string_pretty(&Value::Object(summary))?;
    std::fs::write(&path, text + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    println!("report written to {}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// Writes rows of numbers as CSV with a header.
fn write_csv(
    path: &Path,
    header: &[&str],
    rows: impl Iterator<Item = Vec<f64>>,
) -> anyhow::Result<()> {
    let mut text = header.join(",") + "\n";
    for row in rows {
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.9}")).collect();
        text += &(cells.join(",") + "\n");
    }
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

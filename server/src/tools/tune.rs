//! `delta-server tune`: find joint gains in simulation the way the VCA paper did (Ziegler-Nichols,
//! then adjustment), print the table, and optionally write them back into the robot's TOML.

use std::process::ExitCode;

use anyhow::{Context, bail};
use delta_core::robot::{Control, RobotDescription};
use delta_core::scenarios::tune::{self, RULES, Score};
use delta_server::cli::TuneArgs;

pub fn run(args: &TuneArgs) -> anyhow::Result<ExitCode> {
    let robot = delta_assets::resolve(&args.robot.robot)?;
    let ultimate = tune::ultimate(&robot).context("relay test")?;
    println!("Relay test at home (relay ±12 PWM, hysteresis 1 count):\n");
    println!("| joint | K_u (PWM/count) | T_u (s) | amplitude (counts) |");
    println!("|---|---|---|---|");
    for (j, u) in ultimate.iter().enumerate() {
        println!(
            "| {j} | {:.3} | {:.4} | {:.1} |",
            u.gain, u.period, u.amplitude
        );
    }
    println!(
        "\n| gains | kp (PWM/count) | ki (PWM/(count·s)) | kd (PWM·s/count) | circle RMS (mm) | circle max (mm) | 1 mm jog: error at 0.5 s / 2 s (mm) |"
    );
    println!("|---|---|---|---|---|---|---|");
    let row = |name: &str, c: &Control, s: &Score| {
        println!(
            "| {name} | {:.3} | {:.2} | {:.4} | {:.3} | {:.3} | {:.3} / {:.3} |",
            c.kp[0],
            c.ki[0],
            c.kd[0],
            s.circle_rms * 1e3,
            s.circle_max * 1e3,
            s.jog_settle * 1e3,
            s.jog_error * 1e3
        );
    };
    row(
        "current",
        &robot.control,
        &tune::score(&robot, &robot.control)?,
    );
    let mut chosen = None;
    let mut best_rule: Option<(Control, f64)> = None;
    for rule in RULES {
        let control = rule.apply(&robot.control, &ultimate);
        let s = tune::score(&robot, &control)?;
        row(rule.name, &control, &s);
        if best_rule.is_none_or(|(_, m)| s.circle_max < m) {
            best_rule = Some((control, s.circle_max));
        }
        if rule.name == args.rule {
            chosen = Some(control);
        }
    }
    if !args.quick
        && let Some((start, _)) = best_rule
    {
        let (refined, s) = tune::refine(&robot, &start)?;
        row("refined", &refined, &s);
        if args.rule == "refined" {
            chosen = Some(refined);
        }
    }
    if args.write {
        let Some(control) = chosen else {
            bail!(
                "--rule {} was not computed (refined needs no --quick)",
                args.rule
            );
        };
        let path = delta_assets::source_file(&args.robot.robot)?;
        write_gains(&path, &control)?;
        println!("\nwrote the {} gains into {}", args.rule, path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Replaces `[control]`'s kp, ki and kd in the file, keeping everything else as it was, then checks
/// the result still loads.
fn write_gains(path: &std::path::Path, control: &Control) -> anyhow::Result<()> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .with_context(|| format!("{} is not TOML", path.display()))?;
    let round = |v: f64| (v * 1e4).round() / 1e4;
    for (key, values) in [("kp", control.kp), ("ki", control.ki), ("kd", control.kd)] {
        let mut array = toml_edit::Array::new();
        for v in values {
            array.push(round(v));
        }
        let item = doc
            .get_mut("control")
            .and_then(|c| c.get_mut(key))
            .with_context(|| format!("{} has no control.{key}", path.display()))?;
        let decor = item.as_value().map(|v| v.decor().clone());
        *item = toml_edit::value(array);
        if let (Some(decor), Some(v)) = (decor, item.as_value_mut()) {
            *v.decor_mut() = decor;
        }
    }
    let new = doc.to_string();
    RobotDescription::from_toml(&new).context("the written description would not load")?;
    std::fs::write(path, new).with_context(|| format!("cannot write {}", path.display()))
}

//! Fig. 8 of the VCA paper: the 4 mm circle, desired against actual path, with the radial error.

use std::path::Path;

use delta_core::robot::RobotDescription;
use delta_core::scenarios::fig8;
use serde_json::{Value, json};

use super::plot::{self, Series};

pub fn write(robot: &RobotDescription, out: &Path) -> anyhow::Result<Value> {
    let options = fig8::Options::default();
    let fig = fig8::run(robot, &options)?;
    super::write_csv(
        &out.join("fig8.csv"),
        &[
            "t_s",
            "desired_x",
            "desired_y",
            "desired_z",
            "actual_x",
            "actual_y",
            "actual_z",
            "encoder_x",
            "encoder_y",
            "encoder_z",
        ],
        fig.samples.iter().map(|s| {
            let mut row = vec![s.t];
            row.extend(s.desired);
            row.extend(s.actual);
            row.extend(s.measured);
            row
        }),
    )?;
    let c = fig.centre;
    let xy = |f: fn(&fig8::Sample) -> [f64; 3]| -> Vec<(f64, f64)> {
        fig.samples
            .iter()
            .step_by(5)
            .map(|s| {
                let p = f(s);
                ((p[0] - c[0]) * 1e3, (p[1] - c[1]) * 1e3)
            })
            .collect()
    };
    plot::lines(
        &out.join("fig8.png"),
        "Fig. 8: following a 4 mm circle (top view)",
        "x − centre (mm)",
        "y − centre (mm)",
        &[
            Series::line("desired", xy(|s| s.desired), plot::BLUE).dashed(),
            Series::line("actual (true platform)", xy(|s| s.actual), plot::ORANGE),
        ],
    )?;
    let errors: Vec<(f64, f64)> = fig
        .samples
        .iter()
        .zip(fig.radial_errors())
        .map(|(s, e)| (s.t, e * 1e3))
        .collect();
    plot::lines(
        &out.join("fig8_radial_error.png"),
        "Fig. 8: radial error along the circle",
        "t (s)",
        "radial error (mm)",
        &[Series::line("radial error", errors, plot::RED)],
    )?;
    let (rms, max) = fig.radial_error_stats();
    Ok(json!({
        "radius_mm": options.radius * 1e3,
        "period_s": options.period,
        "laps_measured": options.measured,
        "radial_error_rms_mm": rms * 1e3,
        "radial_error_max_mm": max * 1e3,
    }))
}

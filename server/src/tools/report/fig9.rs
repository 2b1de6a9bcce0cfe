//! Fig. 9 of the VCA paper: actuator current under a sideways push, with and without the current
//! limit, and how far the platform yields.

use std::path::Path;

use delta_core::robot::RobotDescription;
use delta_core::scenarios::fig9;
use serde_json::{Value, json};

use super::plot::{self, Series};

pub fn write(robot: &RobotDescription, out: &Path) -> anyhow::Result<Value> {
    let options = fig9::Options::default();
    let on = fig9::run(robot, true, &options)?;
    let off = fig9::run(robot, false, &options)?;
    // The joint the push loads most (largest peak current with the limit off).
    let joint = (0..3)
        .max_by(|&a, &b| {
            let peak = |j: usize| {
                off.samples
                    .iter()
                    .map(|s| s.current[j])
                    .fold(f64::MIN, f64::max)
            };
            peak(a).total_cmp(&peak(b))
        })
        .unwrap_or(0);
    super::write_csv(
        &out.join("fig9.csv"),
        &[
            "t_s",
            "push_n",
            "on_current_a",
            "on_expected_a",
            "on_deflection_m",
            "off_current_a",
            "off_expected_a",
            "off_deflection_m",
        ],
        on.samples.iter().zip(&off.samples).map(|(a, b)| {
            vec![
                a.t,
                a.push,
                a.current[joint],
                a.expected[joint],
                a.deflection,
                b.current[joint],
                b.expected[joint],
                b.deflection,
            ]
        }),
    )?;
    let series = |run: &fig9::Run, f: &dyn Fn(&fig9::Sample) -> f64| -> Vec<(f64, f64)> {
        run.samples.iter().map(|s| (s.t, f(s))).collect()
    };
    let margin = on.margin;
    plot::lines(
        &out.join("fig9.png"),
        &format!("Fig. 9: joint {joint} current under a 10 N sideways push"),
        "t (s)",
        "current (A)",
        &[
            Series::line(
                "with current limit",
                series(&on, &|s| s.current[joint]),
                plot::BLUE,
            ),
            Series::line(
                "without current limit",
                series(&off, &|s| s.current[joint]),
                plot::RED,
            ),
            Series::line(
                "expected (static model)",
                series(&on, &|s| s.expected[joint]),
                plot::GREY,
            ),
            Series::line(
                "limit: expected + margin",
                series(&on, &|s| s.expected[joint] + margin),
                plot::GREEN,
            )
            .dashed(),
        ],
    )?;
    plot::lines(
        &out.join("fig9_deflection.png"),
        "Fig. 9: how far the platform yields",
        "t (s)",
        "deflection (mm)",
        &[
            Series::line(
                "with current limit",
                series(&on, &|s| s.deflection * 1e3),
                plot::BLUE,
            ),
            Series::line(
                "without current limit",
                series(&off, &|s| s.deflection * 1e3),
                plot::RED,
            ),
        ],
    )?;
    let summary = |run: &fig9::Run| {
        let s = run.summary(1e-3);
        json!({
            "peak_current_a": s.peak_current,
            "longest_over_limit_s": s.longest_over_limit,
            "max_deflection_mm": s.max_deflection * 1e3,
            "held_deflection_mm": s.held_deflection * 1e3,
            "return_error_after_2s_mm": s.return_error * 1e3,
        })
    };
    Ok(json!({
        "push_n": options.force.norm(),
        "margin_a": margin,
        "joint": joint,
        "with_limit": summary(&on),
        "without_limit": summary(&off),
    }))
}

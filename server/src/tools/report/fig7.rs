//! Fig. 7 of the VCA paper: required (static model) against applied (measured current × M) torque
//! over θ1 across the stroke.

use std::path::Path;

use delta_core::robot::RobotDescription;
use delta_core::scenarios::fig7;
use serde_json::{Value, json};

use super::plot::{self, Series};

pub fn write(robot: &RobotDescription, out: &Path) -> anyhow::Result<Value> {
    let fig = fig7::run(robot, &fig7::Options::default())?;
    super::write_csv(
        &out.join("fig7.csv"),
        &[
            "theta_rad",
            "theta_deg",
            "required_nm",
            "applied_nm",
            "spring_nm",
            "link_nm",
            "load_nm",
        ],
        fig.points.iter().map(|p| {
            vec![
                p.theta,
                p.theta.to_degrees(),
                p.required,
                p.applied,
                p.spring,
                p.link,
                p.load,
            ]
        }),
    )?;
    let deg = |f: fn(&fig7::Point) -> f64| {
        fig.points
            .iter()
            .map(|p| (p.theta.to_degrees(), f(p) * 1e3))
            .collect()
    };
    plot::lines(
        &out.join("fig7.png"),
        "Fig. 7: torque required by a link against θ1",
        "θ1 (°)",
        "torque (mN·m)",
        &[
            Series::line("required (static model)", deg(|p| p.required), plot::BLUE),
            Series::line(
                "applied (measured current × M)",
                deg(|p| p.applied),
                plot::ORANGE,
            )
            .with_markers(),
            Series::line("spring part", deg(|p| p.spring), plot::GREEN),
            Series::line("links + load part", deg(|p| p.link + p.load), plot::GREY),
        ],
    )?;
    let (slope, intercept, r2) = fig.applied_fit();
    let worst = fig
        .points
        .iter()
        .map(|p| ((p.applied - p.required) / p.required).abs())
        .fold(0.0, f64::max);
    Ok(json!({
        "points": fig.points.len(),
        "linear_fit": {"slope_nm_per_rad": slope, "intercept_nm": intercept, "r2": r2},
        "max_relative_difference": worst,
    }))
}

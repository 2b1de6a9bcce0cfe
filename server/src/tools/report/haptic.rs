//! The force-feedback paper's Figs. 14-17: pressing the platform onto a virtual wall in admittance
//! (Figs. 14-15) and impedance (Figs. 16-17) mode.

use std::path::Path;

use delta_core::protocol::Mode;
use delta_core::robot::RobotDescription;
use delta_core::scenarios::haptic;
use serde_json::{Value, json};

use super::plot::{self, Series};

pub fn write(robot: &RobotDescription, out: &Path) -> anyhow::Result<Value> {
    let options = haptic::Options::default();
    let admittance = haptic::run(robot, Mode::Admittance, &options)?;
    let impedance = haptic::run(robot, Mode::Impedance, &options)?;
    for (name, run) in [("admittance", &admittance), ("impedance", &impedance)] {
        super::write_csv(
            &out.join(format!("haptic_{name}.csv")),
            &[
                "t_s",
                "user_force_n",
                "sensor_force_n",
                "z_m",
                "reference_m",
                "wall_force_n",
            ],
            run.samples.iter().map(|s| {
                vec![
                    s.t,
                    s.user_force,
                    s.sensor_force,
                    s.z,
                    s.reference,
                    s.wall_force,
                ]
            }),
        )?;
    }
    let t = |run: &haptic::Run, f: &dyn Fn(&haptic::Sample) -> f64| -> Vec<(f64, f64)> {
        run.samples.iter().map(|s| (s.t, f(s))).collect()
    };
    let mm = |run: &haptic::Run, z: f64| (z - run.wall_z) * 1e3;
    let wall = |run: &haptic::Run| t(run, &|_| 0.0);
    plot::lines(
        &out.join("ff14.png"),
        "Force-feedback Fig. 14: force applied by the user (Z), admittance",
        "t (s)",
        "force (N)",
        &[
            Series::line("user force", t(&admittance, &|s| s.user_force), plot::BLUE),
            Series::line(
                "force sensor",
                t(&admittance, &|s| s.sensor_force),
                plot::ORANGE,
            )
            .dashed(),
        ],
    )?;
    plot::lines(
        &out.join("ff15.png"),
        "Force-feedback Fig. 15: platform Z against its reference, admittance",
        "t (s)",
        "z − wall (mm)",
        &[
            Series::line(
                "platform",
                t(&admittance, &|s| mm(&admittance, s.z)),
                plot::BLUE,
            ),
            Series::line(
                "reference (virtual mass)",
                t(&admittance, &|s| mm(&admittance, s.reference)),
                plot::ORANGE,
            )
            .dashed(),
            Series::line("wall", wall(&admittance), plot::GREY),
        ],
    )?;
    plot::lines(
        &out.join("ff16.png"),
        "Force-feedback Fig. 16: platform Z, impedance",
        "t (s)",
        "z − wall (mm)",
        &[
            Series::line(
                "platform",
                t(&impedance, &|s| mm(&impedance, s.z)),
                plot::BLUE,
            ),
            Series::line("wall", wall(&impedance), plot::GREY),
        ],
    )?;
    plot::lines(
        &out.join("ff17.png"),
        "Force-feedback Fig. 17: user force and the wall's reference force, impedance",
        "t (s)",
        "force (N)",
        &[
            Series::line(
                "user force (pressing down)",
                t(&impedance, &|s| -s.user_force),
                plot::BLUE,
            ),
            Series::line(
                "wall force (reference)",
                t(&impedance, &|s| s.wall_force),
                plot::ORANGE,
            )
            .dashed(),
        ],
    )?;
    let penetration = |run: &haptic::Run| run.held_penetration(&options) * 1e3;
    Ok(json!({
        "wall_stiffness_n_per_mm": options.stiffness * 1e-3,
        "press_n": options.force,
        "f_over_k_mm": options.force / options.stiffness * 1e3,
        "admittance_penetration_mm": penetration(&admittance),
        "impedance_penetration_mm": penetration(&impedance),
    }))
}

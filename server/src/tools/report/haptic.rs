//! The force-feedback paper's Figs. 14-17: pressing the platform onto a virtual wall in admittance
//! (Figs. 14-15) and impedance (Figs. 16-17) mode, on the paper's own robot (haptic-delta), each
//! figure's title naming it. Scored over time: admittance's Z against its reference, impedance's
//! displayed force against the desired one, with the inner force loop and without it.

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
    // The same presses with the inner force loop off: τ = Jᵀ F_des open loop.
    let mut open = robot.clone();
    open.haptics.force_gain = 0.0;
    open.haptics.force_integral = 0.0;
    let open_loop = haptic::run(&open, Mode::Impedance, &options)?;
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
                "measured_z_m",
                "desired_force_n",
                "displayed_force_n",
            ],
            run.samples.iter().map(|s| {
                vec![
                    s.t,
                    s.user_force,
                    s.sensor_force,
                    s.z,
                    s.reference,
                    s.wall_force,
                    s.measured_z,
                    s.desired_force,
                    s.displayed_force,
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
        &format!(
            "Force-feedback Fig. 14 ({}): force applied by the user (Z), admittance",
            robot.name
        ),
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
        &format!(
            "Force-feedback Fig. 15 ({}): platform Z against its reference, admittance",
            robot.name
        ),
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
        &format!(
            "Force-feedback Fig. 16 ({}): platform Z, impedance",
            robot.name
        ),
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
        &format!(
            "Force-feedback Fig. 17 ({}): user force and the reference force, impedance",
            robot.name
        ),
        "t (s)",
        "force (N)",
        &[
            Series::line(
                "user force (pressing down)",
                t(&impedance, &|s| -s.user_force),
                plot::BLUE,
            ),
            Series::line(
                "reference (desired force)",
                t(&impedance, &|s| s.desired_force),
                plot::ORANGE,
            )
            .dashed(),
            Series::line(
                "force sensor (displayed)",
                t(&impedance, &|s| s.displayed_force),
                plot::GREEN,
            ),
        ],
    )?;
    let penetration = |run: &haptic::Run| run.held_penetration(&options) * 1e3;
    let measured = |run: &haptic::Run| run.held_penetration_measured(&options) * 1e3;
    // Each hold scored from half a second in (the contact transient left out).
    let force = |run: &haptic::Run| {
        let e = run.force_tracking(&options, 0.5);
        json!({"rms_n": e.rms, "max_n": e.max})
    };
    let z = admittance.z_tracking();
    println!(
        "force-feedback figures on {}: admittance Z tracking RMS {:.3} mm, max {:.3} mm; impedance \
         force error RMS {:.3} N with the inner loop, {:.3} N without",
        robot.name,
        z.rms * 1e3,
        z.max * 1e3,
        impedance.force_tracking(&options, 0.5).rms,
        open_loop.force_tracking(&options, 0.5).rms
    );
    Ok(json!({
        "robot": robot.name,
        "wall_stiffness_n_per_mm": options.stiffness * 1e-3,
        "press_n": options.force,
        "f_over_k_mm": options.force / options.stiffness * 1e3,
        "admittance_penetration_mm": penetration(&admittance),
        "impedance_penetration_mm": penetration(&impedance),
        "admittance_penetration_measured_mm": measured(&admittance),
        "impedance_penetration_measured_mm": measured(&impedance),
        "impedance_open_loop_penetration_measured_mm": measured(&open_loop),
        "admittance_z_tracking": {"rms_mm": z.rms * 1e3, "max_mm": z.max * 1e3},
        "impedance_force_tracking": force(&impedance),
        "impedance_open_loop_force_tracking": force(&open_loop),
    }))
}

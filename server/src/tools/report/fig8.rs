//! Fig. 8 of the VCA paper: the 4 mm circle, desired against actual path, scored by time-indexed
//! tracking error and contour error (`delta_core::scenarios::score`), with the feedforward as the
//! description has it and with it turned the other way; both are printed and in `summary.json`.

use std::path::Path;

use delta_core::robot::RobotDescription;
use delta_core::scenarios::fig8::{self, Fig8, View};
use delta_core::scenarios::score::{self, TrackingScore};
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
    let tracking: Vec<(f64, f64)> = fig
        .samples
        .iter()
        .zip(fig.errors(View::Registered))
        .map(|(s, (e, _))| (s.t, e * 1e3))
        .collect();
    plot::lines(
        &out.join("fig8_tracking_error.png"),
        "Fig. 8: tracking error ‖p(t) − p_ref(t)‖ (registered)",
        "t (s)",
        "tracking error (mm)",
        &[Series::line("tracking error", tracking, plot::RED)],
    )?;

    let mut other = robot.clone();
    other.control.feedforward = !robot.control.feedforward;
    let other_fig = fig8::run(&other, &options)?;
    let (on, off) = if robot.control.feedforward {
        (&fig, &other_fig)
    } else {
        (&other_fig, &fig)
    };
    println!(
        "fig8: 4 mm circle, {} laps; thresholds (registered): tracking RMS {:.2} max {:.2} mm, \
         contour RMS {:.2} max {:.2} mm",
        options.measured,
        score::CIRCLE.tracking_rms * 1e3,
        score::CIRCLE.tracking_max * 1e3,
        score::CIRCLE.contour_rms * 1e3,
        score::CIRCLE.contour_max * 1e3
    );
    let (rms, max) = fig.radial_error_stats();
    Ok(json!({
        "radius_mm": options.radius * 1e3,
        "period_s": options.period,
        "laps_measured": options.measured,
        "thresholds_mm": mm(&score::CIRCLE),
        "registration_mm": fig.registration.map(|x| x * 1e3),
        "radial_error_true_rms_mm": rms * 1e3,
        "radial_error_true_max_mm": max * 1e3,
        "feedforward_on": scores("feedforward on ", on),
        "feedforward_off": scores("feedforward off", off),
    }))
}

/// Thresholds in mm, for the summary.
fn mm(t: &score::Thresholds) -> Value {
    json!({
        "tracking_rms": t.tracking_rms * 1e3,
        "tracking_max": t.tracking_max * 1e3,
        "contour_rms": t.contour_rms * 1e3,
        "contour_max": t.contour_max * 1e3,
    })
}

/// One run's scores in every view, printed one line each, and its verdict against the thresholds.
fn scores(label: &str, fig: &Fig8) -> Value {
    let line = |view: View, s: &TrackingScore| {
        println!(
            "  {label} {:<10} tracking RMS {:.3} max {:.3} mm, contour RMS {:.3} max {:.3} mm",
            format!("{view:?}"),
            s.tracking_rms * 1e3,
            s.tracking_max * 1e3,
            s.contour_rms * 1e3,
            s.contour_max * 1e3
        );
        json!({
            "tracking_rms_mm": s.tracking_rms * 1e3,
            "tracking_max_mm": s.tracking_max * 1e3,
            "contour_rms_mm": s.contour_rms * 1e3,
            "contour_max_mm": s.contour_max * 1e3,
        })
    };
    let registered = fig.score(View::Registered);
    let views = json!({
        "registered": line(View::Registered, &registered),
        "true": line(View::True, &fig.score(View::True)),
        "encoders": line(View::Encoders, &fig.score(View::Encoders)),
    });
    let verdict = registered.check(&score::CIRCLE);
    println!(
        "  {label} {}",
        match &verdict {
            Ok(()) => "passes (registered)".to_owned(),
            Err(over) => format!("FAILS (registered): {}", over.join("; ")),
        }
    );
    let mut summary = views;
    summary["passes"] = Value::from(verdict.is_ok());
    summary
}

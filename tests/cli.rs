//! `delta-server info | ik | fk`, run as a person or a script would.

use std::process::Output;

use crate::common::{run, run_with_stdin, vec3};
use serde_json::Value;

fn json_lines(output: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON ({e}): {l}")))
        .collect()
}

fn one(output: &Output) -> Value {
    assert!(
        output.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let lines = json_lines(output);
    assert_eq!(lines.len(), 1, "{lines:?}");
    lines.into_iter().next().expect("one line")
}

/// A run that must have succeeded, its stdout naming each of `words`.
fn assert_succeeded_naming(output: &Output, words: &[&str]) {
    assert!(
        output.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let text = String::from_utf8_lossy(&output.stdout);
    for word in words {
        assert!(text.contains(word), "missing {word}: {text}");
    }
}

fn home() -> [f64; 3] {
    vec3(&one(&run(&["info"]))["home"])
}

#[test]
fn info_describes_the_robot() {
    let info = one(&run(&["info"]));
    assert_eq!(info["robot"], "vca-delta");
    for key in ["b", "t", "l1", "l2"] {
        assert!(
            info["geometry"][key].as_f64().is_some_and(|v| v > 0.0),
            "{key}: {info}"
        );
    }
    let range = info["joint_range"].as_array().expect("range");
    let (lo, hi) = (
        range[0].as_f64().expect("min"),
        range[1].as_f64().expect("max"),
    );
    assert!(((hi - lo).to_degrees() - 15.0).abs() < 1e-9, "a 15° stroke");
    let home = vec3(&info["home"]);
    assert!(
        home[0].abs() < 1e-12 && home[1].abs() < 1e-12 && home[2] > 0.0,
        "{info}"
    );
}

#[test]
fn ik_then_fk_round_trips() {
    let h = home();
    let (x, y, z) = (0.003, -0.002, h[2] + 0.001);
    let ik = one(&run(&[
        "ik",
        &x.to_string(),
        &y.to_string(),
        &z.to_string(),
    ]));
    assert_eq!(ik["ok"], true);
    let legs = ik["legs"].as_array().expect("legs");
    assert_eq!(legs.len(), 3);
    for leg in legs {
        for key in ["theta1", "theta2", "theta3"] {
            assert!(leg[key].as_f64().is_some(), "{key}: {leg}");
        }
        for key in ["base", "elbow", "platform"] {
            vec3(&leg[key]);
        }
    }
    let theta = vec3(&ik["theta"]);
    let fk = one(&run(&[
        "fk",
        &theta[0].to_string(),
        &theta[1].to_string(),
        &theta[2].to_string(),
    ]));
    let p = vec3(&fk["p"]);
    for (a, b) in p.iter().zip([x, y, z]) {
        assert!((a - b).abs() < 1e-9, "{p:?} vs {:?}", [x, y, z]);
    }
}

#[test]
fn human_units() {
    let h = home();
    let z_mm = format!("{}", h[2] * 1e3);
    let ik = one(&run(&["ik", "--mm", "--deg", "0", "0", &z_mm]));
    for t in vec3(&ik["theta"]) {
        assert!((t - 7.5).abs() < 1e-6, "home is mid-stroke, 7.5°: {ik}");
    }
    assert!((vec3(&ik["p"])[2] - h[2] * 1e3).abs() < 1e-9);
    let fk = one(&run(&["fk", "--deg", "--mm", "7.5", "7.5", "7.5"]));
    assert!((vec3(&fk["p"])[2] - h[2] * 1e3).abs() < 1e-6, "{fk}");
}

#[test]
fn batch_mode_answers_every_line_and_exits_zero() {
    let h = home();
    let input = format!(
        "0 0 {z}\n0.001, 0.001, {z}\nnot numbers\n0 0 5\n\n1 2\n",
        z = h[2]
    );
    let output = run_with_stdin(&["ik"], &input);
    assert!(output.status.success());
    let lines = json_lines(&output);
    let ok: Vec<_> = lines
        .iter()
        .map(|l| l["ok"].as_bool().expect("ok"))
        .collect();
    assert_eq!(ok, [true, true, false, false, false], "{lines:?}");
    for failed in lines.iter().filter(|l| l["ok"] == false) {
        assert!(
            failed["error"].as_str().is_some_and(|e| !e.is_empty()),
            "{failed}"
        );
    }

    let output = run_with_stdin(&["fk", "--deg"], "7.5 7.5 7.5\n20 0 0\n");
    let lines = json_lines(&output);
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[0]["ok"], true);
    assert!(
        lines[1]["error"]
            .as_str()
            .is_some_and(|e| e.contains("outside its range")),
        "{lines:?}"
    );
}

#[test]
fn a_single_bad_argument_fails_with_a_message() {
    for args in [
        &["ik", "0", "0", "abc"][..],
        &["ik", "0", "0", "5"],
        &["fk", "1", "0", "0"],
        &["ik", "0", "0"],
        &["ik", "0", "0", "NaN"],
    ] {
        let output = run(args);
        assert!(!output.status.success(), "{args:?} succeeded");
        assert!(output.stdout.is_empty(), "{args:?} printed to stdout");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!stderr.trim().is_empty(), "{args:?}: no message");
    }
}

#[test]
fn robots_load_by_name_or_path_and_bad_files_name_the_field() {
    let shipped = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/robots/vca-delta.toml"
    );
    assert_eq!(
        one(&run(&["info", "--robot", shipped]))["robot"],
        "vca-delta"
    );

    let text = std::fs::read_to_string(shipped)
        .expect("read asset")
        .replace("l2 = 0.200", "l2 = 0.050");
    let path = std::env::temp_dir().join(format!("delta-short-l2-{}.toml", std::process::id()));
    std::fs::write(&path, text).expect("write");
    let output = run(&["info", "--robot", path.to_str().expect("utf-8")]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("geometry.l2"), "{stderr}");

    let output = run(&["info", "--robot", "no-such-robot"]);
    assert!(!output.status.success());
    assert!(
        String::from_utf8_lossy(&output.stderr).contains("vca-delta"),
        "lists the known robots"
    );
}

#[test]
fn statics_splits_the_torque_of_each_joint() {
    let h = home();
    let out = one(&run(&["statics", "0", "0", &h[2].to_string()]));
    let joints = out["joints"].as_array().expect("joints");
    assert_eq!(joints.len(), 3);
    let m = out["torque_constant"].as_f64().expect("M");
    for j in joints {
        let get = |k: &str| j[k].as_f64().unwrap_or_else(|| panic!("{k}: {j}"));
        assert!(
            (get("link") + get("spring") + get("load") - get("torque")).abs() < 1e-12,
            "{j}"
        );
        assert!(
            (get("current") - get("torque") / m).abs() < 1e-12,
            "i = τ/M: {j}"
        );
        assert!(
            get("spring") > 0.0 && get("load") > 0.0 && get("link") > 0.0,
            "{j}"
        );
    }
    let output = run(&["statics", "0", "0", "5"]);
    assert!(!output.status.success(), "unreachable");
}

#[test]
fn report_writes_the_figures_and_a_summary() {
    let dir = std::env::temp_dir().join(format!("delta-report-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let output = run(&["report", "--out", dir.to_str().expect("utf-8")]);
    // Each paper's figures on its own robot, each named.
    assert_succeeded_naming(&output, &["vca-delta", "haptic-delta"]);
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary"))
            .expect("summary JSON");
    assert_eq!(summary["robots"]["vca_paper"], "vca-delta", "{summary}");
    assert_eq!(
        summary["robots"]["haptic_paper"], "haptic-delta",
        "{summary}"
    );
    assert_eq!(summary["haptics"]["robot"], "haptic-delta", "{summary}");
    assert!(
        summary["fig7"]["linear_fit"]["r2"]
            .as_f64()
            .is_some_and(|r2| r2 > 0.99),
        "{summary}"
    );
    let csv = std::fs::read_to_string(dir.join("fig7.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 16, "header and 15 points");
    for name in [
        "fig7",
        "fig8",
        "fig9",
        "fig9_deflection",
        "ff14",
        "ff15",
        "ff16",
        "ff17",
    ] {
        let png = std::fs::read(dir.join(format!("{name}.png")))
            .unwrap_or_else(|e| panic!("{name}.png: {e}"));
        assert_eq!(&png[1..4], b"PNG", "{name}");
    }
    for name in [
        "fig8.csv",
        "fig9.csv",
        "haptic_admittance.csv",
        "haptic_impedance.csv",
    ] {
        assert!(
            std::fs::read_to_string(dir.join(name))
                .expect(name)
                .lines()
                .count()
                > 1000,
            "{name}"
        );
    }
    // The acceptance numbers, as the summary reports them.
    let fig8 = &summary["fig8"];
    // Scored by time-indexed tracking and contour error, with and without feedforward; the shipped
    // robot (feedforward on) passes the thresholds, each figure present.
    assert_eq!(fig8["feedforward_on"]["passes"], true, "{fig8}");
    for ff in ["feedforward_on", "feedforward_off"] {
        for view in ["registered", "true", "encoders"] {
            for key in [
                "tracking_rms_mm",
                "tracking_max_mm",
                "contour_rms_mm",
                "contour_max_mm",
            ] {
                assert!(
                    fig8[ff][view][key].as_f64().is_some_and(f64::is_finite),
                    "{ff}.{view}.{key}: {fig8}"
                );
            }
        }
    }
    assert!(
        fig8["feedforward_on"]["registered"]["tracking_rms_mm"]
            .as_f64()
            .is_some_and(|v| v <= 0.25),
        "{fig8}"
    );
    let fig9 = &summary["fig9"];
    assert!(
        fig9["with_limit"]["longest_over_limit_s"]
            .as_f64()
            .is_some_and(|v| v <= 0.02),
        "{fig9}"
    );
    assert!(
        fig9["with_limit"]["return_error_after_2s_mm"]
            .as_f64()
            .is_some_and(|v| v < 0.2),
        "{fig9}"
    );
    // The report runs the haptic robot as built (`[plant]`): the true platform's penetration carries
    // its static calibration error (docs/MODELS.md); the measured one is the control law's, asserted
    // within 10% of F/k in core/tests/haptic.rs.
    let h = &summary["haptics"];
    let closed = h["impedance_force_tracking"]["rms_n"]
        .as_f64()
        .expect("rms");
    let open = h["impedance_open_loop_force_tracking"]["rms_n"]
        .as_f64()
        .expect("rms");
    assert!(
        closed < 0.5 * open,
        "the inner force loop tracks: {closed} vs {open} N"
    );
    let f_over_k = h["f_over_k_mm"].as_f64().expect("F/k");
    for mode in ["admittance", "impedance"] {
        let p = h[format!("{mode}_penetration_mm")]
            .as_f64()
            .expect("penetration");
        assert!(
            p > 0.5 * f_over_k && p < 2.0 * f_over_k,
            "{mode}: {p} mm vs {f_over_k} mm"
        );
    }
    let limit = &summary["current_limit"];
    assert_eq!(limit["ideal"]["unforced"]["trips"], 0, "{limit}");
    assert!(
        limit["as_built"]["push"]["force_at_first_trip"]
            .as_f64()
            .is_some_and(|f| f < 2.5),
        "{limit}"
    );
}

#[test]
fn tune_prints_the_ziegler_nichols_table_and_writes_gains_back() {
    let shipped = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/robots/vca-delta.toml"
    );
    let copy = std::env::temp_dir().join(format!("delta-tune-{}.toml", std::process::id()));
    std::fs::copy(shipped, &copy).expect("copy");
    let path = copy.to_str().expect("utf-8");
    let output = run(&[
        "tune",
        "--quick",
        "--rule",
        "no-overshoot",
        "--write",
        "--robot",
        path,
    ]);
    assert_succeeded_naming(
        &output,
        &[
            "K_u",
            "T_u",
            "classic",
            "some-overshoot",
            "no-overshoot",
            "circle RMS",
        ],
    );
    let written = std::fs::read_to_string(&copy).expect("written");
    assert!(
        written.contains("# The VCA paper's incremental PID"),
        "comments kept"
    );
    assert_ne!(
        written,
        std::fs::read_to_string(shipped).expect("shipped"),
        "gains changed"
    );
    // It still loads, with the no-overshoot gains (0.2 K_u).
    let info = one(&run(&["info", "--robot", path]));
    assert_eq!(info["robot"], "vca-delta");
}

#[test]
fn calibrate_fits_the_static_model_and_writes_a_description_that_loads() {
    let out = std::env::temp_dir().join(format!("delta-calibrated-{}.toml", std::process::id()));
    let path = out.to_str().expect("utf-8");
    let output = run(&["calibrate", "--repeats", "2", "--out", path]);
    assert_succeeded_naming(
        &output,
        &[
            "fitted / plant",
            "| 0 |",
            "| 2 |",
            "nominal",
            "calibrated",
            "wrote",
        ],
    );
    let written = std::fs::read_to_string(&out).expect("written");
    assert!(written.contains("[calibration]"), "{written}");
    assert!(written.contains("[plant]"), "the rest is kept: {written}");
    // The written description loads, and the static model now uses it.
    let nominal = one(&run(&["statics", "0", "0", &home()[2].to_string()]));
    let calibrated = one(&run(&[
        "statics",
        "--robot",
        path,
        "0",
        "0",
        &home()[2].to_string(),
    ]));
    assert_ne!(
        nominal, calibrated,
        "the fitted model predicts other currents"
    );
    let _ = std::fs::remove_file(&out);
    // A bad argument is refused by clap, naming it.
    let bad = run(&["calibrate", "--repeats", "0"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--repeats"));
}

#[test]
fn bench_sim_prints_one_json_line_of_figures() {
    // Speed is for the benchmark to report, not for a test to assert: only the figures' shape and
    // consistency are checked here.
    let line = one(&run(&["bench-sim", "--seconds", "0.5"]));
    assert_eq!(line["robot"], "vca-delta", "{line}");
    let number = |key: &str| {
        line[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key} is not a number: {line}"))
    };
    assert!((number("sim_s") - 0.5).abs() < 1e-9, "{line}");
    let (wall, factor) = (number("wall_s"), number("real_time_factor"));
    assert!(wall > 0.0 && factor > 0.0, "{line}");
    assert!(
        (factor * wall - 0.5).abs() < 1e-6,
        "the factor is sim_s / wall_s: {line}"
    );
    assert!(number("physics_hz") >= number("control_hz"), "{line}");

    let bad = run(&["bench-sim", "--seconds=-1"]);
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("--seconds"),
        "names the argument: {}",
        String::from_utf8_lossy(&bad.stderr)
    );
}

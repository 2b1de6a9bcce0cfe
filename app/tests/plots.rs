//! The plot bar, clicked by label: the tabs, the window slider, Pause/Resume plots and Export CSV, on
//! the app offline (no server, no GPU) after ten seconds of states at 60 Hz.

use crate::common;
use crate::common::ui::click;

use delta_app::DeltaApp;
use delta_app::plot::Tab;
use delta_core::protocol::{ServerMessage, State};
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;

/// The app after `common::limiting_history` (t = 100-110 s, 60 Hz).
fn harness() -> Harness<'static, DeltaApp> {
    let history = common::limiting_history();
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_eframe(|cc| DeltaApp::offline(cc, &common::robot(), None));
    for state in history {
        h.state_mut().receive(ServerMessage::State(state));
    }
    h.run();
    h
}

/// States after the history, `n` of them at 60 Hz from t = 110 s on.
fn more(h: &mut Harness<'static, DeltaApp>, n: u32) {
    let last: State = common::limiting_history().pop().expect("history");
    for i in 1..=n {
        let mut s = last.clone();
        s.snapshot.t = last.t + f64::from(i) / 60.0;
        s.snapshot.seq = last.seq + u64::from(i);
        h.state_mut().receive(ServerMessage::State(s));
    }
    h.run();
}

#[test]
fn tabs_switch_what_is_plotted() {
    let mut h = harness();
    assert_eq!(h.state().plots().tab, Tab::Currents);
    h.get_by_label("Coil current (A)");
    for (tab, heading) in [
        ("Angles", "Joint angle (°)"),
        ("End-effector", "End-effector (mm)"),
        ("Forces", "Force (N)"),
        ("Currents", "Coil current (A)"),
    ] {
        h.get_by_label(tab).click();
        h.run();
        assert_eq!(h.state().plots().tab.label(), tab);
        h.get_by_label(heading);
    }
    assert!(
        h.query_by_label("Joint angle (°)").is_none(),
        "one tab at a time"
    );
}

#[test]
fn the_window_slider_sets_the_seconds_shown() {
    let mut h = harness();
    assert_eq!(h.state().plots().window(), 10.0);
    let span = |h: &Harness<'_, DeltaApp>| h.state().plots().span(h.state().history());
    assert_eq!(span(&h), [100.0, 110.0]);
    h.get_by_role_and_label(Role::Slider, "window")
        .set_value_accesskit(4.0);
    h.run();
    assert_eq!(h.state().plots().window(), 4.0);
    assert_eq!(span(&h), [106.0, 110.0]);
    h.get_by_role_and_label(Role::Slider, "window")
        .set_value_accesskit(60.0);
    h.run();
    assert_eq!(h.state().plots().window(), 30.0, "at most the 30 s kept");
}

#[test]
fn pause_holds_the_shown_data_still_while_the_history_fills() {
    let mut h = harness();
    click(&mut h, "Pause plots");
    assert!(h.state().plots().paused());
    let shown = |h: &Harness<'_, DeltaApp>| h.state().plots().csv(h.state().history());
    let before = shown(&h);
    more(&mut h, 120);
    assert_eq!(h.state().history().latest_t(), Some(112.0), "still filling");
    assert_eq!(shown(&h), before, "the plots and their export hold still");
    let span = h.state().plots().span(h.state().history());
    assert_eq!(span[1], 110.0);
    click(&mut h, "Resume plots");
    assert!(!h.state().plots().paused());
    let span = h.state().plots().span(h.state().history());
    assert_eq!(span[1], 112.0, "following the robot again");
    assert_ne!(shown(&h), before);
    h.get_by_role_and_label(Role::Button, "Pause plots");
}

#[test]
fn export_writes_every_sample_of_the_shown_window() {
    let mut h = harness();
    let dir = std::env::temp_dir().join(format!("delta-plots-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    h.state_mut().plots_mut().export_dir = dir.clone();
    h.get_by_role_and_label(Role::Slider, "window")
        .set_value_accesskit(5.0);
    h.run();
    click(&mut h, "Export CSV");
    let path = match h.state().plots().exported() {
        Some(Ok(path)) => std::path::PathBuf::from(path),
        other => panic!("no export: {other:?}"),
    };
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    assert!(name.starts_with("delta-teleop-currents-"), "{name}");
    h.get_by_label(&format!("saved {}", path.display()));
    let csv = std::fs::read_to_string(&path).expect("the file");
    std::fs::remove_dir_all(&dir).expect("clean up");
    let mut lines = csv.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("t_s,j1_current_A,j1_expected_A,j1_band_low_A,j1_band_high_A,"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("a number")).collect())
        .collect();
    // 105 s to 110 s at 60 Hz, both ends (within the rounding of 1/60).
    assert!((300..=301).contains(&rows.len()), "{}", rows.len());
    assert!(rows.iter().all(|r| (104.99..=110.0).contains(&r[0])));
    let last = rows.last().expect("rows");
    assert_eq!(last[0], 110.0);
    assert_eq!(last[13..], [0.0, 1.0, 0.0], "joint 2 limiting at the end");
    let live = h.state().history();
    let newest = live.latest().expect("samples");
    let current = f64::from(newest.get(delta_app::history::Channel::Current(1)));
    assert!((last[5] - current).abs() < 1e-4, "{} vs {current}", last[5]);
}

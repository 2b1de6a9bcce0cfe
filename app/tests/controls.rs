//! The Control, Wall and Trajectory sections and the current plots, checked against the exact
//! commands the app would send (offline, no GPU). The harness is taller than the window's default
//! so every opened section is on screen without scrolling.

use crate::common;
use crate::common::ui::{click, section, set};

use delta_app::DeltaApp;
use delta_core::protocol::{
    ClientMessage, CommandKind, ComplianceRequest, ErrorFrame, Mode, ModeRequest, ServerMessage,
    State, TrajectoryRequest, WallRequest,
};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;

fn harness_with(state: State) -> Harness<'static, DeltaApp> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 1400.0))
        .build_eframe(move |cc| DeltaApp::offline(cc, &common::robot(), Some(state)))
}

/// The app at home with the sections `open` opened.
fn harness(open: &[&str]) -> Harness<'static, DeltaApp> {
    let mut h = harness_with(common::home());
    for title in open {
        section(&mut h, title);
    }
    h
}

fn mode(mode: Mode) -> ClientMessage {
    ClientMessage::Mode(ModeRequest {
        mode,
        mass: None,
        damping: None,
        stiffness: None,
    })
}

#[test]
fn the_mode_buttons_switch_mode() {
    let mut h = harness(&["Control"]);
    click(&mut h, "Impedance");
    click(&mut h, "Admittance");
    click(&mut h, "Position");
    assert_eq!(
        h.state().sent(),
        [
            mode(Mode::Impedance),
            mode(Mode::Admittance),
            mode(Mode::Position)
        ]
    );
}

#[test]
fn the_haptic_modes_apply_their_parameters_in_si() {
    let mut impedance = common::home();
    impedance.mode = Mode::Impedance;
    let mut h = harness_with(impedance);
    section(&mut h, "Control");
    // The robot description's values to start with.
    h.get_by_label("damping N·s/m");
    set(&mut h, "stiffness N/mm", 0.8);
    click(&mut h, "Apply");
    let mut admittance = common::home();
    admittance.mode = Mode::Admittance;
    h.state_mut().receive(ServerMessage::State(admittance));
    h.run();
    set(&mut h, "mass kg", 1.5);
    click(&mut h, "Apply");
    assert_eq!(
        h.state().sent(),
        [
            ClientMessage::Mode(ModeRequest {
                mode: Mode::Impedance,
                mass: None,
                damping: Some(2.0),
                stiffness: Some(800.0),
            }),
            ClientMessage::Mode(ModeRequest {
                mode: Mode::Admittance,
                mass: Some(1.5),
                damping: Some(200.0),
                stiffness: None,
            })
        ]
    );
}

#[test]
fn the_current_limit_toggles_and_takes_a_margin() {
    let mut h = harness(&["Control"]);
    h.get_by_label("current limit").click();
    h.run();
    set(&mut h, "margin A", 0.5);
    assert_eq!(
        h.state().sent(),
        [
            ClientMessage::Compliance(ComplianceRequest {
                enabled: Some(false),
                margin: None,
            }),
            ClientMessage::Compliance(ComplianceRequest {
                enabled: None,
                margin: Some(0.5),
            })
        ]
    );
}

#[test]
fn the_wall_is_set_in_si_from_millimetres_and_newtons_per_millimetre() {
    let mut h = harness(&["Wall"]);
    let home_z = common::home().target[2];
    h.get_by_label("wall on").click();
    h.run();
    set(&mut h, "stiffness N/mm", 2.5);
    set(&mut h, "height mm", -3.0);
    let sent = h.state().sent();
    assert_eq!(
        sent[0],
        ClientMessage::Wall(WallRequest {
            enabled: true,
            z: None,
            stiffness: None,
            damping: None,
            inertia: None,
        })
    );
    let walls: Vec<WallRequest> = sent[1..]
        .iter()
        .map(|m| match m {
            ClientMessage::Wall(w) => *w,
            other => panic!("not a wall: {other:?}"),
        })
        .collect();
    assert_eq!(walls.len(), 2, "{walls:?}");
    // Offline nothing answers, so the wall stays off in the state and each field sends them all.
    let [first, second] = [walls[0], walls[1]];
    assert!(!first.enabled);
    assert_eq!(first.stiffness, Some(2500.0));
    assert_eq!(first.damping, Some(0.0));
    assert!(
        (first.z.expect("z") - (home_z - 2e-3)).abs() < 1e-12,
        "{first:?}"
    );
    assert_eq!(second.stiffness, Some(2500.0));
    assert!(
        (second.z.expect("z") - (home_z - 3e-3)).abs() < 1e-12,
        "{second:?}"
    );
}

#[test]
fn a_refused_wall_shows_the_servers_values_again() {
    let mut h = harness(&["Wall"]);
    set(&mut h, "stiffness N/mm", 40.0);
    assert_eq!(h.state().controls().wall.stiffness_n_per_mm.value, 40.0);
    h.state_mut().receive(ServerMessage::Error(ErrorFrame {
        message: "stiffness 40000 N/m is outside 0..=5000 N/m".into(),
        command: Some(CommandKind::Wall),
    }));
    h.state_mut().receive(ServerMessage::State(common::home()));
    h.run();
    assert_eq!(h.state().controls().wall.stiffness_n_per_mm.value, 0.0);
    h.get_by_label_contains("wall refused: stiffness");
}

#[test]
fn the_trajectory_buttons() {
    let mut h = harness(&["Trajectory"]);
    click(&mut h, "Start circle");
    set(&mut h, "radius mm", 6.0);
    set(&mut h, "period s", 2.5);
    click(&mut h, "Start circle");
    click(&mut h, "Line home");
    click(&mut h, "Stop");
    let circle = |radius: f64, period| {
        ClientMessage::Trajectory(TrajectoryRequest::Circle {
            center: None,
            radius,
            period,
            revolutions: None,
        })
    };
    assert_eq!(
        h.state().sent(),
        [
            circle(0.004, 4.0),
            circle(0.006, 2.5),
            ClientMessage::Trajectory(TrajectoryRequest::Home { speed: None }),
            ClientMessage::Trajectory(TrajectoryRequest::Stop),
        ]
    );
}

#[test]
fn the_panel_reflects_mode_limit_wall_and_trajectory() {
    let mut h = harness(&[]);
    h.state_mut()
        .receive(ServerMessage::State(common::circling_with_wall()));
    h.run();
    h.get_by_label("position");
    h.get_by_label("on, ±0.30 A");
    h.get_by_label("on, home -2.00 mm, 1.50 N/mm");
    h.get_by_label("circle, 3.2 s");
}

#[test]
fn the_plots_keep_thirty_seconds_and_show_the_limit_acting() {
    let mut h = harness(&[]);
    let history = common::limiting_history();
    for state in &history {
        h.state_mut().receive(ServerMessage::State(state.clone()));
    }
    h.run();
    // The home state the harness started with (t = 1 s) is older than 30 s before the last.
    assert_eq!(h.state().history().len(), history.len());
    h.get_by_label("Joint 2 · limiting");
    h.get_by_label("Joint 1 · tracking");
    h.get_by_label("limit band ±0.30 A");
    assert_eq!(
        h.get_all_by_label("limiting").count(),
        2,
        "the badge and the legend"
    );
    // 25 s on: what is older than thirty seconds before it goes, the rest and it stay.
    let mut later = history[history.len() - 1].clone();
    later.t += 25.0;
    let kept = history
        .iter()
        .filter(|s| s.t >= later.t - delta_app::history::WINDOW_S)
        .count();
    assert!(
        kept < history.len() && kept > 0,
        "the fixture spans the edge"
    );
    h.state_mut().receive(ServerMessage::State(later));
    assert_eq!(h.state().history().len(), kept + 1, "trimmed to 30 s");
}

#[test]
fn the_panel_shows_the_boards_start_up_and_link_quality_beside_the_connection() {
    let mut state = common::home();
    state.snapshot.startup = delta_core::driver::Startup::Homing;
    state.snapshot.link = Some(delta_core::driver::LinkQuality {
        telemetry_hz: 500.0,
        crc_errors: 3,
        dropped: 1,
        reconnects: 2,
        degraded: false,
    });
    let mut h = harness_with(state);
    h.run();
    h.get_by_label("homing");
    h.get_by_label("500 Hz, 3 CRC errors, 1 dropped, 2 reconnects");
    // The simulator has neither row.
    let mut h = harness(&[]);
    h.run();
    assert!(h.query_by_label("Board link").is_none());
    assert!(h.query_by_label("Start-up").is_none());
}

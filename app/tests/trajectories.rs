//! The Trajectory section: line, waypoints (rows added and removed), and the progress bar.

use crate::common;
use crate::common::ui::{click, set};

use delta_app::DeltaApp;
use delta_core::protocol::{
    ClientMessage, CommandKind, ErrorFrame, ServerMessage, State, TrajectoryKind,
    TrajectoryRequest, TrajectoryState,
};
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT as _, Queryable as _};

fn harness_with(state: State) -> Harness<'static, DeltaApp> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 1400.0))
        .build_eframe(move |cc| DeltaApp::offline(cc, &common::robot(), Some(state)));
    h.get_by_role_and_label(Role::DisclosureTriangle, "Trajectory")
        .click();
    h.run();
    h
}

fn close(a: &[f64; 3], b: &[f64; 3]) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() < 1e-9)
}

#[test]
fn a_line_goes_to_the_point_typed() {
    let mut h = harness_with(common::home());
    let target = common::home().target;
    set(&mut h, "line to x mm", 3.0);
    set(&mut h, "line to z mm", target[2] * 1e3 - 5.0);
    click(&mut h, "Line to");
    let [ClientMessage::Trajectory(TrajectoryRequest::Line { to, speed: None })] = h.state().sent()
    else {
        panic!("not one line: {:?}", h.state().sent())
    };
    assert!(close(to, &[3e-3, target[1], target[2] - 5e-3]), "{to:?}");
}

#[test]
fn waypoints_are_added_removed_and_run_in_order() {
    let mut h = harness_with(common::home());
    assert!(
        h.get_by_role_and_label(Role::Button, "Run waypoints")
            .accesskit_node()
            .is_disabled(),
        "no points yet"
    );
    for _ in 0..3 {
        click(&mut h, "Add point");
    }
    set(&mut h, "point 2 y mm", 4.0);
    click(&mut h, "remove point 1");
    click(&mut h, "Run waypoints");
    let [
        ClientMessage::Trajectory(TrajectoryRequest::Waypoints {
            points,
            speed: None,
        }),
    ] = h.state().sent()
    else {
        panic!("not one waypoints request: {:?}", h.state().sent())
    };
    let t = common::home().target;
    // Each new point 2 mm along X from the one before; the first one removed.
    assert_eq!(points.len(), 2);
    assert!(close(&points[0], &[t[0] + 4e-3, 4e-3, t[2]]), "{points:?}");
    assert!(close(&points[1], &[t[0] + 6e-3, t[1], t[2]]), "{points:?}");
}

#[test]
fn progress_shows_and_a_refusal_shows_here() {
    let mut state = common::home();
    state.trajectory = TrajectoryState {
        kind: TrajectoryKind::Waypoints,
        elapsed: 1.5,
        progress: Some(0.25),
    };
    let mut h = harness_with(state);
    h.get_by_label_contains("waypoints 25%, 1.5 s");
    h.state_mut().receive(ServerMessage::Error(ErrorFrame {
        message: "target unreachable: outside the workspace".into(),
        command: Some(CommandKind::Trajectory),
    }));
    h.run();
    h.get_by_label("server refused: target unreachable: outside the workspace");
}

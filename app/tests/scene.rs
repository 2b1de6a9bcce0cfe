//! The 3D scene's controls, driven as a person would: pan (right-drag, ctrl+drag), "Reset
//! view", dragging the ghost target (which sends `target` commands), the "Workspace" checkbox,
//! and the trail's bound over a long stream. Offline, no GPU; the golden image `scene` shows
//! the grid, axes, ghost, trail, envelope and wall together on lavapipe.

use crate::common;

use delta_app::DeltaApp;
use delta_app::view3d::trail;
use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::{ClientMessage, JointStatus, ServerMessage, State, Target};
use egui::{Modifiers, PointerButton, Pos2, Vec2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use nalgebra::Vector3;

fn harness() -> Harness<'static, DeltaApp> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_eframe(|cc| DeltaApp::offline(cc, &common::robot(), Some(common::home())))
}

fn kin() -> DeltaKinematics {
    DeltaKinematics::new(&common::robot().geometry)
}

/// The middle of the 3D view, points.
fn view_centre(h: &Harness<'_, DeltaApp>) -> Pos2 {
    h.state().view3d().rect().expect("drawn").center()
}

/// Presses `button` at `from`, moves by `by` in four steps, lets go; `modifiers` held throughout.
fn drag(
    h: &mut Harness<'_, DeltaApp>,
    button: PointerButton,
    modifiers: Modifiers,
    from: Pos2,
    by: Vec2,
) {
    h.event(egui::Event::ModifiersChanged(modifiers));
    h.event(egui::Event::PointerMoved(from));
    h.event(egui::Event::PointerButton {
        pos: from,
        button,
        pressed: true,
        modifiers,
    });
    h.run();
    for step in 1..=4 {
        h.event(egui::Event::PointerMoved(from + by * (step as f32 / 4.0)));
        h.run();
    }
    h.event(egui::Event::PointerButton {
        pos: from + by,
        button,
        pressed: false,
        modifiers,
    });
    h.event(egui::Event::ModifiersChanged(Modifiers::NONE));
    h.run();
}

/// The absolute targets sent so far, m.
fn targets(h: &Harness<'_, DeltaApp>) -> Vec<Vector3<f64>> {
    h.state()
        .sent()
        .iter()
        .filter_map(|m| match m {
            ClientMessage::Target(Target { x, y, z }) => Some(Vector3::new(*x, *y, *z)),
            _ => None,
        })
        .collect()
}

#[test]
fn right_drag_and_ctrl_drag_pan_and_reset_view_restores_the_framing() {
    let mut h = harness();
    let framed = *h.state().camera();
    // Away from the ghost, which a primary press on would pick.
    let from = view_centre(&h) + egui::vec2(-200.0, 100.0);
    drag(
        &mut h,
        PointerButton::Secondary,
        Modifiers::NONE,
        from,
        egui::vec2(80.0, 0.0),
    );
    let panned = *h.state().camera();
    assert_ne!(panned.target, framed.target, "the centre moved");
    assert_eq!(
        (panned.yaw, panned.pitch, panned.distance),
        (framed.yaw, framed.pitch, framed.distance),
        "a pan does not orbit or zoom"
    );
    drag(
        &mut h,
        PointerButton::Primary,
        Modifiers::CTRL,
        from,
        egui::vec2(0.0, 60.0),
    );
    let again = *h.state().camera();
    assert!(
        again.target[2] != panned.target[2],
        "dragging down moves the centre up or down"
    );
    assert_eq!(again.yaw, framed.yaw);
    assert!(h.state().sent().is_empty(), "{:?}", h.state().sent());

    h.get_by_label(delta_app::view3d::RESET_VIEW).click();
    h.run();
    assert_eq!(*h.state().camera(), framed);
}

#[test]
fn dragging_the_ghost_sends_targets_across_and_alt_drag_up() {
    let mut h = harness();
    let home = Vector3::from(common::home().target);
    let rect = h.state().view3d().rect().expect("drawn");
    let camera = *h.state().camera();
    let ghost = camera
        .project(rect, home.cast::<f32>())
        .expect("the target is in view");
    drag(
        &mut h,
        PointerButton::Primary,
        Modifiers::NONE,
        ghost,
        egui::vec2(40.0, 0.0),
    );
    let sent = targets(&h);
    assert!(!sent.is_empty(), "{:?}", h.state().sent());
    let last = sent[sent.len() - 1];
    assert!(
        (last.z - home.z).abs() < 1e-9,
        "across, at the target's height: {last:?}"
    );
    let (right, _) = camera.screen_axes();
    assert!(
        (last - home).dot(&right.cast::<f64>()) > 1e-3,
        "with the pointer: {last:?}"
    );
    assert!(kin().is_reachable(&last));
    assert_eq!(
        h.state().camera().yaw,
        camera.yaw,
        "a ghost drag does not orbit"
    );
    assert_eq!(h.state().view3d().ghost_goal(), None, "let go");

    drag(
        &mut h,
        PointerButton::Primary,
        Modifiers::ALT,
        ghost,
        egui::vec2(0.0, -30.0),
    );
    let up = targets(&h);
    let last = up[up.len() - 1];
    assert_eq!([last.x, last.y], [home.x, home.y], "straight up");
    assert!(last.z > home.z + 1e-3, "{last:?}");
    assert!(kin().is_reachable(&last));
    assert!(
        !h.state()
            .sent()
            .iter()
            .any(|m| matches!(m, ClientMessage::Push(_) | ClientMessage::Jog(_))),
        "{:?}",
        h.state().sent()
    );
}

#[test]
fn the_workspace_checkbox_hides_and_shows_the_envelope() {
    let mut h = harness();
    assert!(h.state().view3d().shows_envelope());
    h.get_by_label(delta_app::view3d::WORKSPACE).click();
    h.run();
    assert!(!h.state().view3d().shows_envelope());
    h.get_by_label(delta_app::view3d::WORKSPACE).click();
    h.run();
    assert!(h.state().view3d().shows_envelope());
}

#[test]
fn the_trail_stays_bounded_over_a_long_stream() {
    let mut h = harness();
    let base = common::home();
    // Twenty seconds of a 4 mm circle at 1 Hz, streamed at 1 kHz.
    for k in 0..20_000u32 {
        let t = 1.0 + f64::from(k) * 1e-3;
        let a = std::f64::consts::TAU * t;
        let mut s = base.clone();
        s.t = t;
        s.ee = [
            base.ee[0] + 4e-3 * a.cos(),
            base.ee[1] + 4e-3 * a.sin(),
            base.ee[2],
        ];
        h.state_mut().receive(ServerMessage::State(s));
    }
    h.run();
    let n = h.state().view3d().trail().len();
    // Five seconds of 25 mm laps with points at least 0.5 mm apart.
    assert!(n > 100 && n <= 260 && n <= trail::MAX_POINTS + 1, "{n}");
}

/// Three quarters of an 8 mm circle around home at the target's height, the platform trailing
/// the target: grid, axes, the workspace envelope, the ghost ahead of the platform and the
/// fading trail behind it. (The wall's plane is in the `controls` snapshot: here it would cover
/// the small workspace.)
pub(crate) fn circling_history() -> Vec<State> {
    let kin = kin();
    let home = kin.home().expect("home").p;
    let at = |phase: f64| home + 8e-3 * Vector3::new(phase.cos(), phase.sin(), 0.0);
    let mut states = Vec::new();
    for k in 0..=90 {
        let t = 1.0 + f64::from(k) * 0.05;
        let phase = std::f64::consts::TAU * 0.75 * f64::from(k) / 90.0;
        let (Ok(now), Ok(ahead)) = (kin.inverse(&at(phase)), kin.inverse(&at(phase + 0.5))) else {
            continue;
        };
        let mut s = common::state(
            now.theta(),
            ahead.theta(),
            [0.5, 0.6, 0.55],
            [JointStatus::Tracking; 3],
        );
        s.t = t;
        states.push(s);
    }
    states
}

//! Clicks and key presses on the app, checked against the exact commands it would send.
//! No server and no GPU: the app runs offline and collects its commands in an outbox.
//! (The Control, Wall and Trajectory sections are in `controls.rs`.)

use crate::common;
use crate::common::ui::click;

use delta_app::DeltaApp;
use delta_core::protocol::{
    Ack, ClientMessage, Jog, JogVelocity, JointStatus, Push, ServerMessage,
};
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;

fn harness() -> Harness<'static, DeltaApp> {
    Harness::builder()
        // Tall enough for the Push section under the top bar without scrolling.
        .with_size(egui::vec2(1280.0, 1000.0))
        .build_eframe(|cc| DeltaApp::offline(cc, &common::robot(), Some(common::home())))
}

/// Opens (or closes) the panel section `title`.
fn toggle_section(h: &mut Harness<'_, DeltaApp>, title: &str) {
    h.get_by_role_and_label(Role::DisclosureTriangle, title)
        .click();
    h.run();
}

/// Clicks the button `label` (a section header may share its name).
fn jog(dx: f64, dy: f64, dz: f64) -> ClientMessage {
    ClientMessage::Jog(Jog { dx, dy, dz })
}

fn push(fx: f64, fy: f64, fz: f64) -> ClientMessage {
    ClientMessage::Push(Push { fx, fy, fz })
}

/// The pushes sent so far.
fn pushes(h: &Harness<'_, DeltaApp>) -> Vec<Push> {
    h.state()
        .sent()
        .iter()
        .filter_map(|m| match m {
            ClientMessage::Push(p) => Some(*p),
            _ => None,
        })
        .collect()
}

#[test]
fn plus_x_jogs_one_millimetre_by_default() {
    let mut h = harness();
    h.get_by_label("+X").click();
    h.run();
    assert_eq!(h.state().sent(), [jog(0.001, 0.0, 0.0)]);
}

#[test]
fn the_step_selector_sets_the_jog_size() {
    let mut h = harness();
    h.get_by_label("0.5 mm").click();
    h.run();
    assert_eq!(h.state().step_mm(), 0.5);
    h.get_by_label("-Z").click();
    h.run();
    assert_eq!(h.state().sent(), [jog(0.0, 0.0, -0.0005)]);
}

#[test]
fn estop_home_and_reset_buttons() {
    let mut h = harness();
    for label in ["E-STOP", "Reset", "Home"] {
        h.get_by_label(label).click();
        h.run();
    }
    assert_eq!(
        h.state().sent(),
        [
            ClientMessage::Estop,
            ClientMessage::Reset,
            ClientMessage::Home
        ]
    );
}

#[test]
fn keys_jog_one_step_per_press() {
    let mut h = harness();
    h.key_press(egui::Key::ArrowUp);
    h.run();
    assert_eq!(h.state().sent(), [jog(0.0, 0.001, 0.0)]);
    for key in [egui::Key::ArrowLeft, egui::Key::PageUp] {
        h.key_press(key);
        h.run();
    }
    assert_eq!(
        h.state().sent()[1..],
        [jog(-0.001, 0.0, 0.0), jog(0.0, 0.0, 0.001)]
    );
}

#[test]
fn keys_still_jog_after_a_button_took_focus() {
    let mut h = harness();
    h.get_by_label("+Y").click();
    h.run();
    h.key_press(egui::Key::ArrowDown);
    h.run();
    assert_eq!(
        h.state().sent(),
        [jog(0.0, 0.001, 0.0), jog(0.0, -0.001, 0.0)]
    );
}

#[test]
fn server_frames_update_the_panel() {
    let mut h = harness();
    h.state_mut()
        .receive(ServerMessage::State(common::estopped()));
    h.run();
    assert_eq!(h.state().state().map(|s| s.estop), Some(true));
    assert_eq!(
        h.get_all_by_label("estop").count(),
        3,
        "one status per joint"
    );
    h.get_by_label_contains("E-STOP LATCHED");
    let held = h.state().state().expect("a state");
    assert!(
        held.joints.iter().all(|j| j.status == JointStatus::Estop),
        "the app holds the frame's joint statuses: {:?}",
        held.joints.iter().map(|j| j.status).collect::<Vec<_>>()
    );
    // The panel offers the way out it names, and nothing was sent on the frame's account.
    assert!(h.state().sent().is_empty(), "{:?}", h.state().sent());
    click(&mut h, "Reset");
    assert_eq!(h.state().sent(), [ClientMessage::Reset]);
}

#[test]
fn the_push_panel_sends_what_was_set_and_release_sends_zeros() {
    let mut h = harness();
    toggle_section(&mut h, "Push");
    // Set as a person (or a screen reader) would: the drag values take a value each.
    h.get_by_label("Fx").set_value_accesskit(3.0);
    h.run();
    h.get_by_label("Fz").set_value_accesskit(-2.5);
    h.run();
    assert_eq!(h.state().push_force(), [3.0, 0.0, -2.5]);
    click(&mut h, "Push");
    h.get_by_label("Release").click();
    h.run();
    assert_eq!(
        h.state().sent(),
        [push(3.0, 0.0, -2.5), push(0.0, 0.0, 0.0)]
    );
}

#[test]
fn the_push_panel_keeps_to_its_range() {
    let mut h = harness();
    toggle_section(&mut h, "Push");
    // Past the slider's ±10 N: it stops at the edge, and that is what goes out.
    h.get_by_label("Fy").set_value_accesskit(40.0);
    h.run();
    assert_eq!(h.state().push_force(), [0.0, 10.0, 0.0]);
    click(&mut h, "Push");
    assert_eq!(h.state().sent(), [push(0.0, 10.0, 0.0)]);
    // Typed in: clamped the same way, and what is not a number reads as none.
    h.state_mut().set_push_force([f64::NAN, -99.0, 1.5]);
    h.run();
    assert_eq!(h.state().push_force(), [0.0, -10.0, 1.5]);
    click(&mut h, "Push");
    assert_eq!(h.state().sent()[1..], [push(0.0, -10.0, 1.5)]);
}

#[test]
fn the_panel_shows_the_applied_push_and_the_drive() {
    let mut h = harness();
    h.state_mut()
        .receive(ServerMessage::State(common::pushed()));
    h.run();
    h.get_by_label("3.61 N");
    toggle_section(&mut h, "Push");
    h.get_by_label("( 3.00,  0.00, -2.00) N");
    h.get_by_label("|F| 3.61 N");
    h.get_by_label("-212");
    h.get_by_label(" 0.38");
    h.state_mut().receive(ServerMessage::Ack(Ack {
        command: delta_core::protocol::CommandKind::Push,
        target: [0.0, 0.0, 0.16],
        clamped: false,
    }));
    h.run();
    h.get_by_label("push accepted");
}

#[test]
fn shift_drag_pushes_by_hand_and_lets_go_on_release() {
    let mut h = harness();
    let yaw = h.state().camera().yaw;
    let start = egui::pos2(800.0, 400.0);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    h.event(egui::Event::PointerMoved(start));
    h.drag_at(start);
    h.run();
    for step in 1..=4 {
        h.event(egui::Event::PointerMoved(
            start + egui::vec2(25.0 * step as f32, 0.0),
        ));
        h.run();
    }
    let held = h.state().hand_push().expect("pushing by hand");
    // 100 points to the right: 5 N along the screen's right, in the horizontal plane.
    let magnitude = held.iter().map(|c| c * c).sum::<f64>().sqrt();
    assert!((magnitude - 5.0).abs() < 0.02, "{held:?}");
    assert!(held[2].abs() < 1e-9, "{held:?}");
    h.drop_at(start + egui::vec2(100.0, 0.0));
    h.run();
    assert_eq!(h.state().hand_push(), None);
    let sent = pushes(&h);
    assert!(sent.len() >= 2, "{sent:?}");
    let last_held = sent[sent.len() - 2];
    assert_eq!([last_held.fx, last_held.fy, last_held.fz], held);
    assert_eq!(sent.last(), Some(&Push::default()), "released on mouse-up");
    assert_eq!(h.state().camera().yaw, yaw, "a push does not orbit");
}

#[test]
fn a_plain_drag_orbits_and_pushes_nothing() {
    let mut h = harness();
    let yaw = h.state().camera().yaw;
    let start = egui::pos2(800.0, 400.0);
    h.event(egui::Event::PointerMoved(start));
    h.drag_at(start);
    h.run();
    for step in 1..=4 {
        h.event(egui::Event::PointerMoved(
            start + egui::vec2(25.0 * step as f32, 0.0),
        ));
        h.run();
    }
    h.drop_at(start + egui::vec2(100.0, 0.0));
    h.run();
    assert!(h.state().sent().is_empty(), "{:?}", h.state().sent());
    assert!(
        h.state().camera().yaw < yaw,
        "dragging right turns the view"
    );
}

/// The continuous jogs sent so far.
fn velocities(h: &Harness<'_, DeltaApp>) -> Vec<[f64; 3]> {
    h.state()
        .sent()
        .iter()
        .filter_map(|m| match m {
            ClientMessage::JogVelocity(v) => Some([v.vx, v.vy, v.vz]),
            _ => None,
        })
        .collect()
}

/// A harness whose frames are 50 ms apart, so the 100 ms refresh of a held jog can be counted.
fn fast_harness() -> Harness<'static, DeltaApp> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .with_step_dt(0.05)
        .build_eframe(|cc| DeltaApp::offline(cc, &common::robot(), Some(common::home())))
}

#[test]
fn shift_and_a_held_key_jog_continuously_until_let_go() {
    let mut h = fast_harness();
    let key = |pressed| egui::Event::Key {
        key: egui::Key::ArrowRight,
        physical_key: None,
        pressed,
        repeat: false,
        modifiers: egui::Modifiers::SHIFT,
    };
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    h.event(key(true));
    h.step();
    h.step();
    // Held for a second with no key events at all: the app refreshes on its own.
    h.run_steps(20);
    let held = velocities(&h);
    assert!(
        (9..=12).contains(&held.len()),
        "about one refresh per 100 ms for a second: {held:?}"
    );
    assert!(held.iter().all(|v| *v == [0.01, 0.0, 0.0]), "{held:?}");
    assert!(
        !h.state()
            .sent()
            .iter()
            .any(|m| matches!(m, ClientMessage::Jog(_))),
        "no step jog with Shift"
    );
    h.event(key(false));
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.run_steps(10);
    let all = velocities(&h);
    assert_eq!(all.len(), held.len() + 1, "exactly one stop: {all:?}");
    assert_eq!(all.last(), Some(&[0.0; 3]));
    assert_eq!(
        h.state().sent().last(),
        Some(&ClientMessage::JogVelocity(JogVelocity::default()))
    );
}

#[test]
fn a_window_that_loses_focus_stops_a_continuous_jog() {
    let mut h = fast_harness();
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    h.event(egui::Event::Key {
        key: egui::Key::PageUp,
        physical_key: None,
        pressed: true,
        repeat: false,
        modifiers: egui::Modifiers::SHIFT,
    });
    h.run_steps(4);
    assert!(velocities(&h).iter().all(|v| *v == [0.0, 0.0, 0.01]));
    // No key-up ever comes: the window went away with the key still down.
    h.event(egui::Event::WindowFocused(false));
    h.run_steps(4);
    assert_eq!(velocities(&h).last(), Some(&[0.0; 3]));
    let before = velocities(&h).len();
    h.run_steps(4);
    assert_eq!(velocities(&h).len(), before, "and nothing after");
}

#[test]
fn hold_to_move_makes_the_jog_buttons_continuous() {
    let mut h = fast_harness();
    h.get_by_label("hold to move").click();
    h.run();
    h.get_by_label("speed mm/s").set_value_accesskit(5.0);
    h.run();
    let button = h.get_by_label("-Z").rect().center();
    h.hover_at(button);
    h.drag_at(button);
    h.run_steps(10);
    let held = velocities(&h);
    assert!((4..=7).contains(&held.len()), "{held:?}");
    assert!(held.iter().all(|v| *v == [0.0, 0.0, -0.005]), "{held:?}");
    h.drop_at(button);
    h.run_steps(4);
    let all = velocities(&h);
    assert_eq!(all.len(), held.len() + 1, "{all:?}");
    assert_eq!(all.last(), Some(&[0.0; 3]));
    assert!(
        !h.state()
            .sent()
            .iter()
            .any(|m| matches!(m, ClientMessage::Jog(_))),
        "a held button does not also step: {:?}",
        h.state().sent()
    );
}

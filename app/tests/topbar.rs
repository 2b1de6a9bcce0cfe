//! The top bar: the E-STOP and Reset always in view, Space and Escape latching the e-stop (and
//! Space never clicking a focused button instead), the latency indicator and the compliance
//! tally beside the joints' badges.

use crate::common;

use delta_app::DeltaApp;
use delta_core::protocol::{ClientMessage, JointStatus, ServerMessage};
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;

/// A short window: the side panel scrolls, the top bar does not.
fn harness(height: f32) -> Harness<'static, DeltaApp> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, height))
        .build_eframe(|cc| DeltaApp::offline(cc, &common::robot(), Some(common::home())))
}

#[test]
fn the_estop_is_in_view_in_a_short_window() {
    let mut h = harness(360.0);
    // Open every section so the panel is far taller than the window.
    for title in ["Push", "Control", "Wall", "Trajectory"] {
        h.get_by_role_and_label(Role::DisclosureTriangle, title)
            .click();
        h.run();
    }
    let estop = h.get_by_role_and_label(Role::Button, "E-STOP");
    let bounds = estop.rect();
    assert!(
        bounds.max.y <= 360.0 && bounds.min.y >= 0.0,
        "the E-STOP is on screen: {bounds:?}"
    );
    // The side panel does not fit: its last section's buttons are scrolled out of view.
    assert!(
        h.query_by_role_and_label(Role::Button, "Stop").is_none(),
        "the panel fits the window, so this shows nothing"
    );
    estop.click();
    h.run();
    h.get_by_role_and_label(Role::Button, "Reset").click();
    h.run();
    assert_eq!(
        h.state().sent(),
        [ClientMessage::Estop, ClientMessage::Reset]
    );
}

#[test]
fn space_and_escape_latch_the_estop() {
    let mut h = harness(800.0);
    h.key_press(egui::Key::Space);
    h.run();
    h.key_press(egui::Key::Escape);
    h.run();
    assert_eq!(
        h.state().sent(),
        [ClientMessage::Estop, ClientMessage::Estop]
    );
}

#[test]
fn space_does_not_click_the_focused_button() {
    let mut h = harness(800.0);
    // Reset takes the keyboard focus when clicked; Space would click it again.
    h.get_by_role_and_label(Role::Button, "Reset").click();
    h.run();
    h.get_by_role_and_label(Role::Button, "Reset").focus();
    h.run();
    h.key_press(egui::Key::Space);
    h.run();
    assert_eq!(
        h.state().sent(),
        [ClientMessage::Reset, ClientMessage::Estop]
    );
}

#[test]
fn space_is_a_space_while_typing() {
    let mut h = harness(800.0);
    let name = h.get_by_label("as");
    name.focus();
    h.run();
    h.key_press(egui::Key::Space);
    h.run();
    assert!(
        !h.state().sent().contains(&ClientMessage::Estop),
        "{:?}",
        h.state().sent()
    );
    // Escape latches whatever has the keyboard.
    h.key_press(egui::Key::Escape);
    h.run();
    assert_eq!(h.state().sent(), [ClientMessage::Estop]);
}

#[test]
fn the_bar_says_latched_and_limiting_and_the_tally_counts_limit_events() {
    let mut h = harness(800.0);
    h.get_by_label_contains("limit events 0 (0, 0, 0)");
    let mut limiting = common::home();
    limiting.t += 1.0;
    limiting.joints[1].status = JointStatus::Limiting;
    h.state_mut()
        .receive(ServerMessage::State(limiting.clone()));
    let mut tracking = limiting.clone();
    tracking.t += 1.0;
    tracking.joints[1].status = JointStatus::Tracking;
    h.state_mut().receive(ServerMessage::State(tracking));
    h.run();
    h.get_by_label("limit events 1 (0, 1, 0), limiting 50.0% of 2 s");
    assert!(h.query_by_label("LIMITING").is_none(), "not limiting now");
    h.state_mut().receive(ServerMessage::State(limiting));
    h.state_mut()
        .receive(ServerMessage::State(common::estopped()));
    h.run();
    h.get_by_label("e-stop latched");
}

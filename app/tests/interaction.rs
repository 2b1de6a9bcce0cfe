//! Clicks and key presses on the app, checked against the exact commands it would send.
//! No server and no GPU: the app runs offline and collects its commands in an outbox.

mod common;

use delta_app::DeltaApp;
use delta_core::protocol::{ClientMessage, Jog, JointStatus, ServerMessage};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;

fn harness() -> Harness<'static, DeltaApp> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_eframe(|cc| DeltaApp::offline(cc, &common::robot(), Some(common::home())))
}

fn jog(dx: f64, dy: f64, dz: f64) -> ClientMessage {
    ClientMessage::Jog(Jog { dx, dy, dz })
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
    for label in ["E-stop", "Reset", "Home"] {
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
    assert!(
        common::estopped()
            .joints
            .iter()
            .all(|j| j.status == JointStatus::Estop)
    );
}

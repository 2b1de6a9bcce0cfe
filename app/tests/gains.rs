//! The gains fields: typed, checked as the server checks them, applied per joint; the server's
//! refusal shown beside them.

use crate::common;

use delta_app::DeltaApp;
use delta_core::protocol::{
    Ack, ClientMessage, CommandKind, ErrorFrame, GainsRequest, ServerMessage,
};
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;

fn harness() -> Harness<'static, DeltaApp> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 1400.0))
        .build_eframe(|cc| DeltaApp::offline(cc, &common::robot(), Some(common::home())));
    h.get_by_role_and_label(Role::DisclosureTriangle, "Control")
        .click();
    h.run();
    h
}

fn type_into(h: &mut Harness<'_, DeltaApp>, label: &str, text: &str) {
    h.get_by_label(label).set_text_value_accesskit(text);
    h.run();
}

fn apply(h: &mut Harness<'_, DeltaApp>) {
    h.get_by_role_and_label(Role::Button, "Apply gains").click();
    h.run();
}

#[test]
fn typed_gains_go_to_their_joint() {
    let mut h = harness();
    let gains = common::home().gains;
    type_into(&mut h, "joint 2 Kp", "1.25");
    apply(&mut h);
    assert_eq!(
        h.state().sent(),
        [ClientMessage::Gains(GainsRequest {
            joint: Some(1),
            kp: Some(1.25),
            ki: Some(gains.ki[1]),
            kd: Some(gains.kd[1]),
            ..GainsRequest::default()
        })]
    );
}

#[test]
fn gains_out_of_range_are_not_sent_and_say_why() {
    let mut h = harness();
    type_into(&mut h, "joint 3 Kd", "5");
    apply(&mut h);
    assert!(h.state().sent().is_empty(), "{:?}", h.state().sent());
    h.get_by_label_contains("joint 3: kd");
    type_into(&mut h, "joint 3 Kd", "fast");
    apply(&mut h);
    h.get_by_label_contains("is not a number");
    assert!(h.state().sent().is_empty());
}

#[test]
fn the_servers_refusal_shows_beside_the_gains_until_accepted() {
    let mut h = harness();
    type_into(&mut h, "joint 1 Ki", "10");
    apply(&mut h);
    assert_eq!(h.state().sent().len(), 1);
    h.state_mut().receive(ServerMessage::Error(ErrorFrame {
        message: "the board cannot take these gains".into(),
        command: Some(CommandKind::Gains),
    }));
    h.state_mut().receive(ServerMessage::State(common::home()));
    h.run();
    h.get_by_label("server refused: the board cannot take these gains");
    // The field shows the server's value again.
    let ki = common::home().gains.ki[0];
    assert_eq!(h.state().controls().gains.text[0][1], format!("{ki}"));
    h.state_mut().receive(ServerMessage::Ack(Ack {
        command: CommandKind::Gains,
        target: common::home().target,
        clamped: false,
    }));
    h.run();
    assert!(
        h.query_by_label("server refused: the board cannot take these gains")
            .is_none()
    );
}

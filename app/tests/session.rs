//! The replay timeline and the operator model, clicked as a person would, checked against the
//! exact commands the app would send (offline, no GPU): a replay steers by play, pause, speed and
//! seek and greys out everything that moves the robot; `Take control` claims, `Release control`
//! releases, and the panel says who holds control.

use crate::common;
use crate::common::ui::click;

use delta_app::DeltaApp;
use delta_core::protocol::{
    Ack, Claim, ClientMessage, CommandKind, Dropped, ReplayControl, ServerMessage, State,
    TraceBatch, TraceSample,
};
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT as _, Queryable as _};

fn harness_with(state: State) -> Harness<'static, DeltaApp> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 1400.0))
        .build_eframe(move |cc| DeltaApp::offline(cc, &common::robot(), Some(state)))
}

fn disabled(h: &Harness<'_, DeltaApp>, label: &str) -> bool {
    h.get_by_label(label).accesskit_node().is_disabled()
}

fn ack(command: CommandKind) -> ServerMessage {
    ServerMessage::Ack(Ack {
        command,
        target: [0.0, 0.0, 0.16],
        clamped: false,
    })
}

fn replay(control: ReplayControl) -> ClientMessage {
    ClientMessage::Replay(control)
}

#[test]
fn a_replay_shows_its_timeline_and_steers_it() {
    let mut h = harness_with(common::replaying());
    h.get_by_label("01:23.4 / 05:00.0");
    click(&mut h, "Pause");
    click(&mut h, "2×");
    h.get_by_role_and_label(Role::Slider, "position")
        .set_value_accesskit(120.0);
    h.run();
    assert_eq!(
        h.state().sent(),
        [
            replay(ReplayControl::Pause),
            replay(ReplayControl::Play { speed: Some(2.0) }),
            replay(ReplayControl::Seek { position: 120.0 }),
        ]
    );
    // Paused, the toggle plays on at the same speed.
    let mut paused = common::replaying();
    if let Some(r) = paused.replay.as_mut() {
        r.paused = true;
        r.speed = 0.25;
    }
    h.state_mut().receive(ServerMessage::State(paused));
    h.run();
    click(&mut h, "Play");
    assert_eq!(
        h.state().sent().last(),
        Some(&replay(ReplayControl::Play { speed: None }))
    );
    assert!(
        h.query_by_label("replay accepted").is_none(),
        "no note for what the timeline shows"
    );
    h.state_mut().receive(ack(CommandKind::Replay));
    h.run();
    assert!(h.query_by_label("replay accepted").is_none());
}

#[test]
fn a_live_robot_has_no_timeline() {
    let h = harness_with(common::home());
    assert!(
        h.query_by_role_and_label(Role::Slider, "position")
            .is_none()
    );
    assert!(h.query_by_label("replay: read-only").is_none());
}

#[test]
fn a_replay_is_read_only_but_the_estop_stays() {
    let mut h = harness_with(common::replaying());
    h.get_by_label("replay: read-only");
    for label in ["+X", "-Z", "Home", "Reset"] {
        assert!(disabled(&h, label), "{label} is live in a replay");
    }
    for section in ["Trajectory", "Control"] {
        h.get_by_role_and_label(Role::DisclosureTriangle, section)
            .click();
        h.run();
    }
    for label in ["Start circle", "Line home", "Impedance"] {
        assert!(disabled(&h, label), "{label} is live in a replay");
    }
    assert!(!disabled(&h, "E-STOP"));
    assert!(!disabled(&h, "Pause"));
    // Keys jog no more than the buttons do; the note says why.
    h.key_press(egui::Key::ArrowUp);
    h.run();
    h.get_by_label("replay: read-only: jog not sent");
    click(&mut h, "E-STOP");
    assert_eq!(h.state().sent(), [ClientMessage::Estop]);
}

#[test]
fn take_control_claims_and_release_releases() {
    let mut h = harness_with(common::home());
    h.get_by_label("control: nobody");
    h.get_by_label("as").set_text_value_accesskit("alice");
    h.run();
    click(&mut h, "Take control");
    assert_eq!(
        h.state().sent(),
        [ClientMessage::Claim(Claim {
            name: Some("alice".into())
        })]
    );
    assert!(h.state().session().asking());
    h.state_mut().receive(ack(CommandKind::Claim));
    let mut held = common::home();
    held.operator = Some("alice".into());
    h.state_mut().receive(ServerMessage::State(held.clone()));
    h.run();
    h.get_by_label("control: you");
    h.get_by_label_contains("you hold control");
    assert!(!disabled(&h, "+X"), "the operator moves the robot");
    click(&mut h, "Release control");
    assert_eq!(h.state().sent().last(), Some(&ClientMessage::Release));
    // A frame from before the release still names alice: not a lock.
    h.state_mut().receive(ServerMessage::State(held));
    h.run();
    h.get_by_label("control: nobody");
    assert!(!disabled(&h, "+X"));
}

#[test]
fn someone_elses_control_is_shown_and_locks_the_motion_controls() {
    let mut bob = common::home();
    bob.operator = Some("bob".into());
    let mut h = harness_with(bob);
    h.get_by_label("control: bob");
    h.get_by_label("control is held by bob");
    assert!(disabled(&h, "+X") && disabled(&h, "Home"));
    assert!(!disabled(&h, "E-STOP") && !disabled(&h, "Take control"));
    // Nor may anyone else steer bob's replay.
    let mut replay = common::replaying();
    replay.operator = Some("bob".into());
    h.state_mut().receive(ServerMessage::State(replay));
    h.run();
    assert!(disabled(&h, "Pause") && disabled(&h, "2×"));
    h.get_by_label("replay: read-only");
    h.get_by_label("control is held by bob");
    h.state_mut().receive(ServerMessage::State(common::home()));
    h.run();
    let mut bob = common::home();
    bob.operator = Some("bob".into());
    h.state_mut().receive(ServerMessage::State(bob));
    h.run();
    click(&mut h, "Take control");
    assert_eq!(
        h.state().sent(),
        [ClientMessage::Claim(Claim {
            name: Some("operator".into())
        })]
    );
    h.state_mut()
        .receive(ServerMessage::Error(delta_core::protocol::ErrorFrame {
            message: "control is held by bob; ask them to release it".into(),
            command: Some(CommandKind::Claim),
        }));
    h.run();
    h.get_by_label_contains("claim refused: control is held by bob");
    assert!(!disabled(&h, "Take control"), "may ask again");
}

#[test]
fn dropped_frames_and_lost_samples_are_counted() {
    let mut h = harness_with(common::home());
    for (frames, total) in [(4, 4), (8, 12)] {
        h.state_mut()
            .receive(ServerMessage::Dropped(Dropped { frames, total }));
    }
    h.run();
    h.get_by_label("dropped 12 frames");
    h.state_mut().receive(ServerMessage::Trace(TraceBatch {
        samples: Vec::new(),
        lost: 5,
    }));
    h.run();
    h.get_by_label("dropped 12 frames, lost 5 trace samples");
}

#[test]
fn trace_batches_feed_the_plots_at_full_rate() {
    let mut h = harness_with(common::home());
    let t0 = common::home().t;
    let samples: Vec<TraceSample> = (1..=330)
        .map(|k| TraceSample {
            seq: k,
            t: t0 + k as f64 * 1e-3,
            t_ns: 0,
            current: [0.5; 3],
            current_expected: [0.4; 3],
            theta: [0.1; 3],
            pwm: [40; 3],
        })
        .collect();
    for batch in samples.chunks(33) {
        h.state_mut().receive(ServerMessage::Trace(TraceBatch {
            samples: batch.to_vec(),
            lost: 0,
        }));
    }
    h.run();
    assert_eq!(
        h.state().history().len(),
        330,
        "every sample, not 60 a second"
    );
    assert!(h.state().history().traced());
    assert!(h.state().sent().is_empty(), "offline asks for nothing");
}

#[test]
fn dragging_the_slider_seeks_once_when_let_go() {
    let mut h = harness_with(common::replaying());
    let rect = h.get_by_role_and_label(Role::Slider, "position").rect();
    let from = egui::pos2(rect.left() + 0.1 * rect.width(), rect.center().y);
    h.hover_at(from);
    h.drag_at(from);
    h.run();
    for step in 1..=4 {
        let x = rect.left() + (0.1 + 0.2 * step as f32) * rect.width();
        h.event(egui::Event::PointerMoved(egui::pos2(x, rect.center().y)));
        h.run();
    }
    assert!(h.state().sent().is_empty(), "{:?}", h.state().sent());
    let to = egui::pos2(rect.left() + 0.9 * rect.width(), rect.center().y);
    h.drop_at(to);
    h.run();
    let sent = h.state().sent();
    let [ClientMessage::Replay(ReplayControl::Seek { position })] = sent else {
        panic!("one seek: {sent:?}");
    };
    assert!((position - 270.0).abs() < 15.0, "{position}");
}

//! The link without a server: unreadable and unknown frames, the offline outbox, the demo
//! fallback, the titles, the token check, redials.

use super::*;

#[test]
fn bad_frames_are_dropped() {
    for bad in [
        "",
        "nope",
        "{}",
        r#"{"type":"fly"}"#,
        r#"{"type":"state","seq":"x"}"#,
        "[1,2]",
    ] {
        assert!(
            matches!(parse_frame(bad), Incoming::Unreadable { .. }),
            "{bad}"
        );
    }
}

#[test]
fn unknown_fields_are_ignored() {
    let frame = r#"{"type":"ack","command":"jog","target":[0,0,0.16],"clamped":false,"new":1}"#;
    let Incoming::Message(message) = parse_frame(frame) else {
        panic!("refused")
    };
    assert!(matches!(*message, ServerMessage::Ack(_)));
    let Incoming::Unreadable { kind, .. } = parse_frame(r#"{"type":"fly"}"#) else {
        panic!("read")
    };
    assert_eq!(kind.as_deref(), Some("fly"));
}

#[test]
fn offline_keeps_what_is_sent() {
    let mut c = Connection::offline();
    assert!(c.send(ClientMessage::Home));
    assert_eq!(c.outbox(), [ClientMessage::Home]);
    assert_eq!(c.status(), LinkStatus::Offline);
    assert!(c.poll(0.0).is_empty());
}

#[test]
fn no_server_turns_into_the_demo() {
    let mut c = Connection::live_or_demo("ws://127.0.0.1:9/ws", || {});
    let mut seen = Vec::new();
    let mut now = 100.0;
    while now < 100.0 + FALLBACK_AFTER_S + 1.0 && c.status() != LinkStatus::Demo {
        seen.extend(c.poll(now));
        now += 0.05;
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    assert_eq!(c.status(), LinkStatus::Demo, "{seen:?}");
    assert!(
        now >= 100.0 + FALLBACK_AFTER_S,
        "not before its time: {now}"
    );
    seen.extend(c.poll(now + 0.02));
    assert!(
        seen.contains(&Incoming::Status(LinkStatus::Demo)),
        "{seen:?}"
    );
    let hello =
        |i: &Incoming| matches!(i, Incoming::Message(m) if matches!(**m, ServerMessage::Hello(_)));
    assert!(seen.iter().any(hello), "the demo says hello");
    assert!(c.send(ClientMessage::Home));
    assert_eq!(c.poll_in(now), Some(0.0));
    // A plain link never does.
    let mut plain = Connection::live("ws://127.0.0.1:9/ws", || {});
    plain.poll(0.0);
    plain.poll(1e6);
    assert!(matches!(plain, Connection::Live(_)));
}

#[test]
fn titles_are_exact() {
    assert_eq!(LinkStatus::Connected.title(), "delta-teleop: connected");
    assert_eq!(LinkStatus::Connecting.title(), "delta-teleop: connecting");
    assert_eq!(
        LinkStatus::Disconnected.title(),
        "delta-teleop: disconnected"
    );
    assert_eq!(LinkStatus::Demo.title(), "delta-teleop: offline demo");
}

#[test]
fn tokens_must_fit_a_header() {
    assert_eq!(check_token("s3cret-_.~"), Ok("s3cret-_.~".to_owned()));
    for bad in ["", "two words", "line\nbreak", "tab\t", "naïve"] {
        assert!(check_token(bad).is_err(), "{bad:?}");
    }
    let live = Live::new(
        "ws://x/ws".into(),
        Some("abc".into()),
        std::sync::Arc::new(|| {}),
    );
    assert_eq!(
        live.options().additional_headers,
        [("Authorization".to_owned(), "Bearer abc".to_owned())]
    );
    assert!(exposes_token("ws://10.0.0.2:8080/ws"));
    assert!(exposes_token("ws://robot.local/ws"));
    for safe in [
        "ws://127.0.0.1:8080/ws",
        "ws://localhost/ws",
        "ws://[::1]:8080/ws",
        "wss://robot.example/ws",
    ] {
        assert!(!exposes_token(safe), "{safe}");
    }
}

#[test]
fn a_refused_dial_schedules_a_retry() {
    // Port 9 (discard) on localhost: nothing listens, so the dial fails fast.
    let mut c = Connection::live("ws://127.0.0.1:9/ws", || {});
    let mut seen = Vec::new();
    for i in 0..200 {
        seen.extend(c.poll(f64::from(i) * 0.01));
        if c.status() == LinkStatus::Disconnected {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(
        seen.contains(&Incoming::Status(LinkStatus::Disconnected)),
        "{seen:?}"
    );
    let Connection::Live(live) = &c else {
        unreachable!()
    };
    assert!(live.redial_in(0.0).is_some());
    assert!(c.last_error().is_some(), "the panel can say why");
    assert!(
        !c.send(ClientMessage::Home),
        "nothing goes out while disconnected"
    );
}

/// `?encoding=msgpack` (the app's default URLs): a binary frame is read as its JSON twin is, and
/// one that is not MessagePack is dropped like an unreadable text frame.
#[test]
fn binary_frames_are_messagepack() {
    let ack = ServerMessage::Ack(delta_core::protocol::Ack {
        command: delta_core::protocol::CommandKind::Jog,
        target: [0.0, 0.0, 0.16],
        clamped: false,
    });
    let Incoming::Message(message) = parse_binary_frame(&Encoding::Msgpack.encode(&ack)) else {
        panic!("refused")
    };
    assert_eq!(*message, ack);
    for bad in [&b""[..], &[0xc1], b"{\"type\":\"ack\"}"] {
        assert!(
            matches!(parse_binary_frame(bad), Incoming::Unreadable { .. }),
            "{bad:?}"
        );
    }
    assert!(crate::DEFAULT_SERVER.ends_with("?encoding=msgpack"));
}

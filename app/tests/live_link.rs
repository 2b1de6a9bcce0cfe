//! The live link against a stand-in WebSocket server: it reads the server's frames, sends
//! commands as protocol JSON, survives junk, and redials after the server drops it; the app on
//! it presents its token and asks for the full-rate traces.
//!
//! A stand-in, not the real server, on purpose: it is the protocol peer that does on cue what the
//! real one seldom does (a frame type from a newer server, a dropped connection at a set point)
//! and shows what arrived (the handshake's headers), and the app's tests need no server binary.

use crate::common;

use std::net::TcpListener;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use delta_app::DeltaApp;
use delta_app::connection::{Connection, Incoming, LinkStatus, RECONNECT_DELAY_S};
use delta_core::protocol::{
    ClientMessage, Hello, Jog, PROTOCOL_VERSION, ServerMessage, TracesRequest,
};
use tungstenite::Message;
use tungstenite::handshake::server::{Request, Response};

/// Polls `link` until `done` says so, collecting what came in; fails after a few seconds.
fn poll_until(
    link: &mut Connection,
    start: Instant,
    seen: &mut Vec<Incoming>,
    done: impl Fn(&[Incoming]) -> bool,
) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while !done(seen) {
        assert!(Instant::now() < deadline, "timed out; saw {seen:?}");
        seen.extend(link.poll(start.elapsed().as_secs_f64()));
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn statuses(seen: &[Incoming]) -> Vec<LinkStatus> {
    seen.iter()
        .filter_map(|i| match i {
            Incoming::Status(s) => Some(*s),
            _ => None,
        })
        .collect()
}

/// The hello of a stand-in server driving the simulator.
fn stand_in_hello() -> ServerMessage {
    ServerMessage::Hello(Hello {
        protocol: PROTOCOL_VERSION,
        server: "stand-in".into(),
        driver: "sim".into(),
        robot: common::robot(),
    })
}

#[test]
fn the_link_reads_sends_and_redials() {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let url = format!("ws://{}/ws", listener.local_addr().expect("address"));
    let hello = stand_in_hello();
    let state = ServerMessage::State(common::home());
    let frames = [
        serde_json::to_string(&hello).expect("hello"),
        r#"{"type":"surprise","from":"a newer server"}"#.to_owned(),
        serde_json::to_string(&state).expect("state"),
    ];

    // The stand-in keeps the redialled connection open until the link has seen it connect.
    let (seen_redial, redial_seen) = mpsc::sync_channel::<()>(1);
    let server = std::thread::Builder::new()
        .name("stand-in".into())
        .spawn(move || {
            let (stream, _) = listener.accept().expect("accept");
            let mut ws = tungstenite::accept(stream).expect("handshake");
            for frame in frames {
                ws.send(Message::text(frame)).expect("send");
            }
            let command = ws.read().expect("a command");
            ws.close(None).ok();
            while ws.read().is_ok() {}
            // The client should come back by itself.
            let (stream, _) = listener.accept().expect("accept the redial");
            let _ws = tungstenite::accept(stream).expect("second handshake");
            redial_seen
                .recv_timeout(Duration::from_secs(20))
                .expect("the link never saw the redial connect");
            command.into_text().expect("a text frame").to_string()
        })
        .expect("start the stand-in");

    let start = Instant::now();
    let mut link = Connection::live(url, || {});
    let mut seen = Vec::new();
    let messages = |seen: &[Incoming]| {
        seen.iter()
            .filter(|i| matches!(i, Incoming::Message(_)))
            .count()
    };
    poll_until(&mut link, start, &mut seen, |s| messages(s) == 2);
    assert_eq!(link.status(), LinkStatus::Connected);
    assert!(
        matches!(&seen[..], [Incoming::Status(LinkStatus::Connected), Incoming::Message(m), Incoming::Unreadable { .. }, Incoming::Message(_)] if matches!(**m, ServerMessage::Hello(_))),
        "{seen:?}"
    );

    let jog = ClientMessage::Jog(Jog {
        dx: 0.001,
        dy: 0.0,
        dz: 0.0,
    });
    assert!(link.send(jog.clone()));
    poll_until(&mut link, start, &mut seen, |s| {
        statuses(s).contains(&LinkStatus::Disconnected)
    });
    let dropped_at = start.elapsed().as_secs_f64();
    poll_until(&mut link, start, &mut seen, |s| statuses(s).len() == 4);
    seen_redial.send(()).expect("the stand-in is waiting");
    assert_eq!(
        statuses(&seen),
        [
            LinkStatus::Connected,
            LinkStatus::Disconnected,
            LinkStatus::Connecting,
            LinkStatus::Connected
        ]
    );
    assert!(
        start.elapsed().as_secs_f64() - dropped_at >= RECONNECT_DELAY_S * 0.9,
        "redialled too soon"
    );

    let sent: ClientMessage =
        serde_json::from_str(&server.join().expect("server")).expect("protocol JSON");
    assert_eq!(sent, jog);
}

/// The app itself on a live link: the token goes out as a bearer header on the handshake, and
/// after the hello of a live robot the app subscribes to the traces.
#[test]
fn the_app_presents_its_token_and_asks_for_traces() {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let url = format!("ws://{}/ws", listener.local_addr().expect("address"));
    let hello = stand_in_hello();
    let hello = serde_json::to_string(&hello).expect("hello");
    let server = std::thread::Builder::new()
        .name("stand-in".into())
        .spawn(move || {
            let (stream, _) = listener.accept().expect("accept");
            let mut authorization = None;
            let mut ws =
                tungstenite::accept_hdr(stream, |request: &Request, response: Response| {
                    authorization = request
                        .headers()
                        .get("authorization")
                        .and_then(|v| v.to_str().ok())
                        .map(str::to_owned);
                    Ok(response)
                })
                .expect("handshake");
            ws.send(Message::text(hello)).expect("send");
            let command = ws.read().expect("a command");
            ws.close(None).ok();
            (
                authorization,
                command.into_text().expect("text").to_string(),
            )
        })
        .expect("start the stand-in");

    let mut h = egui_kittest::Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_eframe(move |cc| DeltaApp::live(cc, &url, Some("s3cret".into())));
    let deadline = Instant::now() + Duration::from_secs(10);
    while !server.is_finished() {
        assert!(Instant::now() < deadline, "the app never sent a command");
        h.step();
        std::thread::sleep(Duration::from_millis(5));
    }
    let (authorization, command) = server.join().expect("server");
    assert_eq!(authorization.as_deref(), Some("Bearer s3cret"));
    let command: ClientMessage = serde_json::from_str(&command).expect("protocol JSON");
    assert_eq!(
        command,
        ClientMessage::Traces(TracesRequest { enabled: true })
    );
}

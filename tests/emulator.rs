//! `delta-server emulate-board` end to end: the real binary on its real pseudo-terminal, and this
//! test as the PC, framing with delta-core's link: the handshake, the start-up of `docs/SERIAL.md`
//! section 11, setpoints the encoder counts follow, telemetry at the rate section 13 gives (counted
//! in the board's clock), `stall`, `corrupt`, `unplug`/`replug`, `push`, `--protocol-version`,
//! `quit`, and the refusals of bad arguments and commands.

use std::time::{Duration, Instant};

use delta_core::link::rates::{self, InnerLoop};
use delta_core::link::{
    Capabilities, ClearFaults, Decoder, Encoder, FaultBits, Hello, LinkError, Message, MessageType,
    Mode, NackReason, SetEncoders, StatusBits, Telemetry,
};

use crate::common::board::{Emulator, Port, Units};
use crate::common::{TIMEOUT, run};

/// The board's watchdog while a test drives: a second, not the default 50 ms, so that a busy
/// machine holding this test process up for a moment does not trip it (the watchdog itself is
/// tested with `stall`).
const DRIVING_WATCHDOG_MS: u16 = 1000;

/// Opens the port and shakes hands: `Hello` every 100 ms until the reply with its nonce comes.
fn connect(emulator: &Emulator, nonce: u32) -> Port {
    let mut port = Port::open(&emulator.link).expect("open the emulator's port");
    let deadline = Instant::now() + TIMEOUT;
    loop {
        port.send(&Message::Hello(Hello { nonce }));
        port.pump(Duration::from_millis(100));
        let reply = port.inbox.iter().find_map(|f| match f.message {
            Message::HelloReply(r) if r.nonce == nonce => Some((f.version, r)),
            _ => None,
        });
        if let Some((version, r)) = reply {
            assert_eq!(version, delta_core::link::LINK_VERSION);
            assert!(r.capabilities.contains(
                Capabilities::PWM
                    | Capabilities::JOINT_PID
                    | Capabilities::CURRENT_LIMIT
                    | Capabilities::EMULATED
            ));
            assert_eq!((r.loop_hz, r.joints, r.firmware_version), (1000, 3, 0x0100));
            port.inbox.clear();
            return port;
        }
        assert!(Instant::now() < deadline, "no HelloReply");
    }
}

/// Section 11 after the handshake: Idle with the telemetry divisor, faults cleared, homed where
/// the robot rests (on its stops), the current sensors' zeros calibrated there, then the joint
/// loop.
fn start_up(port: &mut Port, units: &mut Units, divisor: u16) {
    port.acked(&Message::Config(units.config(
        Mode::Idle,
        divisor,
        DRIVING_WATCHDOG_MS,
    )));
    port.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }));
    port.acked(&Message::SetEncoders(SetEncoders {
        counts: [0; 3],
        mask: 0b111,
    }));
    let mut rest = Vec::new();
    while rest.len() < 100 {
        rest.extend(port.telemetry());
    }
    units.calibrate(&rest);
    port.acked(&Message::Config(units.config(
        Mode::JointPid,
        divisor,
        DRIVING_WATCHDOG_MS,
    )));
}

/// One setpoint towards `theta` per telemetry frame until `done` holds for the newest; returns
/// every telemetry frame seen.
fn track(
    port: &mut Port,
    units: &Units,
    theta: f64,
    mut done: impl FnMut(&Telemetry) -> bool,
) -> Vec<Telemetry> {
    let deadline = Instant::now() + TIMEOUT;
    let mut seen = Vec::new();
    loop {
        let batch = port.telemetry();
        let newest = *batch.last().expect("at least one");
        seen.extend(batch);
        assert!(newest.faults.is_empty(), "faults: {newest:?}");
        port.send(&Message::Setpoint(units.setpoint(theta, newest.counts)));
        if done(&newest) {
            return seen;
        }
        assert!(Instant::now() < deadline, "not done: {newest:?}");
    }
}

/// Within `tolerance` counts of `goal` on every joint for `frames` frames in a row.
fn settles(goal: i32, tolerance: i32, frames: usize) -> impl FnMut(&Telemetry) -> bool {
    let mut run = 0;
    move |t| {
        let near = t.counts.iter().all(|&c| (c - goal).abs() <= tolerance);
        run = if near { run + 1 } else { 0 };
        run >= frames
    }
}

#[test]
fn the_emulated_board_follows_setpoints_at_serial_mds_telemetry_rate_and_quits_cleanly() {
    let mut units = Units::shipped();
    let mut emulator = Emulator::start(&[]);
    let mut port = connect(&emulator, 0xC0DE);
    let budget = rates::budget(InnerLoop::Board, rates::FIRMWARE_BAUD, 1000);
    start_up(&mut port, &mut units, budget.telemetry_divisor);

    let goal = units.count(units.mid());
    let seen = track(&mut port, &units, units.mid(), settles(goal, 2, 100));
    let last = seen.last().expect("telemetry");
    assert_eq!(last.mode, Mode::JointPid);
    assert!(
        last.status
            .contains(StatusBits::ENABLED | StatusBits::ENCODERS_SET)
    );

    // The rate in the board's own clock, over everything since the joint loop started.
    let span_s = f64::from(last.board_time_us - seen[0].board_time_us) * 1e-6;
    let rate = (seen.len() - 1) as f64 / span_s;
    eprintln!(
        "telemetry at {} baud: {rate:.1} Hz over {} frames and {span_s:.3} s of board time \
         (SERIAL.md: {} Hz)",
        rates::FIRMWARE_BAUD,
        seen.len(),
        budget.telemetry_hz
    );
    assert!(
        (rate / budget.telemetry_hz - 1.0).abs() < 0.1,
        "{rate:.1} Hz, SERIAL.md says {}",
        budget.telemetry_hz
    );
    assert!(span_s > 0.2, "a long enough window: {span_s} s");

    // The emulator's own view agrees: the board's last report and the physics.
    let state = emulator.command("state");
    let f: Vec<&str> = state.split_whitespace().collect();
    assert_eq!(
        (f.len(), f[0], f[2], f[3]),
        (7, "state", "2", "0"),
        "{state}"
    );
    for j in 0..3 {
        let c: i32 = f[4 + j].parse().expect("a count");
        assert!((c - goal).abs() <= 3, "{state}");
    }
    let (_, theta, _) = emulator.plant();
    assert!(
        (0..3)
            .all(|j| (theta[j] - units.robot().plant.encoder_zero[j] - units.mid()).abs() < 0.005),
        "{theta:?}"
    );

    let threads = emulator.threads();
    assert!(
        threads.iter().any(|t| t == "emulator-board")
            && threads.iter().any(|t| t == "emulator-stdin"),
        "the board on its own named thread: {threads:?}"
    );

    let link = emulator.link.clone();
    assert!(emulator.quit().success(), "quit exits 0");
    assert!(
        std::fs::symlink_metadata(&link).is_err(),
        "and removes its link"
    );
}

#[test]
fn stall_silences_the_board_but_it_still_hears_the_pc_whose_heartbeats_feed_its_watchdog() {
    let mut units = Units::shipped();
    let mut emulator = Emulator::start(&[]);
    let mut port = connect(&emulator, 1);
    start_up(&mut port, &mut units, 2);
    let goal = units.count(units.mid());
    track(&mut port, &units, units.mid(), settles(goal, 3, 20));
    // New gains in JointPid keep the loop running; the watchdog at 200 ms, half the stall.
    let seq = port.send(&Message::Config(units.config(Mode::JointPid, 2, 200)));
    port.expect("Ack", |m| matches!(m, Message::Ack(a) if a.seq == seq));
    port.send(&Message::Setpoint(units.setpoint(units.mid(), [goal; 3])));
    let (t0, pwm, _) = emulator.pwm();
    assert_ne!(pwm, [0; 3], "holding mid-stroke takes current");
    port.inbox.clear();
    emulator.ok("stall 400");

    // The PC keeps sending heartbeats; the board says nothing until the stall ends.
    let mut times = Vec::new();
    let (after, last_heartbeat) = loop {
        let heartbeat = port.send(&Message::Heartbeat);
        port.pump(Duration::from_millis(10));
        let batch = port.telemetry_now();
        times.extend(batch.iter().map(|t| t.board_time_us));
        if let Some(t) = batch.last()
            && f64::from(t.board_time_us) * 1e-6 > t0 + 0.45
        {
            break (*t, heartbeat);
        }
    };
    // From the `pwm` just before the stall (no telemetry may have come in between).
    times.push((t0 * 1e6).round() as u32);
    times.sort_unstable();
    let gap = times.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
    eprintln!("stall 400: the longest silence was {gap} µs of board time");
    assert!(
        (395_000..1_000_000).contains(&gap),
        "the longest silence was {gap} µs of board time"
    );
    // It heard the heartbeats all along: no watchdog, still driving, and it names one of the
    // latest heartbeats as the last frame it received.
    assert!(after.faults.is_empty(), "{after:?}");
    assert_eq!(after.mode, Mode::JointPid);
    assert_ne!(after.pwm, [0; 3]);
    assert!(
        last_heartbeat.wrapping_sub(after.last_rx_seq) < 8,
        "heard {} of {last_heartbeat}",
        after.last_rx_seq
    );
    assert!(
        !port
            .inbox
            .iter()
            .any(|f| matches!(f.message, Message::Fault(_))),
        "no fault"
    );
}

#[test]
fn a_silent_pc_trips_the_boards_watchdog_zero_pwm_and_a_latched_fault_in_its_time() {
    let mut units = Units::shipped();
    let emulator = Emulator::start(&[]);
    let mut port = connect(&emulator, 9);
    start_up(&mut port, &mut units, 2);
    let goal = units.count(units.mid());
    track(&mut port, &units, units.mid(), settles(goal, 3, 20));
    // New gains in JointPid keep the loop running, the watchdog at 100 ms; then the PC goes quiet.
    let seq = port.send(&Message::Config(units.config(Mode::JointPid, 2, 100)));
    port.expect("Ack", |m| matches!(m, Message::Ack(a) if a.seq == seq));
    port.send(&Message::Setpoint(units.setpoint(units.mid(), [goal; 3])));

    // The board goes on talking: wait (on its frames) for the first telemetry with the fault.
    let mut seen: Vec<Telemetry> = Vec::new();
    let tripped = loop {
        let batch = port.telemetry();
        let hit = batch
            .iter()
            .position(|t| t.faults.contains(FaultBits::WATCHDOG));
        match hit {
            Some(i) => {
                seen.extend(&batch[..i]);
                break batch[i];
            }
            None => seen.extend(batch),
        }
    };
    assert_eq!(tripped.mode, Mode::Idle, "{tripped:?}");
    assert_eq!(tripped.pwm, [0; 3], "coils off on the tick it trips");
    let driving = seen.last().expect("telemetry before the trip");
    assert_ne!(driving.pwm, [0; 3], "it was holding mid-stroke");
    // Silence measured in the board's clock: from the first report of the last frame it heard.
    let heard = seen
        .iter()
        .find(|t| t.last_rx_seq == tripped.last_rx_seq)
        .expect("the last frame heard was reported");
    let silence_ms = f64::from(tripped.board_time_us - heard.board_time_us) * 1e-3;
    eprintln!("watchdog 100 ms: tripped {silence_ms:.1} ms of board time after the last frame");
    assert!(
        (96.0..=104.0).contains(&silence_ms),
        "tripped after {silence_ms} ms"
    );
    // The line is alive: the Fault event comes too, at the tick it tripped.
    let fault = port.expect("Fault", |m| matches!(m, Message::Fault(_)));
    let Message::Fault(r) = fault.message else {
        unreachable!("expect matched a Fault")
    };
    assert_eq!(r.raised, FaultBits::WATCHDOG);
    assert!(r.latched.contains(FaultBits::WATCHDOG));
    assert!(r.board_time_us <= tripped.board_time_us);
    assert!(tripped.board_time_us - r.board_time_us < 2_000);
}

#[test]
fn bad_messages_get_the_firmwares_nack_and_change_nothing() {
    let units = Units::shipped();
    let emulator = Emulator::start(&[]);
    let mut port = connect(&emulator, 10);
    port.acked(&Message::Config(units.config(Mode::Idle, 2, 50)));

    let nacked = |port: &mut Port, message: &Message| {
        let seq = port.send(message);
        let f = port.expect("Ack or Nack", |m| {
            matches!(m, Message::Ack(a) if a.seq == seq)
                || matches!(m, Message::Nack(n) if n.seq == seq)
        });
        match f.message {
            Message::Nack(n) => (n.msg_type, n.reason, n.detail),
            other => panic!("{message:?} accepted: {other:?}"),
        }
    };
    // A setpoint outside JointPid: WrongMode, the mode (Idle) in detail.
    let setpoint = Message::Setpoint(units.setpoint(units.mid(), [0; 3]));
    assert_eq!(
        nacked(&mut port, &setpoint),
        (0x03, NackReason::WrongMode, 0)
    );
    // A watchdog below 10 ms: BadField, the field's byte offset in detail.
    let mut short = units.config(Mode::Idle, 1, 50);
    short.watchdog_ms = 5;
    assert_eq!(
        nacked(&mut port, &Message::Config(short)),
        (0x02, NackReason::BadField, 2)
    );
    // A driving mode with the power-on fault still latched: Faulted, the bits in detail.
    let drive = Message::Config(units.config(Mode::JointPid, 1, 50));
    assert_eq!(
        nacked(&mut port, &drive),
        (0x02, NackReason::Faulted, FaultBits::RESET.bits())
    );
    // Nothing changed: still Idle with the RESET fault, telemetry still every 2nd tick.
    port.inbox.clear();
    port.telemetry();
    let mut seen = Vec::new();
    while seen.len() < 20 {
        seen.extend(port.telemetry());
    }
    assert!(
        seen.iter()
            .all(|t| t.mode == Mode::Idle && t.faults == FaultBits::RESET && t.pwm == [0; 3])
    );
    assert!(
        seen.windows(2)
            .all(|w| w[1].board_time_us - w[0].board_time_us == 2_000),
        "the divisor of the last accepted Config"
    );
}

#[test]
fn at_115200_baud_the_line_not_the_divisor_limits_telemetry() {
    let units = Units::shipped();
    let emulator = Emulator::start(&["--baud", "115200"]);
    let mut port = connect(&emulator, 11);
    // A telemetry frame every tick asks for 1 kHz; 11 520 bytes/s carries SERIAL.md's maximum, and
    // the board's UART drops the frames that find its ring full.
    port.acked(&Message::Config(units.config(Mode::Idle, 1, 50)));
    port.telemetry();
    let mut seen = Vec::new();
    while seen.len() < 300 {
        seen.extend(port.telemetry());
    }
    let last = seen.last().expect("telemetry");
    let span_s = f64::from(last.board_time_us - seen[0].board_time_us) * 1e-6;
    let rate = (seen.len() - 1) as f64 / span_s;
    let max = rates::max_hz(MessageType::Telemetry, 115_200);
    eprintln!(
        "telemetry at 115200 baud, divisor 1: {rate:.1} Hz over {} frames, {span_s:.3} s of \
         board time (SERIAL.md: at most {max:.1} Hz)",
        seen.len()
    );
    assert!((rate / max - 1.0).abs() < 0.1, "{rate:.1} Hz vs {max:.1}");
}

#[test]
fn corrupt_flips_a_bit_in_about_that_share_of_the_boards_frames() {
    let units = Units::shipped();
    let mut emulator = Emulator::start(&[]);
    let mut port = connect(&emulator, 2);
    // Idle: telemetry at 500 Hz with nothing to drive (no watchdog in Idle).
    port.acked(&Message::Config(units.config(Mode::Idle, 2, 50)));
    emulator.ok("corrupt 0.05");
    let before = *port.decoder.stats();
    let deadline = Instant::now() + TIMEOUT;
    while port.decoder.stats().frames + port.decoder.stats().dropped()
        < before.frames + before.dropped() + 2000
    {
        assert!(Instant::now() < deadline, "too few frames");
        port.pump(Duration::from_millis(50));
    }
    let after = *port.decoder.stats();
    let total = (after.frames + after.dropped() - before.frames - before.dropped()) as f64;
    let dropped = (after.dropped() - before.dropped()) as f64;
    let crc = (after.crc_errors - before.crc_errors) as f64;
    let share = dropped / total;
    eprintln!("corrupt 0.05: {dropped} of {total} frames refused ({share:.3}), {crc} by their CRC");
    assert!((0.03..0.07).contains(&share), "refused share {share:.3}");
    assert!(
        crc >= 0.6 * dropped,
        "most by their CRC: {crc} of {dropped}"
    );

    emulator.ok("corrupt 0");
    // Frames already in the board's UART may still be corrupt; after them, none.
    for _ in 0..10 {
        port.telemetry();
    }
    let clean = port.decoder.stats().dropped();
    for _ in 0..100 {
        port.telemetry();
    }
    assert_eq!(port.decoder.stats().dropped(), clean);
}

#[test]
fn unplug_makes_the_port_vanish_and_replug_brings_it_back_with_the_board_running_on() {
    let units = Units::shipped();
    let mut emulator = Emulator::start(&[]);
    let mut port = connect(&emulator, 3);
    port.acked(&Message::Config(units.config(Mode::Idle, 2, 50)));
    let before = *port.telemetry().last().expect("telemetry");

    emulator.ok("unplug");
    assert!(port.hung_up(), "the open port hangs up");
    let err = std::fs::File::open(&emulator.link).expect_err("the port has vanished");
    assert_eq!(err.kind(), std::io::ErrorKind::NotFound, "{err}");
    assert_eq!(
        emulator.command("unplug"),
        "error: already unplugged",
        "said so, nothing changed"
    );

    emulator.ok("replug");
    assert!(emulator.link.exists(), "the same path names the new port");
    let mut port = connect(&emulator, 4);
    // It ran on meanwhile: configured still, its clock further on.
    let port_telemetry = port.telemetry();
    let after = port_telemetry.last().expect("telemetry");
    assert!(after.status.contains(StatusBits::CONFIGURED));
    assert!(after.board_time_us > before.board_time_us);
    assert_eq!(emulator.command("replug"), "error: not unplugged");
}

#[test]
fn push_moves_the_platform_and_the_current_limit_yields() {
    let mut units = Units::shipped();
    let mut emulator = Emulator::start(&[]);
    let mut port = connect(&emulator, 5);
    start_up(&mut port, &mut units, 2);
    let goal = units.count(units.mid());
    track(&mut port, &units, units.mid(), settles(goal, 2, 50));
    let (_, held, _) = emulator.plant();

    emulator.ok("push 0 0 -5");
    let mut limited = false;
    let mut moved = 0;
    track(&mut port, &units, units.mid(), |t| {
        limited |= (0..3).any(|j| t.status.contains(StatusBits::limit(j)));
        moved = moved.max(t.counts.iter().map(|c| (c - goal).abs()).max().unwrap_or(0));
        limited && moved >= 5
    });
    let (_, pushed, _) = emulator.plant();
    let shift = (0..3)
        .map(|j| (pushed[j] - held[j]).abs())
        .fold(0.0, f64::max);
    assert!(
        shift > 5.0 / units.robot().sensors.counts_per_radian(),
        "{held:?} → {pushed:?}"
    );

    emulator.ok("push 0 0 0");
    track(&mut port, &units, units.mid(), settles(goal, 2, 20));
}

#[test]
fn a_board_of_protocol_version_2_answers_hello_in_version_2_and_refuses_version_1() {
    let emulator = Emulator::start(&["--protocol-version", "2"]);
    let mut port = Port::open(&emulator.link).expect("open");
    let deadline = Instant::now() + TIMEOUT;
    // Version 1: refused in version 2, which the PC's decoder recognises from byte 0.
    let seen = loop {
        port.send(&Message::Hello(Hello { nonce: 7 }));
        port.pump(Duration::from_millis(100));
        if let Some(e) = port
            .refused
            .iter()
            .find(|e| matches!(e, LinkError::WrongVersion { .. }))
        {
            break e.clone();
        }
        assert!(Instant::now() < deadline, "no answer: {:?}", port.refused);
    };
    assert!(
        matches!(
            seen,
            LinkError::WrongVersion {
                got: 2,
                expected: 1,
                msg_type: 0x85,
                ..
            }
        ),
        "a Nack in version 2: {seen:?}"
    );
    // Read in version 2, that Nack says why; a version-2 Hello gets its reply in version 2.
    port.encoder = Encoder::with_version(2);
    port.decoder = Decoder::with_version(2);
    port.inbox.clear();
    port.send(&Message::Hello(Hello { nonce: 8 }));
    let reply = port.expect(
        "HelloReply",
        |m| matches!(m, Message::HelloReply(r) if r.nonce == 8),
    );
    assert_eq!(reply.version, 2);
    let v1 = Encoder::new().encode(&Message::Heartbeat);
    port.write_raw(&v1);
    // (Nacks of the version-1 Hellos above may still be on their way: wait for the Heartbeat's.)
    let nack = port.expect(
        "Nack",
        |m| matches!(m, Message::Nack(n) if n.msg_type == 0x08),
    );
    assert_eq!(nack.version, 2);
    let Message::Nack(n) = nack.message else {
        unreachable!("expect matched a Nack")
    };
    assert_eq!(
        (n.seq, n.msg_type, n.reason, n.detail),
        (0, 0x08, NackReason::Version, 2)
    );
    assert!(emulator.quit().success());
}

#[test]
fn link_puts_the_port_at_the_path_given_and_never_replaces_a_file() {
    let dir = std::env::temp_dir().join(format!("delta-emulator-link-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a directory");
    let at = dir.join("ttyDELTA");
    let path = at.to_str().expect("a UTF-8 path");
    let emulator = Emulator::start(&["--link", path]);
    assert_eq!(emulator.link, at, "the path printed is the path asked for");
    let port = connect(&emulator, 12);
    drop(port);
    assert!(emulator.quit().success());
    assert!(std::fs::symlink_metadata(&at).is_err(), "removed on quit");

    // A regular file there is not the emulator's to replace.
    std::fs::write(&at, b"keep me").expect("a file");
    let out = run(&["emulate-board", "--link", path]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("not a symlink"), "{stderr}");
    assert!(out.stdout.is_empty(), "printed no path");
    assert_eq!(std::fs::read(&at).expect("still there"), b"keep me");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn bad_arguments_exit_non_zero_and_bad_commands_are_answered_with_why() {
    for (args, says) in [
        (&["emulate-board", "--baud", "0"][..], "--baud"),
        (&["emulate-board", "--baud", "3000000"][..], "2000000"),
        (
            &["emulate-board", "--protocol-version", "256"][..],
            "--protocol-version",
        ),
        (
            &["emulate-board", "--robot", "no-such-robot"][..],
            "no-such-robot",
        ),
    ] {
        let out = run(args);
        assert!(!out.status.success(), "{args:?} accepted");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty(), "{args:?} printed a path");
    }

    let mut emulator = Emulator::start(&[]);
    for (line, says) in [
        ("stall soon", "stall takes milliseconds"),
        ("corrupt 1.5", "corrupt takes a share of frames, 0..=1"),
        ("push 1 2", "usage: push FX FY FZ"),
        ("dance", "unknown command"),
        ("isr", "runs no chip"),
    ] {
        let reply = emulator.command(line);
        assert!(
            reply.starts_with("error: ") && reply.contains(says),
            "{line}: {reply}"
        );
    }
    assert!(
        emulator.command("state").starts_with("error: "),
        "no telemetry yet"
    );
    // The end of stdin quits too.
    let link = emulator.link.clone();
    assert!(emulator.wait().success());
    assert!(std::fs::symlink_metadata(&link).is_err());
}

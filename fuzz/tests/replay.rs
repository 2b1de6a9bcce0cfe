//! Replays the committed corpus (`fuzz/corpus/<target>/`: the seeds and every input the fuzzer
//! found) through the same target functions the libFuzzer harness calls, as an ordinary test: what
//! once broke a target stays fixed. Each input runs on its own thread under a deadline, so a hang
//! fails the test (naming the file) instead of stalling it.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use delta_fuzz::Target;

/// Far above any input's time (a few ms in a debug build): only a hang reaches it.
const DEADLINE: Duration = Duration::from_secs(10);
/// Corpus files stay small (the fuzzer runs with `-max_len` at the target's limit).
const MAX_FILE: usize = 64 * 1024;

fn corpus(target: Target) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("corpus")
        .join(target.name());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.expect("corpus entry").path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

fn replay(target: Target) {
    let files = corpus(target);
    assert!(
        files.len() >= 5,
        "{}: only {} seeds",
        target.name(),
        files.len()
    );
    let mut slowest = Duration::ZERO;
    for file in files {
        let data = std::fs::read(&file).expect("read corpus file");
        assert!(
            data.len() <= MAX_FILE,
            "{} is {} bytes",
            file.display(),
            data.len()
        );
        // One answer per thread: a slot of one never blocks the sender.
        let (done, finished) = mpsc::sync_channel(1);
        let started = Instant::now();
        let name = file.display().to_string();
        std::thread::Builder::new()
            .name(format!("replay {}", target.name()))
            .spawn(move || {
                let outcome = std::panic::catch_unwind(|| target.run(&data));
                let _ = done.send(outcome.is_ok());
            })
            .expect("spawn");
        match finished.recv_timeout(DEADLINE) {
            Ok(true) => {}
            Ok(false) => panic!("{name} panicked (its message is above)"),
            Err(_) => panic!("{name} did not finish within {DEADLINE:?}"),
        }
        slowest = slowest.max(started.elapsed());
    }
    eprintln!("{}: slowest input {slowest:?}", target.name());
}

#[test]
fn ws_command_corpus() {
    replay(Target::WsCommand);
}

#[test]
fn rest_body_corpus() {
    replay(Target::RestBody);
}

#[test]
fn robot_toml_corpus() {
    replay(Target::RobotToml);
}

#[test]
fn link_decoder_corpus() {
    replay(Target::LinkDecoder);
}

#[test]
fn board_frames_corpus() {
    replay(Target::BoardFrames);
}

#[test]
fn every_target_has_a_test_here() {
    assert_eq!(Target::ALL.len(), 5, "add a replay test for the new target");
}

/// Writes the link targets' seeds (`cargo test -p delta-fuzz --test replay -- --ignored`): real
/// frames of both directions, as the board model sends and takes them, so the fuzzer starts from
/// streams the decoder accepts. Run once; the files are committed.
#[test]
#[ignore = "writes the committed link seeds"]
fn write_link_seeds() {
    use delta_core::board::{Board, Identity, Inputs, MemoryPort};
    use delta_core::link::{
        ClearFaults, Config, FaultBits, Hello, LINK_VERSION, Message, Mode, Ping, Pwm, SetEncoders,
        Setpoint, frame::encode,
    };

    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus");
    let write = |target: Target, name: &str, bytes: &[u8]| {
        std::fs::write(root.join(target.name()).join(name), bytes).expect("write seed");
    };
    let pid = Config {
        mode: Mode::JointPid,
        ..Config::default()
    };
    let messages = [
        ("hello", Message::Hello(Hello { nonce: 0x1234_5678 })),
        ("config_idle", Message::Config(Config::default())),
        ("config_pid", Message::Config(pid)),
        (
            "setpoint",
            Message::Setpoint(Setpoint {
                target: [100, -200, 300],
                ..Setpoint::default()
            }),
        ),
        ("pwm", Message::Pwm(Pwm { pwm: [50, -50, 0] })),
        (
            "set_encoders",
            Message::SetEncoders(SetEncoders {
                counts: [0, 10, -10],
                mask: 0b101,
            }),
        ),
        (
            "clear_faults",
            Message::ClearFaults(ClearFaults {
                mask: FaultBits::RESET,
            }),
        ),
        ("estop", Message::EStop),
        ("heartbeat", Message::Heartbeat),
        ("ping", Message::Ping(Ping { host_time_us: 42 })),
    ];
    // The PC's side: frames one by one and all in one stream, chunked in 1, 7 and 64 bytes.
    let mut all = Vec::new();
    for (seq, (name, m)) in messages.iter().enumerate() {
        let wire = encode(LINK_VERSION, seq as u16, m);
        write(
            Target::LinkDecoder,
            &format!("pc_{name}.bin"),
            &[&[0u8][..], wire.as_bytes()].concat(),
        );
        all.extend_from_slice(wire.as_bytes());
    }
    for chunk in [0u8, 6, 63] {
        write(
            Target::LinkDecoder,
            &format!("pc_stream_chunk{}.bin", chunk + 1),
            &[&[chunk][..], &all].concat(),
        );
    }
    // Damage: a bit flipped, garbage between frames, a frame of another version, an oversize one.
    let mut flipped = all.clone();
    flipped[5] ^= 0x10;
    write(
        Target::LinkDecoder,
        "damaged_bit.bin",
        &[&[3u8][..], &flipped].concat(),
    );
    let mut garbage = vec![9u8, 0xFF, 0x13, 0x37, 0x00, 0x00];
    garbage.extend_from_slice(&all[..all.len() / 2]);
    garbage.extend_from_slice(&[0x42; 40]);
    garbage.push(0);
    write(Target::LinkDecoder, "garbage.bin", &garbage);
    let v2 = encode(2, 7, &Message::Heartbeat);
    write(
        Target::LinkDecoder,
        "version2.bin",
        &[&[1u8][..], v2.as_bytes()].concat(),
    );
    let mut long = vec![0u8];
    long.extend(std::iter::repeat_n(0x01, 300));
    long.push(0);
    write(Target::LinkDecoder, "oversize.bin", &long);

    // The board's side: a board answering Hello, Config and Setpoint, ticking: its stream is
    // the PC decoder's seed, the records that made it the board target's.
    let mut board = Board::new(Identity::EMULATOR);
    let mut port = MemoryPort::default();
    board.boot(&mut port);
    let mut records = Vec::new();
    let mut record = |tag: u8, bytes: &[u8]| {
        records.push(tag);
        records.push(bytes.len() as u8);
        records.extend_from_slice(bytes);
    };
    for (seq, (_, m)) in messages.iter().take(4).enumerate() {
        let wire = encode(LINK_VERSION, seq as u16, m);
        board.receive(wire.as_bytes(), &mut port);
        record(0, wire.as_bytes());
        for _ in 0..3 {
            board.tick(&Inputs::at_rest([0; 3]));
            board.service(&mut port);
            record(
                2,
                &[0, 0, 0x80, 0, 0, 0x80, 0, 0, 0x80, 0, 2, 0, 2, 0, 2, 1],
            );
        }
    }
    let board_stream = port.take_output();
    assert!(board_stream.len() > 50, "the board said little");
    write(
        Target::LinkDecoder,
        "board_stream.bin",
        &[&[11u8][..], &board_stream].concat(),
    );
    write(Target::BoardFrames, "handshake_pid_ticks.bin", &records);
    for (seq, (name, m)) in messages.iter().enumerate() {
        let wire = encode(LINK_VERSION, seq as u16, m);
        let mut r = Vec::new();
        for frame in [&messages[0].1, &messages[2].1, m] {
            let w = encode(LINK_VERSION, seq as u16, frame);
            r.extend_from_slice(&[0, w.len() as u8]);
            r.extend_from_slice(w.as_bytes());
            r.extend_from_slice(&[2, 1, 0]);
        }
        r.extend_from_slice(&[0, wire.len() as u8]);
        r.extend_from_slice(wire.as_bytes());
        write(Target::BoardFrames, &format!("after_config_{name}.bin"), &r);
    }
    // Structured frames (tag 1): every type code, payloads of the wrong length, another version.
    let mut typed = Vec::new();
    for kind in 0u8..16 {
        typed.extend_from_slice(&[1, 6, kind, kind, 1, 2, 3, 4]);
    }
    write(Target::BoardFrames, "every_type.bin", &typed);
    write(Target::BoardFrames, "other_version.bin", &[3, 3, 2, 0, 1]);
    write(
        Target::BoardFrames,
        "raw_garbage.bin",
        &[0, 8, 1, 2, 3, 0, 0, 5, 6, 7],
    );
    write(
        Target::BoardFrames,
        "watchdog.bin",
        &[&records[..], &[2u8, 0].repeat(300)].concat(),
    );
}

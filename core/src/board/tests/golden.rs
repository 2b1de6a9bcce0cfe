//! The golden frames of `docs/SERIAL.md` section 14, byte for byte: fed the PC's golden frames,
//! the board model answers with the board's golden frames.

use super::*;
use crate::link::golden::golden;
use crate::link::{HelloReply, Nack, Setpoint};

fn wire(name: &str) -> &'static [u8] {
    golden()
        .into_iter()
        .find(|g| g.name == name)
        .map(|g| g.wire)
        .unwrap_or_else(|| panic!("no golden frame {name}"))
}

#[test]
fn the_boards_answers_to_the_golden_frames_are_the_golden_frames() {
    // The identity of the golden hello_reply: board 0x2560, power-on.
    let Message::HelloReply(HelloReply {
        board_id,
        capabilities,
        reset_cause,
        ..
    }) = golden()[1].message
    else {
        panic!("golden()[1] is the reply")
    };
    let mut b = Bench::boot_as(Board::new(Identity {
        board_id,
        capabilities,
        reset_cause,
    }));

    // hello (seq 0) → hello_reply (the board's frame 0).
    b.board.receive(wire("hello"), &mut b.port);
    assert_eq!(b.port.take_output(), wire("hello_reply"));

    // config (seq 1, JointPid) while RESET is latched → Nack Faulted (frame 1).
    let answers = b.raw(wire("config"));
    assert_eq!(
        nack_of(1, 0x02, &answers),
        (NackReason::Faulted, FaultBits::RESET.0)
    );
    let cleared = link::frame::encode(
        LINK_VERSION,
        2,
        &Message::ClearFaults(ClearFaults {
            mask: FaultBits::ALL,
        }),
    );
    assert_eq!(b.raw(&cleared).len(), 1, "Ack (frame 2)");
    assert_eq!(b.raw(wire("config")).len(), 1, "Ack (frame 3)");
    assert_eq!(b.board.mode(), Mode::JointPid);

    // setpoint (seq 42): in force, unanswered; three ticks of telemetry (frames 4, 5, 6).
    assert!(b.raw(wire("setpoint")).is_empty());
    assert_eq!(b.run(3).len(), 3);
    assert!(b.board.pwm().iter().all(|&p| p > 0), "towards 167 from 0");

    // A setpoint (seq 42 again) whose target[1] is past count_max → the golden nack (frame 7).
    let Message::Setpoint(good) = golden()[3].message else {
        panic!("golden()[3] is the setpoint")
    };
    let bad = Setpoint {
        target: [167, 334, 167],
        ..good
    };
    b.board.receive(
        &link::frame::encode(LINK_VERSION, 42, &Message::Setpoint(bad)),
        &mut b.port,
    );
    let out = b.port.take_output();
    assert_eq!(out, wire("nack"));
    let Ok(Frame {
        message: Message::Nack(n),
        ..
    }) = link::frame::decode(&out, LINK_VERSION)
    else {
        panic!()
    };
    assert_eq!(
        n,
        Nack {
            seq: 42,
            msg_type: 0x03,
            reason: NackReason::BadField,
            detail: 4
        }
    );

    // estop (seq 3) → Ack, then the Fault.
    let answers = b.raw(wire("estop"));
    assert!(matches!(answers[0].message, Message::Ack(a) if a.seq == 3));
    assert!(matches!(answers[1].message, Message::Fault(f) if f.raised == FaultBits::ESTOP));
}

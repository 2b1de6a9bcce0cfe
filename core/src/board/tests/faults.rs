//! Faults, the e-stop and the link watchdog.

use super::*;
use crate::link::{FaultReport, Pwm, Setpoint, SetpointFlags, StatusBits, report::NO_JOINT};

fn fault_in(frames: &[Frame]) -> FaultReport {
    frames
        .iter()
        .find_map(|f| match f.message {
            Message::Fault(r) => Some(r),
            _ => None,
        })
        .expect("a Fault frame")
}

#[test]
fn estop_zeroes_the_coils_at_once_latches_and_reports_the_fault() {
    let mut b = Bench::boot();
    b.start();
    b.acked(&Message::Config(config(Mode::Pwm)));
    b.send(&Message::Pwm(Pwm { pwm: [80, 80, 80] }));
    assert_eq!(b.tick(), [80; 3]);
    let before = b.port.pwm_off_calls;
    let (seq, answers) = b.send(&Message::EStop);
    assert_eq!(
        b.port.pwm_off_calls,
        before + 1,
        "outputs off before the next tick"
    );
    let Message::Ack(a) = answers[0].message else {
        panic!("{answers:?}")
    };
    assert_eq!(a.seq, seq, "the Ack first, then the Fault");
    let fault = fault_in(&answers);
    assert_eq!((fault.raised, fault.joint), (FaultBits::ESTOP, NO_JOINT));
    assert_eq!(b.tick(), [0; 3]);
    assert_eq!(b.board.mode(), Mode::Idle);
    assert_eq!(
        b.nacked(&Message::Config(config(Mode::Pwm))),
        (NackReason::Faulted, FaultBits::ESTOP.0)
    );
    // Once cleared, driving is possible again, and the loop starts from zero.
    b.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ESTOP,
    }));
    b.acked(&Message::Config(config(Mode::JointPid)));
    assert_eq!(b.tick(), [0; 3], "holding where it is, from zero PWM");
}

#[test]
fn the_watchdog_zeroes_the_pwm_after_watchdog_ms_of_silence_and_heartbeats_feed_it() {
    let mut b = Bench::boot();
    b.start();
    b.acked(&Message::Config(config(Mode::Pwm)));
    b.send(&Message::Pwm(Pwm { pwm: [40, 40, 40] }));
    // Heartbeats every 30 ms keep it alive for 200 ms.
    for _ in 0..200 / 30 {
        for _ in 0..30 {
            assert_eq!(b.tick(), [40; 3]);
        }
        let (_, answers) = b.send(&Message::Heartbeat);
        assert!(answers.is_empty());
    }
    // Then silence: PWM until 50 ms have passed, zero on the tick after.
    let mut ticks = 0;
    while b.tick() == [40; 3] {
        ticks += 1;
        assert!(ticks <= 60, "still driving after {ticks} ms");
    }
    assert_eq!(ticks, 50, "tripped on the 51st tick without a frame");
    assert!(b.board.faults().contains(FaultBits::WATCHDOG));
    assert_eq!(b.board.mode(), Mode::Idle);
    b.board.service(&mut b.port);
    let fault = fault_in(&b.frames());
    assert_eq!(fault.raised, FaultBits::WATCHDOG);
    assert_eq!(
        fault.board_time_us, b.board.time_us,
        "stamped with the tick's time"
    );
    // In Idle the watchdog does not trip.
    b.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }));
    b.run(200);
    assert_eq!(b.board.faults(), FaultBits::EMPTY);
}

#[test]
fn a_frame_of_another_version_does_not_feed_the_watchdog() {
    let mut b = Bench::boot();
    b.start();
    b.acked(&Message::Config(config(Mode::Pwm)));
    for n in 0..60u16 {
        b.tick();
        b.raw(&raw_frame(2, 0x08, n, &[]));
    }
    assert!(b.board.faults().contains(FaultBits::WATCHDOG));
}

#[test]
fn the_limit_and_saturation_show_in_status_and_overcurrent_latches_per_joint() {
    let mut b = Bench::boot();
    b.start();
    let c = Config {
        overcurrent_q4: 16 * 100,
        ..config(Mode::JointPid)
    };
    b.acked(&Message::Config(c));
    // Far target: saturates after the integrator winds up.
    b.send(&Message::Setpoint(Setpoint {
        target: [c.count_max[0], 0, 0],
        ..Setpoint::default()
    }));
    let mut saturated = false;
    for _ in 0..100 {
        b.fed_ticks(10);
        saturated |= b.board.status().contains(StatusBits::saturated(0));
    }
    assert!(saturated, "joint 0 saturates towards a far target");
    // The current far above the expected current, the PID pushing: the limit acts.
    b.send(&Message::Setpoint(Setpoint {
        target: [c.count_max[0], 0, 0],
        flags: SetpointFlags::LIMIT,
        ..Setpoint::default()
    }));
    b.inputs.adc = [560, 512, 512];
    b.tick();
    b.tick();
    assert!(b.board.status().contains(StatusBits::limit(0)));
    // And beyond the overcurrent threshold: fault, joint named, coils off.
    b.inputs.adc = [512, 512, 700];
    let sent = b.fed_ticks(20);
    assert_eq!(b.board.mode(), Mode::Idle);
    let fault = fault_in(&sent);
    assert_eq!((fault.raised, fault.joint), (FaultBits::OVERCURRENT, 2));
}

#[test]
fn sensor_and_encoder_faults_name_their_joint_and_a_cause_still_present_comes_back() {
    let mut b = Bench::boot();
    // No overcurrent limit: a sensor reading 0 is 512 counts below its zero.
    b.acked(&Message::Config(Config {
        overcurrent_q4: link::config::ADC_FULL_SCALE_Q4,
        ..config(Mode::Idle)
    }));
    b.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }));
    b.inputs.adc = [512, 0, 512];
    b.tick();
    b.board.service(&mut b.port);
    let fault = fault_in(&b.frames());
    assert_eq!((fault.raised, fault.joint), (FaultBits::ADC, 1));
    // Cleared with its cause present: raised again on the next tick.
    b.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }));
    b.tick();
    assert_eq!(b.board.faults(), FaultBits::ADC);
    b.board.service(&mut b.port);
    assert_eq!(
        fault_in(&b.frames()).raised,
        FaultBits::ADC,
        "and reported again"
    );
    b.inputs.adc = [512; 3];
    b.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }));
    b.inputs.encoder_errors = 0b100;
    b.tick();
    b.inputs.encoder_errors = 0;
    b.board.service(&mut b.port);
    let fault = fault_in(&b.frames());
    assert_eq!((fault.raised, fault.joint), (FaultBits::ENCODER, 2));
    assert_eq!(
        b.board.faults(),
        FaultBits::ENCODER,
        "ADC cleared, its cause gone"
    );
}

#[test]
fn the_led_blinks_idle_steady_driving_and_fast_with_faults() {
    let mut b = Bench::boot();
    // RESET latched: 8 Hz (64 ms on, 64 off).
    let lit: Vec<bool> = (0..128)
        .map(|_| {
            b.tick();
            b.board.led()
        })
        .collect();
    assert_eq!(lit.iter().filter(|&&l| l).count(), 64);
    b.start();
    b.acked(&Message::Config(config(Mode::Pwm)));
    assert!((0..40).all(|_| b.fed_ticks(1).is_empty() && b.board.led()));
}

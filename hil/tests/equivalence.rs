//! The same controller, proven: delta-core's `JointLoops` (what the simulator and the server run,
//! in the board's integers) and the firmware's `control.c` (compiled for the host) fed the same
//! measurements must command the same PWM, to the bit, at every step.
//!
//! The sequence is built from integers, the board's inputs (counts, raw ADC against a calibrated
//! zero, target counts, feedforward PWM, expected current in 1/16 counts), and handed to
//! `JointLoops` as the SI values a driver would report for them, so both sides see the same
//! information. A rough plant closes the loop (the counts follow the PWM, the current follows the
//! PWM plus a push), through holds, steps, a push the current limit pauses against, saturation,
//! one-count wobbles in the dead band, the soft start after resets, and hand-overs (`adopt`).

use delta_core::control::{Compliance, JointLoops, JointTargets};
use delta_core::driver::Measurement;
use delta_core::rng::Rng;
use delta_core::robot::{PidForm, RobotDescription};
use delta_hil::firmware_host::{CJoint, DC_FF_FULL, DcParams, DcSetpoint, ramp};

const DT: f64 = 1e-3;

/// The C loop with the integers `JointLoops` uses, and the calibrated zeros this test chose.
fn c_params(loops: &JointLoops, zero_q4: [u16; 3]) -> DcParams {
    let p = loops.params(DT);
    DcParams {
        pwm_max: p.pwm_max,
        dead_band: p.dead_band,
        kp_q8: p.kp_q8,
        ki_q16: p.ki_q16,
        kd_q8: p.kd_q8,
        derivative_alpha_q16: p.derivative_alpha_q16,
        current_alpha_q16: p.current_alpha_q16,
        limiter_gain_q12: p.limiter_gain_q12,
        margin_q4: p.margin_q4,
        overcurrent_q4: p.overcurrent_q4,
        adc_zero_q4: zero_q4,
        compliance: u8::from(p.compliance),
        as_printed: u8::from(p.as_printed),
    }
}

fn pick(rng: &mut Rng, lo: i64, hi: i64) -> i64 {
    lo + ((rng.uniform() * (hi - lo + 1) as f64) as i64).min(hi - lo)
}

#[derive(Default)]
struct Seen {
    steps: u64,
    limiting: u64,
    saturated: u64,
    dead_band: u64,
    resets: u64,
    adopts: u64,
    ramping: u64,
}

/// The scenario below with eq. 11 read as `form`, asserting equality at every step.
fn run(form: PidForm) -> Seen {
    let mut robot = RobotDescription::vca_delta();
    robot.control.pid_form = form;
    let cpr = robot.sensors.counts_per_radian();
    let amps_per_count = robot.sensors.amps_per_count();
    let e = robot.electronics;
    let amps_per_pwm = e.supply_voltage / f64::from(e.pwm_max) / robot.actuator.resistance;
    let mut rng = Rng::new(11_2560);

    let mut loops = JointLoops::new(&robot);
    // Calibrated zeros a little off Vcc/2, as an ACS712's are (sixteenths of a count).
    let zero_q4 = [8197u16, 8186, 8203];
    let mut p = c_params(&loops, zero_q4);
    let mut c = [CJoint::new(); 3];
    let mut scale = 0u32; // JointLoops starts with the feedforward to ramp in

    let mut n = [0i32; 3];
    let mut target = [0i32; 3];
    let mut ff = [0i16; 3];
    let mut ie = [0i16; 3];
    let mut push = [0i32; 3];
    let mut limit = true;
    let mut last = [0i16; 3];
    let mut seen = Seen::default();

    for step in 0..20_000u32 {
        // The scenario, in phases of 1 s: its targets, feedforward, expected current and push.
        let phase = step % 1000;
        if phase == 0 {
            for j in 0..3 {
                target[j] = pick(&mut rng, 20, 320) as i32;
                ff[j] = pick(&mut rng, -30, 120) as i16;
                ie[j] = (f64::from(ff[j]) * amps_per_pwm / amps_per_count * 16.0).round() as i16;
            }
            limit = rng.uniform() < 0.8;
            push = [0; 3];
        }
        if phase == 300 {
            // A push on one or two joints: their current leaves the band, the limit pauses them.
            for j in 0..3 {
                if rng.uniform() < 0.6 {
                    push[j] = pick(&mut rng, -60, 60) as i32;
                }
            }
        }
        if phase == 550 {
            push = [0; 3];
            // A far target, held stiffly (no limit): the PWM saturates on the way.
            let j = pick(&mut rng, 0, 2) as usize;
            target[j] = if n[j] > 170 { -2000 } else { 2500 };
            limit = false;
        }
        if (800..900).contains(&phase) {
            // Wobbles of a count around the target: eq. 12's band.
            for j in 0..3 {
                target[j] = n[j] + pick(&mut rng, -1, 1) as i32;
            }
        }
        if rng.uniform() < 0.0015 {
            loops.reset();
            for j in &mut c {
                j.reset();
            }
            scale = 0;
            seen.resets += 1;
        }
        if rng.uniform() < 0.001 {
            // A hand-over from another mode: the loops start from the PWM applied, the whole
            // feedforward in force.
            let ff_current = ff.map(|f| f64::from(f) * amps_per_pwm);
            loops.adopt(last, ff_current);
            for j in 0..3 {
                c[j].adopt(last[j] - ff[j]);
            }
            scale = DC_FF_FULL;
            seen.adopts += 1;
        }
        if step == 7000 || step == 14_000 {
            // A new margin and gains: the integers change on both sides.
            let margin = if step == 7000 { 0.2 } else { 0.45 };
            loops.set_compliance(Compliance {
                enabled: true,
                margin,
            });
            let mut control = *loops.control();
            control.kp = [0.9, 0.5, 0.7];
            control.ki = [25.0, 10.0, 15.0];
            loops.set_control(control);
            p = c_params(&loops, zero_q4);
        }

        // The plant, roughly: the feedforward holds the joint, so the count moves the way the PWM
        // beyond it (and a push) drives it; the current follows the PWM as the static model
        // relates them (what holding takes is the feedforward's current), plus the push, plus
        // noise.
        let mut adc = [0u16; 3];
        let counts_per_pwm = amps_per_pwm / amps_per_count;
        for j in 0..3 {
            let drive = (i32::from(last[j]) - i32::from(ff[j])) / 10 - push[j] / 8;
            let jitter = pick(&mut rng, -1, 1) as i32 * i32::from(rng.uniform() < 0.2);
            n[j] += drive.clamp(-3, 3) + jitter;
            let counts = f64::from(zero_q4[j]) / 16.0
                + f64::from(last[j]) * counts_per_pwm
                + f64::from(push[j])
                + 0.7 * rng.normal();
            adc[j] = counts.round().clamp(1.0, 1022.0) as u16;
        }

        // What a driver reports for these integers, and the targets as the supervisor gives them.
        let m = Measurement {
            theta: n.map(|c| f64::from(c) / cpr),
            current: [0, 1, 2]
                .map(|j| (f64::from(adc[j]) - f64::from(zero_q4[j]) / 16.0) * amps_per_count),
            encoder_counts: n,
            current_counts: adc,
            force: None,
            board_loop: None,
        };
        let targets = JointTargets {
            theta: target.map(|t| f64::from(t) / cpr),
            expected_current: ie.map(|i| f64::from(i) / 16.0 * amps_per_count),
            feedforward_current: ff.map(|f| f64::from(f) * amps_per_pwm),
            limit,
        };
        let core = loops.update(&m, &targets, DT).pwm;

        let mut firmware = [0i16; 3];
        for j in 0..3 {
            let sp = DcSetpoint {
                target: target[j],
                ff: ff[j],
                ie: ie[j],
                limit: u8::from(limit),
            };
            c[j].current(&p, j as u8, adc[j]);
            firmware[j] = c[j].pid_scaled(&p, j as u8, n[j], &sp, scale);
        }
        scale = ramp(scale, 328);

        assert_eq!(
            core, firmware,
            "step {step}: delta-core {core:?}, firmware {firmware:?}"
        );
        assert_eq!(
            loops.paused(),
            c.map(|j| j.limiting()),
            "step {step}: the limit's pauses"
        );
        for j in 0..3 {
            seen.limiting += u64::from(c[j].limiting());
            seen.saturated += u64::from(core[j].unsigned_abs() == e.pwm_max);
            seen.dead_band += u64::from((target[j] - n[j]).abs() < i32::from(p.dead_band));
            seen.ramping += u64::from(scale < DC_FF_FULL);
            seen.steps += 1;
        }
        last = core;
    }
    seen
}

#[test]
fn delta_cores_joint_loop_and_the_firmwares_command_the_same_pwm_to_the_bit() {
    let seen = run(PidForm::Restored);
    println!(
        "{} joint-steps: {} limiting, {} saturated, {} in the dead band, {} ramping; {} resets, {} \
         hand-overs",
        seen.steps,
        seen.limiting,
        seen.saturated,
        seen.dead_band,
        seen.ramping,
        seen.resets,
        seen.adopts
    );
    assert!(
        seen.steps >= 30_000,
        "at least 10 000 measurements per joint"
    );
    assert!(seen.limiting > 500, "the limit acted: {}", seen.limiting);
    assert!(seen.saturated > 500, "saturation: {}", seen.saturated);
    assert!(seen.dead_band > 1000, "the dead band: {}", seen.dead_band);
    assert!(seen.resets > 5 && seen.adopts > 5, "{} resets", seen.resets);
    assert!(seen.ramping > 1000, "soft starts: {}", seen.ramping);
}

#[test]
fn eq_11_as_printed_runs_the_same_on_both_sides() {
    // The option reaches the firmware's arithmetic (Config flag AS_PRINTED → dc_params.as_printed)
    // and both sides integrate the literal form alike, saturation and dead band included.
    let seen = run(PidForm::AsPrinted);
    println!(
        "as printed: {} joint-steps: {} limiting, {} saturated, {} in the dead band",
        seen.steps, seen.limiting, seen.saturated, seen.dead_band
    );
    assert!(seen.steps >= 30_000);
    assert!(seen.saturated > 500, "saturation: {}", seen.saturated);
    assert!(seen.limiting > 100, "the limit acted: {}", seen.limiting);
}

//! `control.c` as avr-gcc builds it, run in simavr, against `control.c` as the host's C compiler
//! builds it: the same PWM and state, to the bit, over a random sequence of ticks through both the
//! per-joint functions and the three-joint ones the firmware's tick calls. (The inline MUL/MULSU
//! multiply exists only on the AVR.) `firmware/test/avr_control.c` is the AVR side, driven over
//! UART0.

#![cfg(simavr)]

use std::path::PathBuf;
use std::process::Command;

use delta_core::rng::Rng;
use delta_hil::avr::Avr;
use delta_hil::board_map;
use delta_hil::firmware_host::{CJoint, DC_FF_FULL, DcJoint, DcParams, DcSetpoint};

/// Builds the AVR program, or says why it cannot be (and fails where it must be able to).
fn build() -> Option<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let elf = std::env::temp_dir().join(format!("delta-avr-control-{}.elf", std::process::id()));
    let out = Command::new("avr-gcc")
        .args(["-std=c11", "-mmcu=atmega2560", "-DF_CPU=16000000UL", "-Os"])
        .args(["-Wall", "-Wextra", "-Werror", "-I"])
        .arg(root.join("firmware/include"))
        .arg(root.join("firmware/test/avr_control.c"))
        .arg(root.join("firmware/src/control.c"))
        .arg("-o")
        .arg(&elf)
        .output();
    match out {
        Ok(o) if o.status.success() => Some(elf),
        Ok(o) => panic!("avr-gcc failed:\n{}", String::from_utf8_lossy(&o.stderr)),
        Err(e) if std::env::var_os("DELTA_HIL_REQUIRED").is_some() => {
            panic!("avr-gcc is needed here: {e}")
        }
        Err(e) => {
            eprintln!("skipped: no avr-gcc ({e}); cargo xtask test installs it");
            None
        }
    }
}

/// The AVR side: records in, answers out.
struct Board {
    avr: Avr,
    out: Vec<u8>,
}

impl Board {
    fn exchange(&mut self, record: &[u8], answer: usize) -> Vec<u8> {
        let mut pending = record.iter().copied().peekable();
        let deadline = self.avr.cycle() + 16_000_000;
        while self.out.len() < answer {
            while let Some(&b) = pending.peek() {
                if !self.avr.uart_push(b) {
                    break;
                }
                pending.next();
            }
            let now = self.avr.cycle();
            assert!(
                now < deadline,
                "no answer to {:?}",
                record.first().map(|&c| c as char)
            );
            self.avr.run_until(now + 2000).expect("the program runs");
            self.avr.uart_take(&mut self.out);
        }
        let rest = self.out.split_off(answer);
        std::mem::replace(&mut self.out, rest)
    }
}

fn le16(b: &[u8]) -> u16 {
    u16::from_le_bytes([b[0], b[1]])
}

fn state(b: &[u8]) -> DcJoint {
    DcJoint {
        acc: i32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        n_prev: i32::from_le_bytes([b[4], b[5], b[6], b[7]]),
        e_prev: le16(&b[8..]) as i16,
        v: le16(&b[10..]) as i16,
        i_f: le16(&b[12..]) as i16,
        e_sum: le16(&b[14..]) as i16,
        flags: b[16],
    }
}

fn pick(rng: &mut Rng, lo: i64, hi: i64) -> i64 {
    lo + ((rng.uniform() * (hi - lo + 1) as f64) as i64).min(hi - lo)
}

fn params(rng: &mut Rng) -> DcParams {
    let mut u = |lo: i64, hi: i64| pick(rng, lo, hi) as u16;
    DcParams {
        pwm_max: u(1, 255),
        dead_band: u(0, 3),
        kp_q8: [u(0, 65535), u(0, 2000), u(0, 65535)],
        ki_q16: [u(0, 65535), u(0, 3000), u(0, 65535)],
        kd_q8: [u(0, 65535), u(0, 5000), u(0, 65535)],
        derivative_alpha_q16: u(0, 65535),
        current_alpha_q16: u(1, 65535),
        limiter_gain_q12: u(0, 65535),
        margin_q4: u(0, 800),
        overcurrent_q4: u(1, 16368),
        adc_zero_q4: [u(7000, 9000), u(0, 16368), u(7000, 9000)],
        compliance: u(0, 1) as u8,
        as_printed: u(0, 1) as u8,
    }
}

fn params_record(p: &DcParams) -> Vec<u8> {
    let mut r = vec![b'P'];
    let mut put = |v: u16| r.extend_from_slice(&v.to_le_bytes());
    put(p.pwm_max);
    put(p.dead_band);
    p.kp_q8
        .iter()
        .chain(&p.ki_q16)
        .chain(&p.kd_q8)
        .for_each(|&v| put(v));
    put(p.derivative_alpha_q16);
    put(p.current_alpha_q16);
    put(p.limiter_gain_q12);
    put(p.margin_q4);
    put(p.overcurrent_q4);
    p.adc_zero_q4.iter().for_each(|&v| put(v));
    r.push(p.compliance);
    r.push(p.as_printed);
    r
}

fn setpoint_bytes(r: &mut Vec<u8>, n: i32, sp: &DcSetpoint) {
    r.extend_from_slice(&n.to_le_bytes());
    r.extend_from_slice(&sp.target.to_le_bytes());
    r.extend_from_slice(&sp.ff.to_le_bytes());
    r.extend_from_slice(&sp.ie.to_le_bytes());
    r.push(sp.limit);
}

#[test]
fn avr_gcc_and_the_host_compute_the_same_joint_loop() {
    let Some(elf) = build() else { return };
    let avr = Avr::load(&elf, board_map::MCU, board_map::F_CPU).expect("load");
    let _ = std::fs::remove_file(&elf);
    let mut board = Board {
        avr,
        out: Vec::new(),
    };
    assert_eq!(board.exchange(&[], 1), b"!");

    let mut rng = Rng::new(328);
    let mut p = params(&mut rng);
    assert_eq!(board.exchange(&params_record(&p), 1), b"p");
    let mut host = [CJoint::new(); 3];
    let mut n = [0i32; 3];
    let mut sp = [DcSetpoint::default(); 3];
    let (mut singles, mut triples, mut limiting, mut saturated) = (0, 0, 0, 0);
    let mut scale = DC_FF_FULL;
    for step in 0..8000 {
        if rng.uniform() < 0.01 {
            p = params(&mut rng);
            assert_eq!(board.exchange(&params_record(&p), 1), b"p");
        }
        let j = (step % 3) as usize;
        let u = rng.uniform();
        if u < 0.005 {
            host[j].reset();
            assert_eq!(board.exchange(&[b'R', j as u8], 1), b"r");
            continue;
        }
        if u < 0.01 {
            let pwm = pick(&mut rng, -255, 255) as i16;
            host[j].adopt(pwm);
            let mut r = vec![b'A', j as u8];
            r.extend_from_slice(&pwm.to_le_bytes());
            assert_eq!(board.exchange(&r, 1), b"a");
            continue;
        }
        for k in 0..3 {
            n[k] = if rng.uniform() < 0.002 {
                i32::MAX
            } else {
                n[k].saturating_add(pick(&mut rng, -4, 4) as i32)
            };
            if rng.uniform() < 0.02 {
                let pm = i64::from(p.pwm_max);
                sp[k] = DcSetpoint {
                    target: n[k].saturating_add(pick(&mut rng, -500, 500) as i32),
                    ff: pick(&mut rng, -pm, pm) as i16,
                    ie: pick(&mut rng, -3000, 3000) as i16,
                    limit: u8::from(rng.uniform() < 0.7),
                };
            }
        }
        let adc = [0; 3].map(|_: u16| pick(&mut rng, 400, 620) as u16);
        // The soft start's share, now and then restarting.
        scale = if rng.uniform() < 0.01 {
            0
        } else {
            delta_hil::firmware_host::ramp(scale, 328)
        };
        if u < 0.5 {
            // The per-joint functions.
            singles += 1;
            let over = host[j].current(&p, j as u8, adc[j]);
            let mut r = vec![b'C', j as u8];
            r.extend_from_slice(&adc[j].to_le_bytes());
            let a = board.exchange(&r, 19);
            assert_eq!((a[0], a[1] != 0), (b'c', over));
            assert_eq!(state(&a[2..]), host[j].state, "current, step {step}");
            let pwm = host[j].pid_scaled(&p, j as u8, n[j], &sp[j], scale);
            let mut r = vec![b'D', j as u8];
            r.extend_from_slice(&scale.to_le_bytes());
            setpoint_bytes(&mut r, n[j], &sp[j]);
            let a = board.exchange(&r, 20);
            assert_eq!(a[0], b'd');
            assert_eq!(
                le16(&a[1..]) as i16,
                pwm,
                "PWM, step {step}: {p:?} {:?}",
                sp[j]
            );
            assert_eq!(state(&a[3..]), host[j].state, "PID state, step {step}");
            limiting += u32::from(host[j].limiting());
            saturated += u32::from(pwm.unsigned_abs() == p.pwm_max);
        } else {
            // The three-joint functions of the firmware's tick.
            triples += 1;
            let mut r = vec![b'T'];
            r.extend_from_slice(&scale.to_le_bytes());
            for k in 0..3 {
                r.extend_from_slice(&adc[k].to_le_bytes());
                setpoint_bytes(&mut r, n[k], &sp[k]);
            }
            let a = board.exchange(&r, 1 + 1 + 6 + 51);
            assert_eq!(a[0], b't');
            let mut over = 0u8;
            let mut pwm = [0i16; 3];
            for k in 0..3 {
                over |= u8::from(host[k].current(&p, k as u8, adc[k])) << k;
            }
            for k in 0..3 {
                pwm[k] = host[k].pid_scaled(&p, k as u8, n[k], &sp[k], scale);
            }
            assert_eq!(a[1], over, "step {step}");
            for k in 0..3 {
                assert_eq!(le16(&a[2 + 2 * k..]) as i16, pwm[k], "PWM {k}, step {step}");
                assert_eq!(
                    state(&a[8 + 17 * k..]),
                    host[k].state,
                    "state {k}, step {step}"
                );
                limiting += u32::from(host[k].limiting());
                saturated += u32::from(pwm[k].unsigned_abs() == p.pwm_max);
            }
        }
    }
    assert!(singles > 1000 && triples > 1000);
    assert!(limiting > 100 && saturated > 100, "{limiting} {saturated}");
}

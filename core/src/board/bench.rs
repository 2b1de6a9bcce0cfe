//! The stdin commands of a board on the bench without the hardware: `delta-server emulate-board`
//! (this model against the physics) and `delta-hil` (the firmware in simavr) take the same lines
//! and answer them alike, so a test can drive either. One command per line; each is answered with
//! one line: `ok <command>`, `error: <why>`, or the data a query asks for.
//!
//! | command | does |
//! |---|---|
//! | `unplug` | closes the pty: the port vanishes (the board runs on, hearing nothing) |
//! | `replug` | a new pty; the link's symlink points at it |
//! | `stall MS` | the board goes silent for MS ms of simulated time |
//! | `corrupt P` | flips one bit in a share P (0..=1) of the frames the board sends |
//! | `push FX FY FZ` | a hand's force on the platform, N (`push 0 0 0` lets go) |
//! | `quit` | stops and removes the symlink (so does the end of stdin) |
//! | `pwm` | answers `pwm T_S P0 P1 P2 SINCE_S`: simulated time, the PWM the board drives, and the simulated time it took these values |
//! | `state` | answers `state T_S MODE FAULTS C0 C1 C2`: the board's mode (0 Idle, 1 Pwm, 2 JointPid), latched fault bits and encoder counts, from the last telemetry it sent (`error:` before its first) |
//! | `plant` | answers `plant T_S θ0 θ1 θ2 I0 I1 I2`: the simulated joint angles (rad) and coil currents (A) |
//! | `isr` | answers `isr N MAX_OWN MAX_RESPONSE`: the 1 kHz tick's runs and worst cycles (the simulated chip only) |
//!
//! This is the parser both share (its messages are `delta-hil`'s); what each does is theirs.

use crate::link::Telemetry;

/// One parsed command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Close the pty.
    Unplug,
    /// Open a new pty.
    Replug,
    /// Silence for this long, ms.
    Stall(u32),
    /// Corrupt this share of frames.
    Corrupt(f64),
    /// External force on the platform, N.
    Push([f64; 3]),
    /// Stop.
    Quit,
    /// Report the PWM.
    Pwm,
    /// Report the board's mode, faults and counts.
    State,
    /// Report the plant's angles and currents.
    Plant,
    /// Report the tick's timing.
    Isr,
}

/// The longest stall, ms.
pub const MAX_STALL_MS: u32 = 600_000;
/// The largest push, N (far beyond what the actuators can resist).
pub const MAX_PUSH: f64 = 100.0;

impl Command {
    /// Parses one line.
    pub fn parse(line: &str) -> Result<Self, String> {
        let mut words = line.split_whitespace();
        let name = words.next().ok_or("empty command")?;
        let args: Vec<&str> = words.collect();
        let none = |c: Command| {
            if args.is_empty() {
                Ok(c)
            } else {
                Err(format!("{name} takes no arguments"))
            }
        };
        match name {
            "unplug" => none(Command::Unplug),
            "replug" => none(Command::Replug),
            "quit" => none(Command::Quit),
            "pwm" => none(Command::Pwm),
            "state" => none(Command::State),
            "plant" => none(Command::Plant),
            "isr" => none(Command::Isr),
            "stall" => match args.as_slice() {
                [ms] => ms
                    .parse::<u32>()
                    .ok()
                    .filter(|&ms| ms <= MAX_STALL_MS)
                    .map(Command::Stall)
                    .ok_or(format!("stall takes milliseconds, 0..={MAX_STALL_MS}")),
                _ => Err("usage: stall MS".into()),
            },
            "corrupt" => match args.as_slice() {
                [p] => p
                    .parse::<f64>()
                    .ok()
                    .filter(|p| (0.0..=1.0).contains(p))
                    .map(Command::Corrupt)
                    .ok_or("corrupt takes a share of frames, 0..=1".into()),
                _ => Err("usage: corrupt P".into()),
            },
            "push" => match args.as_slice() {
                [x, y, z] => {
                    let parse = |s: &str| {
                        s.parse::<f64>()
                            .ok()
                            .filter(|f| f.is_finite() && f.abs() <= MAX_PUSH)
                    };
                    match (parse(x), parse(y), parse(z)) {
                        (Some(x), Some(y), Some(z)) => Ok(Command::Push([x, y, z])),
                        _ => Err(format!(
                            "push takes three forces in N, each within ±{MAX_PUSH}"
                        )),
                    }
                }
                _ => Err("usage: push FX FY FZ".into()),
            },
            other => Err(format!(
                "unknown command {other:?} (unplug, replug, stall MS, corrupt P, push FX FY FZ, \
                 quit, pwm, state, plant, isr)"
            )),
        }
    }
}

/// The acknowledgement of an applied command: `ok ` and the command as given.
pub fn ok(line: &str) -> String {
    format!(
        "ok {}",
        line.split_whitespace().collect::<Vec<_>>().join(" ")
    )
}

/// The answer to `pwm` at simulated time `t` s: the PWM driven, and since when.
pub fn pwm_line(t: f64, pwm: [i16; 3], since: f64) -> String {
    format!("pwm {t:.6} {} {} {} {since:.6}", pwm[0], pwm[1], pwm[2])
}

/// The answer to `state` at simulated time `t` s, from the last telemetry the board sent.
pub fn state_line(t: f64, last: Option<&Telemetry>) -> String {
    match last {
        Some(tm) => format!(
            "state {t:.6} {} {} {} {} {}",
            tm.mode as u8,
            tm.faults.bits(),
            tm.counts[0],
            tm.counts[1],
            tm.counts[2]
        ),
        None => "error: the board has sent no telemetry yet".into(),
    }
}

/// The answer to `plant` at simulated time `t` s: joint angles, rad, and coil currents, A.
pub fn plant_line(t: f64, theta: [f64; 3], current: [f64; 3]) -> String {
    format!(
        "plant {t:.6} {:.6} {:.6} {:.6} {:.4} {:.4} {:.4}",
        theta[0], theta[1], theta[2], current[0], current[1], current[2]
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::{FaultBits, Mode};

    #[test]
    fn commands_parse_and_bad_ones_say_why() {
        assert_eq!(Command::parse("unplug"), Ok(Command::Unplug));
        assert_eq!(Command::parse("state"), Ok(Command::State));
        assert_eq!(Command::parse("plant"), Ok(Command::Plant));
        assert_eq!(Command::parse("pwm"), Ok(Command::Pwm));
        assert_eq!(Command::parse("  stall 120 "), Ok(Command::Stall(120)));
        assert_eq!(Command::parse("corrupt 0.5"), Ok(Command::Corrupt(0.5)));
        assert_eq!(
            Command::parse("push 0 -1.5 2"),
            Ok(Command::Push([0.0, -1.5, 2.0]))
        );
        for bad in [
            "",
            "stall",
            "stall -1",
            "stall x",
            "corrupt 2",
            "corrupt nan",
            "push 1 2",
            "push 1 2 inf",
            "push 1 2 1000",
            "quit now",
            "dance",
        ] {
            assert!(Command::parse(bad).is_err(), "{bad:?} accepted");
        }
        assert_eq!(ok(" stall   50 "), "ok stall 50");
    }

    #[test]
    fn the_queries_answer_in_the_harness_format() {
        assert_eq!(
            pwm_line(1.5, [1, -2, 0], 0.25),
            "pwm 1.500000 1 -2 0 0.250000"
        );
        let t = Telemetry {
            mode: Mode::JointPid,
            faults: FaultBits::WATCHDOG,
            counts: [1, 2, -3],
            ..Telemetry::default()
        };
        assert_eq!(state_line(2.0, Some(&t)), "state 2.000000 2 1 1 2 -3");
        assert!(state_line(0.0, None).starts_with("error: "));
        assert_eq!(
            plant_line(0.0, [0.1, 0.2, 0.3], [1.0, 0.0, -1.0]),
            "plant 0.000000 0.100000 0.200000 0.300000 1.0000 0.0000 -1.0000"
        );
    }
}

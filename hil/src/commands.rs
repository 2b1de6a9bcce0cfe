//! The harness's stdin commands, one per line, the same as `delta-server emulate-board` takes;
//! each is answered with one line: `ok <command>` or `error: <why>`, or the data a query asks for.
//!
//! | command | does |
//! |---|---|
//! | `unplug` | closes the pty: the port vanishes (the firmware runs on, hearing nothing) |
//! | `replug` | a new pty; the link's symlink points at it |
//! | `stall MS` | the board goes silent for MS ms of simulated time (its bytes are dropped) |
//! | `corrupt P` | flips one bit in a share P (0..=1) of the frames the board sends |
//! | `push FX FY FZ` | a hand's force on the platform, N (`push 0 0 0` lets go) |
//! | `quit` | stops the harness and removes the symlink (so does the end of stdin) |
//! | `pwm` | answers `pwm T_S P0 P1 P2 SINCE_S`: simulated time, the PWM the firmware drives, and the simulated time it took these values |
//! | `state` | answers `state T_S MODE FAULTS C0 C1 C2`: the board's mode (0 Idle, 1 Pwm, 2 JointPid), latched fault bits and encoder counts, from the last telemetry it sent (`error:` before its first) |
//! | `plant` | answers `plant T_S θ0 θ1 θ2 I0 I1 I2`: the simulated robot's joint angles (rad) and coil currents (A) |
//! | `isr` | answers `isr N MAX_OWN MAX_RESPONSE`: the 1 kHz tick's runs and worst cycles |

/// One parsed command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Close the pty.
    Unplug,
    /// Open a new pty.
    Replug,
    /// Drop the board's output for this long, ms.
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

#[cfg(test)]
mod tests {
    use super::*;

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
}

//! `delta-hil`: the board's firmware in a simulated ATmega2560 on a pseudo-terminal of its own.
//!
//! The first line on stdout is the path of the port (a symlink to the pty), bare; then each stdin
//! command is answered with one line (docs/FIRMWARE.md, "Hardware in the loop"). simavr's own
//! messages go to stderr: stdout carries nothing but the path and the replies.

#[cfg(not(simavr))]
fn main() -> std::process::ExitCode {
    eprintln!(
        "delta-hil: simavr is not installed, so this build has no harness (no C of it was \
         compiled); cargo xtask test installs it (Debian: apt-get install simavr libsimavr-dev \
         libelf-dev gcc-avr avr-libc binutils-avr), then rebuild"
    );
    std::process::ExitCode::from(2)
}

#[cfg(simavr)]
fn main() -> anyhow::Result<()> {
    use std::io::Write;

    use anyhow::Context;
    use clap::Parser;
    use delta_core::robot::RobotDescription;

    /// The board's firmware in simavr's ATmega2560, wired to the delta-core plant, its UART0 on a
    /// pty (first stdout line: the port's path).
    #[derive(Parser, Debug)]
    #[command(version)]
    struct Args {
        /// The firmware ELF (default: target/firmware/delta.elf, or $DELTA_FIRMWARE_ELF).
        #[arg(long)]
        elf: Option<std::path::PathBuf>,
        /// A robot description TOML (default: the built-in vca-delta).
        #[arg(long)]
        robot: Option<std::path::PathBuf>,
        /// Where to put the port's symlink (default: a fresh temporary path).
        #[arg(long)]
        link: Option<std::path::PathBuf>,
        /// Run as fast as possible instead of keeping to the wall clock.
        #[arg(long)]
        unpaced: bool,
        /// Stop after this many simulated seconds (stdin's end then does not stop it).
        #[arg(long)]
        seconds: Option<f64>,
        /// Drive the firmware with the built-in PC scenario instead of a pty (unpaced), and print
        /// the interrupt timing, stack depth and speed.
        #[arg(long)]
        workout: bool,
    }

    let args = Args::parse();
    // simavr may print to stdout; stdout is for the port's path and the replies only.
    let out = nix::unistd::dup(std::io::stdout()).context("dup stdout")?;
    nix::unistd::dup2_stdout(std::io::stderr()).context("stdout to stderr")?;
    let mut out = std::fs::File::from(out);

    let robot = match &args.robot {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            RobotDescription::from_toml(&text)
                .with_context(|| format!("loading {}", path.display()))?
        }
        None => RobotDescription::vca_delta(),
    };
    let elf = args.elf.unwrap_or_else(delta_hil::default_elf);
    if !elf.is_file() {
        anyhow::bail!(
            "no firmware at {} (cargo xtask firmware builds it)",
            elf.display()
        );
    }
    if args.workout {
        let report = delta_hil::scenario::workout(&elf, &robot, args.seconds.unwrap_or(5.0))?;
        write!(out, "{}", report.table())?;
        return Ok(());
    }
    let summary = delta_hil::bridge::run(
        delta_hil::bridge::Options {
            elf,
            robot,
            link: args.link,
            paced: !args.unpaced,
            seconds: args.seconds,
        },
        &mut out,
    )?;
    eprintln!("delta-hil: {summary}");
    Ok(())
}

//! `cargo xtask hil [ARGS]`: installs the AVR toolchain and simavr if missing, builds the
//! firmware and the `delta-hil` harness, and runs the harness with ARGS (`--workout` for the
//! interrupt timing and speed report; no ARGS: the board on a pty, paced, until `quit`).

use std::path::Path;

use crate::{cmd, deps, firmware};

/// Builds what the harness needs and runs it.
pub fn run(root: &Path, args: &[String]) -> anyhow::Result<()> {
    deps::ensure_avr_packages()?;
    let fw = firmware::build(root)?;
    cmd::run(cmd::cargo(root).args(["build", "--package", "delta-hil"]))?;
    let exe = crate::target_dir(root).join("debug/delta-hil");
    let mut harness = std::process::Command::new(exe);
    harness.arg("--elf").arg(&fw.elf).args(args);
    cmd::run(&mut harness)
}

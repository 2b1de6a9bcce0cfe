//! How much disk the build has left: a full `cargo xtask test` writes several GiB into the target
//! directory, and a linker that runs out of disk dies with SIGBUS rather than a clear message, so
//! the free space is printed before the build starts and a shortfall is named up front.

use std::path::Path;
use std::process::Command;

use crate::cmd;

/// Room for a cold `cargo xtask test`: it leaves about 4 GiB in the target directory (measured,
/// see README.md), plus headroom for the linker's temporary files and the tests' own.
const NEEDED_GIB: f64 = 6.0;

/// Prints the free space on the filesystem holding `target_dir`, with a warning when it is below
/// what a cold build needs. Says nothing when `df` cannot tell (the build then finds out itself).
pub fn report_free(target_dir: &Path) {
    // The target directory may not exist yet on a fresh clone; its parent does.
    let probe = target_dir
        .ancestors()
        .find(|dir| dir.exists())
        .unwrap_or(target_dir);
    let Some(free_gib) = free_gib(probe) else {
        return;
    };
    println!(
        "xtask: {free_gib:.1} GiB free for {} (a cold build needs about {NEEDED_GIB} GiB)",
        target_dir.display()
    );
    if free_gib < NEEDED_GIB {
        println!(
            "xtask: warning: the build may run out of disk; free space or set CARGO_TARGET_DIR elsewhere"
        );
    }
}

/// Free space in GiB from POSIX `df -Pk` (the second line's fourth column, in KiB).
fn free_gib(path: &Path) -> Option<f64> {
    let out = cmd::output(Command::new("df").arg("-Pk").arg(path))?;
    let kib: f64 = out
        .lines()
        .nth(1)?
        .split_whitespace()
        .nth(3)?
        .parse()
        .ok()?;
    Some(kib / (1024.0 * 1024.0))
}

//! `cargo xtask fuzz [--seconds N] [TARGET ...]`: every fuzz target (or those named) under
//! libFuzzer for N seconds each (default 60), one after the other.
//!
//! The engine is `cargo fuzz` (libFuzzer, with AddressSanitizer and debug assertions, so an
//! arithmetic overflow is a finding too). It needs nightly flags; on the stable toolchain
//! `RUSTC_BOOTSTRAP=1` lets it through. The harness (`fuzz/libfuzzer/`) is a crate outside the
//! workspace, built here into `target/fuzz/`; its targets are the plain functions of `delta-fuzz`
//! (`fuzz/src/`), which the corpus replay test runs in `cargo xtask test`.
//!
//! Each target starts from its committed corpus (`fuzz/corpus/<target>/`, read only) and keeps the
//! inputs it finds interesting in `target/fuzz/corpus/<target>/`. An input that crashes, hangs
//! (`-timeout`) or allocates too much (`-malloc_limit_mb`, `-rss_limit_mb`) is written straight into
//! the committed corpus as `crash-…`, `timeout-…` or `oom-…`: the replay test then fails until the
//! bug is fixed, and the file is committed with the fix.

use std::path::Path;
use std::process::{Command, Stdio};

use anyhow::{Context, bail};

use crate::cmd;

/// The targets, and the largest input each looks at (`delta_fuzz::Target::max_len`).
const TARGETS: [(&str, usize); 5] = [
    ("ws_command", 16 * 1024),
    ("rest_body", 16 * 1024),
    ("robot_toml", 64 * 1024),
    ("link_decoder", 4 * 1024),
    ("board_frames", 4 * 1024),
];

/// Seconds per input before libFuzzer calls it a hang (an input takes well under a millisecond).
const TIMEOUT_S: u32 = 5;
/// Largest single allocation, MiB: no input should need more than a few.
const MALLOC_LIMIT_MB: u32 = 256;
/// Largest resident size, MiB (AddressSanitizer's shadow memory included).
const RSS_LIMIT_MB: u32 = 2048;

const USAGE: &str = "usage: cargo xtask fuzz [--seconds N] [TARGET ...]";

/// What one target's run did.
struct Run {
    target: &'static str,
    seconds: u64,
    execs: Option<u64>,
    new_units: Option<u64>,
    ok: bool,
}

/// Builds the harness and runs the targets.
pub fn run(root: &Path, args: &[String]) -> anyhow::Result<()> {
    let mut seconds = 60u64;
    let mut chosen = Vec::new();
    let mut args = args.iter();
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--seconds" => {
                let n = args.next().context(USAGE)?;
                seconds = n
                    .parse()
                    .with_context(|| format!("--seconds {n}: {USAGE}"))?;
            }
            name => match TARGETS.iter().find(|(t, _)| *t == name) {
                Some(&target) => chosen.push(target),
                None => bail!("no fuzz target {name:?}; {USAGE}"),
            },
        }
    }
    if chosen.is_empty() {
        chosen = TARGETS.to_vec();
    }
    ensure_cargo_fuzz(root)?;
    let target_dir = crate::target_dir(root).join("fuzz");
    cmd::run(
        cmd::cargo(root)
            .env("RUSTC_BOOTSTRAP", "1")
            .args([
                "fuzz",
                "build",
                "--fuzz-dir",
                "fuzz/libfuzzer",
                "--target-dir",
            ])
            .arg(&target_dir),
    )?;
    let bin_dir = target_dir.join(host_triple()).join("release");
    let mut runs = Vec::new();
    for (target, max_len) in chosen {
        runs.push(run_target(
            root,
            &bin_dir,
            &target_dir,
            target,
            max_len,
            seconds,
        )?);
    }
    println!("\nxtask: fuzz, {seconds} s per target");
    println!("| target | seconds | execs | execs/s | new inputs | result |");
    println!("|---|---:|---:|---:|---:|---|");
    for r in &runs {
        let show = |n: Option<u64>| n.map_or("?".into(), |n| n.to_string());
        let rate = r
            .execs
            .map_or("?".into(), |n| (n / r.seconds.max(1)).to_string());
        let result = if r.ok { "no finding" } else { "FINDING" };
        println!(
            "| {} | {} | {} | {rate} | {} | {result} |",
            r.target,
            r.seconds,
            show(r.execs),
            show(r.new_units)
        );
    }
    let failed: Vec<_> = runs.iter().filter(|r| !r.ok).map(|r| r.target).collect();
    if !failed.is_empty() {
        bail!(
            "findings in {failed:?}: the inputs are in fuzz/corpus/<target>/ (crash-*, timeout-*, \
             oom-*); fix the bug, keep the file, and `cargo test -p delta-fuzz` replays it"
        );
    }
    Ok(())
}

/// One target for `seconds`, its log in `target/fuzz/<target>.log`.
fn run_target(
    root: &Path,
    bin_dir: &Path,
    target_dir: &Path,
    target: &'static str,
    max_len: usize,
    seconds: u64,
) -> anyhow::Result<Run> {
    let seeds = root.join("fuzz/corpus").join(target);
    let work = target_dir.join("corpus").join(target);
    std::fs::create_dir_all(&work).with_context(|| format!("create {}", work.display()))?;
    let log_path = target_dir.join(format!("{target}.log"));
    let log = std::fs::File::create(&log_path)
        .with_context(|| format!("create {}", log_path.display()))?;
    let mut command = Command::new(bin_dir.join(target));
    command
        .current_dir(root)
        .arg(&work)
        .arg(&seeds)
        .arg(format!("-max_total_time={seconds}"))
        .arg(format!("-max_len={max_len}"))
        .arg(format!("-timeout={TIMEOUT_S}"))
        .arg(format!("-malloc_limit_mb={MALLOC_LIMIT_MB}"))
        .arg(format!("-rss_limit_mb={RSS_LIMIT_MB}"))
        .arg(format!("-artifact_prefix={}/", seeds.display()))
        .arg("-print_final_stats=1")
        .stdout(Stdio::null())
        .stderr(log);
    println!(
        "xtask: fuzzing {target} for {seconds} s (log: {})",
        log_path.display()
    );
    let status = command
        .status()
        .with_context(|| format!("cannot start the {target} fuzzer"))?;
    let text = std::fs::read_to_string(&log_path).unwrap_or_default();
    let stat = |name: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("stat::{name}:")))
            .and_then(|v| v.trim().parse().ok())
    };
    if !status.success() {
        let tail: Vec<_> = text.lines().rev().take(30).collect();
        for line in tail.into_iter().rev() {
            println!("  {line}");
        }
    }
    Ok(Run {
        target,
        seconds,
        execs: stat("number_of_executed_units"),
        new_units: stat("new_units_added"),
        ok: status.success(),
    })
}

/// Installs cargo-fuzz when `cargo fuzz` is missing.
fn ensure_cargo_fuzz(root: &Path) -> anyhow::Result<()> {
    if cmd::output(cmd::cargo(root).args(["fuzz", "--version"])).is_some() {
        return Ok(());
    }
    cmd::run(cmd::cargo(root).args(["install", "cargo-fuzz", "--locked"]))
}

/// The triple cargo-fuzz builds for: this machine's.
fn host_triple() -> String {
    cmd::output(Command::new("rustc").arg("-vV"))
        .and_then(|out| {
            out.lines()
                .find_map(|l| l.strip_prefix("host: ").map(str::to_owned))
        })
        .unwrap_or_else(|| "x86_64-unknown-linux-gnu".into())
}

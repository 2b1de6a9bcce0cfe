//! `cargo xtask`: the project's automation, in Rust rather than shell.
//!
//! - `cargo xtask run [SERVER ARGS]`: build the web bundle, then start `delta-server` with the
//!   simulator (http://127.0.0.1:8080 unless `--addr` says otherwise).
//! - `cargo xtask web [--debug]`: build `delta-app` for wasm32 and bindgen it into `web/dist/`.
//! - `cargo xtask test`: install what is missing (wasm32 target, Mesa's CPU Vulkan, Chromium and
//!   ChromeDriver), build the web bundle, then run formatting, lints and every test binary, and
//!   print a table of the steps and their times.
//! - `cargo xtask bench`: the benchmarks, each printing its table, then one table of their
//!   figures beside their goals, also written to `target/bench.md`.
//! - `cargo xtask firmware`: the board's firmware with avr-gcc into `target/firmware/delta.elf`
//!   and `.hex`, with its flash and RAM use against the budgets.
//! - `cargo xtask snapshots [--update]`: the app's golden images checked, or rendered anew.
//! - `cargo xtask fuzz [--seconds N] [TARGET ...]`: each fuzz target under libFuzzer for N s.
//! - `cargo xtask soak [--minutes N] [--seed S]`: the real server under random clients for N min.
//! - `cargo xtask hil [ARGS]`: the firmware and the `delta-hil` harness built, then the harness
//!   run with ARGS (`--workout`: interrupt timing and speed; none: the board on a pty).

mod bench;
mod cmd;
mod deps;
mod disk;
mod firmware;
mod fuzz;
mod hil;
mod snapshots;
mod soak;
mod steps;
mod test;
mod web;

use std::path::PathBuf;

use anyhow::{Context, bail};

const USAGE: &str = "usage: cargo xtask <run [SERVER ARGS] | web [--debug] | test | snapshots [--update] | bench \
     | firmware | hil [ARGS] | fuzz [--seconds N] [TARGET ...] | soak [--minutes N] [--seed S]>";

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let task = args.next();
    let rest: Vec<String> = args.collect();
    let root = workspace_root()?;
    match task.as_deref() {
        Some("run") => run(&root, &rest),
        Some("web") => {
            let profile = match rest.as_slice() {
                [] => web::Profile::Release,
                [flag] if flag == "--debug" => web::Profile::Debug,
                _ => bail!("{USAGE}"),
            };
            web::build(&root, profile)
        }
        Some("bench") => {
            if !rest.is_empty() {
                bail!("{USAGE}");
            }
            bench::run(&root)
        }
        Some("firmware") => {
            if !rest.is_empty() {
                bail!("{USAGE}");
            }
            firmware::build(&root).map(|_| ())
        }
        Some("hil") => hil::run(&root, &rest),
        Some("fuzz") => fuzz::run(&root, &rest),
        Some("soak") => soak::run(&root, &rest),
        Some("snapshots") => snapshots::run(&root, &rest),
        Some("test") => {
            if !rest.is_empty() {
                bail!("{USAGE}");
            }
            test::run(&root)
        }
        _ => bail!("{USAGE}"),
    }
}

/// The workspace root: the parent of this crate's manifest directory.
fn workspace_root() -> anyhow::Result<PathBuf> {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    manifest
        .parent()
        .map(PathBuf::from)
        .context("xtask is not inside a workspace")
}

/// Where cargo puts its output: `CARGO_TARGET_DIR` or `target/` in the workspace.
fn target_dir(root: &std::path::Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), Into::into)
}

fn run(root: &std::path::Path, server_args: &[String]) -> anyhow::Result<()> {
    deps::ensure_wasm_target()?;
    web::build(root, web::Profile::Release)?;
    let mut command = cmd::cargo(root);
    command.args([
        "run",
        "--release",
        "--package",
        "delta-server",
        "--",
        "serve",
    ]);
    command.args(server_args);
    println!(
        "xtask: starting delta-server; open the address it prints (http://127.0.0.1:8080 by default)"
    );
    cmd::run(&mut command)
}

/// Mesa's Vulkan device-select layer complains on every device creation when there is no
/// `XDG_RUNTIME_DIR` (as in CI containers); give it a private one so test logs stay readable.
pub(crate) fn quiet_mesa(
    root: &std::path::Path,
    command: &mut std::process::Command,
) -> anyhow::Result<()> {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = target_dir(root).join("xdg-runtime");
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700))?;
        }
        command.env("XDG_RUNTIME_DIR", dir);
    }
    Ok(())
}

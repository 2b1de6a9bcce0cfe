//! `cargo xtask test`: everything CI checks, in the order that fails fastest, with a table of the
//! steps and their times at the end.
//!
//! **Lints and tests share one build.** `cargo clippy` type-checks every dependency in check mode,
//! and `cargo test` then compiles them all again in build mode: two passes over the whole tree (the
//! check pass alone took 6 of a cold run's 24 minutes). Here the test build itself runs clippy on the
//! workspace's crates: `clippy-driver` as cargo's `RUSTC_WORKSPACE_WRAPPER` (exactly what `cargo
//! clippy` sets up, but for a build instead of a check), with `-D warnings` passed the way `cargo
//! clippy -- -D warnings` passes it. Dependencies are compiled once, by plain rustc; a lint in our
//! code fails the build with clippy's usual message. Every later `cargo test` runs with the same
//! environment, so nothing is rebuilt.
//!
//! **One row per test binary.** After the build, each test executable runs on its own, as `cargo
//! test` would run it (from its package's directory, with `CARGO_MANIFEST_DIR` set), so the table
//! shows which binary costs what. Not `cargo test -p PKG --test NAME`: cargo unifies features over
//! the packages it is asked to build, so one package alone resolves other features of shared
//! dependencies than the workspace build did and compiles them all again.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::{Context, bail};

use crate::deps::{self, Found};
use crate::steps::Steps;
use crate::{cmd, disk, firmware, web};

/// How `cargo clippy -- -D warnings` hands its arguments to `clippy-driver`.
const CLIPPY_ARGS: &str = "-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__";

/// One test target the build produced.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct TestTarget {
    package: String,
    /// `lib`, `bin`, `test` or `bench`.
    kind: String,
    name: String,
    executable: PathBuf,
    /// The package's directory: where `cargo test` runs its tests.
    package_dir: PathBuf,
}

impl TestTarget {
    fn label(&self) -> String {
        match self.kind.as_str() {
            "lib" => format!("test {} (unit)", self.package),
            _ => format!("test {} {} {}", self.package, self.kind, self.name),
        }
    }

    /// The test executable, set up as `cargo test` runs it.
    fn command(&self) -> Command {
        let mut command = Command::new(&self.executable);
        command
            .current_dir(&self.package_dir)
            .env("CARGO_MANIFEST_DIR", &self.package_dir)
            .env("CARGO_PKG_NAME", &self.package);
        command
    }
}

/// Runs the whole pipeline; prints the step table whether it passes or not.
pub fn run(root: &Path) -> anyhow::Result<()> {
    let mut steps = Steps::default();
    let result = pipeline(root, &mut steps);
    println!("\nxtask: steps\n{}", steps.table());
    match &result {
        Ok(()) => println!("xtask: all tests passed"),
        Err(e) => println!("xtask: FAILED: {e:#}"),
    }
    result
}

fn pipeline(root: &Path, steps: &mut Steps) -> anyhow::Result<()> {
    if steps.run("wasm32 target", deps::ensure_wasm_target)? == Found::Present {
        steps.mark_last_skipped();
    }
    if steps.run("apt packages", deps::ensure_test_packages)? == Found::Present {
        steps.mark_last_skipped();
    }
    disk::report_free(&crate::target_dir(root));
    steps.run("fmt --check", || {
        cmd::run(cmd::cargo(root).args(["fmt", "--all", "--", "--check"]))
    })?;
    // Before the workspace build: delta-hil's tests run this ELF in simavr.
    steps.run("firmware (avr-gcc, size budgets)", || firmware::build(root))?;
    steps.run("web bundle (wasm-release)", || {
        web::build(root, web::Profile::Release)
    })?;
    let targets = steps.run("build + clippy (all targets)", || build(root))?;
    for target in &targets {
        if target.kind == "bench" {
            // Benches only measure under `cargo bench`; building them (above) is the check.
            continue;
        }
        steps.run(target.label(), || {
            let mut command = target.command();
            crate::quiet_mesa(root, &mut command)?;
            // The packages are installed here: a hardware-in-the-loop test that finds no
            // harness or no firmware fails instead of skipping.
            command.env("DELTA_HIL_REQUIRED", "1");
            command.env(
                "DELTA_FIRMWARE_ELF",
                firmware::out_dir(root).join("delta.elf"),
            );
            cmd::run(&mut command)
        })?;
    }
    // Issue 14's soak: the e2e binary's ignored `soak::soak`, 2 minutes against the real server.
    let e2e = targets
        .iter()
        .find(|t| t.package == "delta-server" && t.kind == "test" && t.name == "e2e")
        .context("the build produced no e2e test binary for the soak")?;
    steps.run("soak (2 min, tests/soak.rs)", || {
        let mut command = e2e.command();
        crate::soak::Settings::minutes(2.0).apply(&mut command);
        cmd::run(&mut command)
    })?;
    Ok(())
}

/// The environment under which our crates are compiled by clippy.
fn lint_environment(command: &mut Command) {
    command
        .env("RUSTC_WORKSPACE_WRAPPER", clippy_driver())
        .env("CLIPPY_ARGS", CLIPPY_ARGS);
}

/// `clippy-driver` of the toolchain running xtask (next to its `cargo`), else from `PATH`.
fn clippy_driver() -> std::ffi::OsString {
    if let Some(cargo) = std::env::var_os("CARGO") {
        let sibling = Path::new(&cargo).with_file_name("clippy-driver");
        if sibling.is_file() {
            return sibling.into_os_string();
        }
    }
    "clippy-driver".into()
}

/// The two builds of [`build`]: the workspace without xtask, then xtask alone.
///
/// xtask is built alone because that is how `cargo xtask` builds it. In one workspace-wide build
/// its dependencies took the features the other crates unify on, so every one of them (walrus,
/// wasmparser, gimli, wasm-bindgen's CLI support: opt-level 2, a cold build's slowest few) was
/// compiled a second time with another hash; alone, its test build reuses what `cargo xtask`
/// already compiled, and the workspace build no longer has them at all.
const SELECTIONS: [&[&str]; 2] = [
    &["--workspace", "--exclude", "xtask"],
    &["--package", "xtask"],
];

/// Builds every target of the workspace in test mode, linted, and lists the test binaries.
fn build(root: &Path) -> anyhow::Result<Vec<TestTarget>> {
    let mut targets = Vec::new();
    for selection in SELECTIONS {
        let mut command = cmd::cargo(root);
        command.arg("test").args(selection).args([
            "--all-targets",
            "--no-run",
            "--message-format=json-render-diagnostics",
        ]);
        lint_environment(&mut command);
        println!(
            "xtask: $ cargo test {} --all-targets --no-run (linted by clippy-driver)",
            selection.join(" ")
        );
        let output = command
            .stderr(Stdio::inherit())
            .output()
            .context("cannot start cargo")?;
        if !output.status.success() {
            bail!("the build or its lints failed ({})", output.status);
        }
        targets.extend(test_targets(&String::from_utf8_lossy(&output.stdout))?);
    }
    if targets.is_empty() {
        bail!("the build produced no test binaries");
    }
    Ok(targets)
}

/// The test executables among cargo's JSON messages, one per target.
fn test_targets(messages: &str) -> anyhow::Result<Vec<TestTarget>> {
    let mut targets = BTreeSet::new();
    for line in messages.lines().filter(|l| l.starts_with('{')) {
        let message: serde_json::Value =
            serde_json::from_str(line).with_context(|| format!("cargo printed {line:?}"))?;
        let is_test_binary = message["reason"] == "compiler-artifact"
            && message["profile"]["test"] == true
            && message["executable"].is_string();
        if !is_test_binary {
            continue;
        }
        let package = package_name(message["package_id"].as_str().unwrap_or_default());
        let kind = message["target"]["kind"][0]
            .as_str()
            .unwrap_or_default()
            .to_owned();
        let kind = if kind.ends_with("lib") {
            "lib".into()
        } else {
            kind
        };
        let name = message["target"]["name"]
            .as_str()
            .unwrap_or_default()
            .to_owned();
        let executable = PathBuf::from(message["executable"].as_str().unwrap_or_default());
        let manifest = PathBuf::from(message["manifest_path"].as_str().unwrap_or_default());
        let package_dir = manifest
            .parent()
            .map(Path::to_path_buf)
            .with_context(|| format!("no package directory for {}", executable.display()))?;
        targets.insert(TestTarget {
            package,
            kind,
            name,
            executable,
            package_dir,
        });
    }
    Ok(targets.into_iter().collect())
}

/// The package name in a cargo package id: `path+file:///…/core#delta-core@0.1.0` or the older
/// `delta-core 0.1.0 (path+file:///…)`.
fn package_name(id: &str) -> String {
    if let Some((_, rest)) = id.rsplit_once('#') {
        let name = rest.split('@').next().unwrap_or(rest);
        // `…/xtask#0.1.0`: the name is the last path segment when the fragment is only a version.
        if name.chars().next().is_some_and(|c| c.is_ascii_digit()) {
            let path = id.split('#').next().unwrap_or(id);
            return path.rsplit('/').next().unwrap_or(path).to_owned();
        }
        return name.to_owned();
    }
    id.split_whitespace().next().unwrap_or(id).to_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn package_names_come_out_of_both_id_forms() {
        assert_eq!(
            package_name("path+file:///work/main/core#delta-core@0.1.0"),
            "delta-core"
        );
        assert_eq!(package_name("path+file:///work/main/xtask#0.1.0"), "xtask");
        assert_eq!(
            package_name("delta-core 0.1.0 (path+file:///work/main/core)"),
            "delta-core"
        );
    }

    #[test]
    fn test_binaries_are_found_among_cargo_messages() {
        let messages = concat!(
            r#"{"reason":"compiler-artifact","package_id":"path+file:///w/core#delta-core@0.1.0","manifest_path":"/w/core/Cargo.toml","target":{"kind":["lib"],"name":"delta_core"},"profile":{"test":true},"executable":"/t/a"}"#,
            "\n",
            r#"{"reason":"compiler-artifact","package_id":"path+file:///w/core#delta-core@0.1.0","manifest_path":"/w/core/Cargo.toml","target":{"kind":["lib"],"name":"delta_core"},"profile":{"test":false},"executable":null}"#,
            "\n",
            r#"{"reason":"compiler-artifact","package_id":"path+file:///w/server#delta-server@0.1.0","manifest_path":"/w/server/Cargo.toml","target":{"kind":["test"],"name":"e2e"},"profile":{"test":true},"executable":"/t/b"}"#,
            "\n",
            r#"{"reason":"build-finished","success":true}"#,
        );
        let targets = test_targets(messages).expect("parse");
        assert_eq!(targets.len(), 2);
        assert_eq!(targets[0].label(), "test delta-core (unit)");
        assert_eq!(targets[1].label(), "test delta-server test e2e");
        assert_eq!(targets[1].package_dir, Path::new("/w/server"));
        assert_eq!(targets[1].executable, Path::new("/t/b"));
    }
}

//! Installing what the build and the tests need on a fresh Debian machine, only when it is missing.

use std::process::Command;

use anyhow::bail;

use crate::cmd;

/// Debian packages the tests need: Mesa's CPU Vulkan (lavapipe) for offscreen wgpu rendering,
/// Chromium with its matching ChromeDriver for the browser test, Python with `venv` for the
/// Python example client's test (`tests/python_client.rs`), and the AVR toolchain and simavr for
/// the firmware and the hardware-in-the-loop harness ([`AVR_PACKAGES`]).
const PACKAGES: &[&str] = &[
    "mesa-vulkan-drivers",
    "libvulkan1",
    "chromium",
    "chromium-driver",
    "python3",
    "python3-venv",
    "gcc-avr",
    "avr-libc",
    "binutils-avr",
    "simavr",
    "libsimavr-dev",
    "libelf-dev",
];

/// What `cargo xtask firmware` and `cargo xtask hil` need: avr-gcc and avr-libc, the binutils
/// (avr-objcopy, avr-size), and simavr with its headers and libelf for the harness's shim.
const AVR_PACKAGES: &[&str] = &[
    "gcc-avr",
    "avr-libc",
    "binutils-avr",
    "simavr",
    "libsimavr-dev",
    "libelf-dev",
];

/// What rendering the golden images needs: Mesa's CPU Vulkan (lavapipe).
const RENDER_PACKAGES: &[&str] = &["mesa-vulkan-drivers", "libvulkan1"];

/// What an `ensure_*` step found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Found {
    /// It was there already.
    Present,
    /// It was missing and is now installed.
    Installed,
}

/// The Debian packages the tests need.
pub fn ensure_test_packages() -> anyhow::Result<Found> {
    ensure_packages(PACKAGES)
}

/// Mesa's CPU Vulkan, for `cargo xtask snapshots`.
pub fn ensure_render_packages() -> anyhow::Result<Found> {
    ensure_packages(RENDER_PACKAGES)
}

/// The AVR toolchain and simavr.
pub fn ensure_avr_packages() -> anyhow::Result<Found> {
    ensure_packages(AVR_PACKAGES)
}

/// `rustup target add wasm32-unknown-unknown` unless it is installed.
pub fn ensure_wasm_target() -> anyhow::Result<Found> {
    let installed = cmd::output(Command::new("rustup").args(["target", "list", "--installed"]));
    match installed {
        Some(list) if list.lines().any(|l| l.trim() == "wasm32-unknown-unknown") => {
            Ok(Found::Present)
        }
        Some(_) => {
            cmd::run(Command::new("rustup").args(["target", "add", "wasm32-unknown-unknown"]))?;
            Ok(Found::Installed)
        }
        None => {
            bail!("rustup is needed to add the wasm32-unknown-unknown target (https://rustup.rs)")
        }
    }
}

fn is_installed(package: &str) -> bool {
    cmd::output(Command::new("dpkg-query").args(["-W", "-f=${Status}", package]))
        .is_some_and(|status| status.contains("install ok installed"))
}

fn ensure_packages(packages: &[&str]) -> anyhow::Result<Found> {
    let missing: Vec<&str> = packages
        .iter()
        .copied()
        .filter(|p| !is_installed(p))
        .collect();
    if missing.is_empty() {
        return Ok(Found::Present);
    }
    if cmd::output(Command::new("apt-get").arg("--version")).is_none() {
        bail!(
            "these packages are needed but this is not a Debian-like system with apt-get: {}",
            missing.join(" ")
        );
    }
    let root = cmd::output(Command::new("id").arg("-u")).is_some_and(|id| id.trim() == "0");
    let apt = |args: &[&str]| {
        let mut command = if root {
            Command::new("apt-get")
        } else {
            let mut sudo = Command::new("sudo");
            sudo.arg("apt-get");
            sudo
        };
        command.args(args).env("DEBIAN_FRONTEND", "noninteractive");
        command
    };
    println!("xtask: installing {}", missing.join(" "));
    cmd::run(&mut apt(&["update", "-q"]))?;
    let mut install = apt(&["install", "-y", "-q", "--no-install-recommends"]);
    install.args(&missing);
    cmd::run(&mut install)?;
    Ok(Found::Installed)
}

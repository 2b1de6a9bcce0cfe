//! Builds the C that delta-hil links:
//!
//! - always, the firmware's host library: `firmware/src/control.c`, `board.c` and `delta_link.c`
//!   (exactly the files the AVR build compiles) with `csrc/host_port.c` standing in for the
//!   hardware, compiled by the system C compiler (the one Rust links with), for the tests that run
//!   the firmware's control step and protocol handling on the host;
//! - where simavr's headers and library are installed (Debian: `libsimavr-dev`), the simavr shim
//!   `csrc/shim.c`, and `cfg(simavr)` for the harness. Where they are not, no simavr code is
//!   compiled and the `delta-hil` binary only refuses to run, saying why: `cargo xtask test`
//!   installs the packages first, so the workspace builds and tests everywhere else without them.
//!
//! `DELTA_SIMAVR_INCLUDE` and `DELTA_SIMAVR_LIB` point at a simavr installed elsewhere;
//! `DELTA_HIL_NO_SIMAVR=1` builds as if there were none (to check that build).

use std::path::{Path, PathBuf};

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default());
    let firmware = manifest.join("../firmware");
    for path in ["../firmware/src", "../firmware/include", "csrc"] {
        println!("cargo::rerun-if-changed={path}");
    }
    println!("cargo::rerun-if-env-changed=DELTA_SIMAVR_INCLUDE");
    println!("cargo::rerun-if-env-changed=DELTA_SIMAVR_LIB");
    println!("cargo::rerun-if-env-changed=DELTA_HIL_NO_SIMAVR");
    println!("cargo::rustc-check-cfg=cfg(simavr)");

    let mut host = cc::Build::new();
    host.std("c11")
        .warnings(true)
        .extra_warnings(true)
        .warnings_into_errors(true)
        .flag_if_supported("-Wpedantic")
        .include(firmware.join("include"))
        .file(firmware.join("src/control.c"))
        .file(firmware.join("src/board.c"))
        .file(firmware.join("src/delta_link.c"))
        .file(manifest.join("csrc/host_port.c"));
    host.compile("delta_firmware_host");

    match find_simavr() {
        Some(simavr) => {
            cc::Build::new()
                .std("gnu11")
                .warnings(true)
                .extra_warnings(true)
                .warnings_into_errors(true)
                // simavr's own headers trip -Wextra's unused-parameter in inline helpers.
                .flag_if_supported("-Wno-unused-parameter")
                .include(&simavr.include)
                .file(manifest.join("csrc/shim.c"))
                .compile("delta_hil_shim");
            println!("cargo::rustc-link-search=native={}", simavr.lib.display());
            println!("cargo::rustc-link-lib=dylib=simavr");
            println!("cargo::rustc-cfg=simavr");
        }
        None => {
            println!(
                "cargo::warning=simavr is not installed (no simavr/sim_avr.h and libsimavr.so): \
                 delta-hil builds without its harness; cargo xtask test installs simavr"
            );
        }
    }
}

struct Simavr {
    include: PathBuf,
    lib: PathBuf,
}

fn find_simavr() -> Option<Simavr> {
    if std::env::var_os("DELTA_HIL_NO_SIMAVR").is_some_and(|v| v == "1") {
        return None;
    }
    let include = std::env::var_os("DELTA_SIMAVR_INCLUDE")
        .map(PathBuf::from)
        .into_iter()
        .chain(
            ["/usr/include/simavr", "/usr/local/include/simavr"]
                .into_iter()
                .map(PathBuf::from),
        )
        .find(|dir| dir.join("sim_avr.h").is_file())?;
    let multiarch = multiarch();
    let lib = std::env::var_os("DELTA_SIMAVR_LIB")
        .map(PathBuf::from)
        .into_iter()
        .chain(
            [
                format!("/usr/lib/{multiarch}"),
                "/usr/lib".to_owned(),
                "/usr/local/lib".to_owned(),
                "/usr/lib64".to_owned(),
            ]
            .into_iter()
            .map(PathBuf::from),
        )
        .find(|dir| has_lib(dir))?;
    Some(Simavr { include, lib })
}

fn has_lib(dir: &Path) -> bool {
    dir.join("libsimavr.so").exists()
}

/// Debian's library directory for the target: `x86_64-unknown-linux-gnu` → `x86_64-linux-gnu`.
fn multiarch() -> String {
    let target = std::env::var("TARGET").unwrap_or_default();
    let mut parts = target.split('-');
    let arch = parts.next().unwrap_or("x86_64");
    let os_abi: Vec<&str> = parts.skip(1).collect();
    format!("{arch}-{}", os_abi.join("-"))
}

//! `delta-hil`: hardware in the loop without the hardware. The board's firmware (`firmware/`,
//! built by `cargo xtask firmware`) runs in simavr's ATmega2560 at 16 MHz; its encoder, ADC, PWM
//! and direction pins are wired to the delta-core plant in lockstep ([`rig`]); its UART0 is
//! bridged to a pseudo-terminal of its own that `delta-server --driver serial:PATH` opens like
//! the real board's port.
//!
//! Where simavr is not installed (no `cfg(simavr)`, see build.rs) only the parts that need no
//! simulator are built: the firmware's C compiled for the host ([`firmware_host`]), the
//! quadrature helpers, and the binary's refusal to run.

pub mod board_map;
pub mod firmware_host;
pub mod pc;
pub mod quadrature;

#[cfg(simavr)]
pub mod avr;
#[cfg(simavr)]
pub mod bridge;
#[cfg(simavr)]
pub mod rig;
#[cfg(simavr)]
pub mod scenario;

use std::path::PathBuf;

/// Where `cargo xtask firmware` puts the ELF: `$DELTA_FIRMWARE_ELF`, else
/// `firmware/delta.elf` under `$CARGO_TARGET_DIR` or this workspace's `target/`.
pub fn default_elf() -> PathBuf {
    if let Some(path) = std::env::var_os("DELTA_FIRMWARE_ELF") {
        return path.into();
    }
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target"),
        PathBuf::from,
    );
    target.join("firmware/delta.elf")
}

/// Whether this build has the simavr harness (false: simavr was not installed at build time).
pub const HAS_SIMAVR: bool = cfg!(simavr);

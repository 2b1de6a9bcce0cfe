//! `cargo xtask firmware`: the board's firmware (`firmware/`) built with avr-gcc into
//! `target/firmware/delta.elf` and `delta.hex`, and its flash and RAM use checked against the
//! budgets (docs/FIRMWARE.md).

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, bail};

use crate::cmd;

/// Flash the firmware may use, bytes (of the ATmega2560's 256 KB: what the issue budgets).
pub const FLASH_BUDGET: u64 = 16 * 1024;
/// Static RAM (.data + .bss + .noinit) the firmware may use, bytes (of 8 KB).
pub const RAM_BUDGET: u64 = 2 * 1024;

/// The compiler flags, shared by every source file. `-Os` everywhere: the hot paths are written
/// for it (control.c inlines its per-joint bodies itself), and -O2/-O3 measured no faster.
const CFLAGS: &[&str] = &[
    "-std=c11",
    "-mmcu=atmega2560",
    "-DF_CPU=16000000UL",
    "-Os",
    "-g",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-ffunction-sections",
    "-fdata-sections",
];

/// What a build produced.
#[derive(Debug, Clone)]
pub struct Firmware {
    /// The ELF (with debug information, for simavr and avr-gdb).
    pub elf: PathBuf,
    /// The Intel HEX a lab flashes.
    pub hex: PathBuf,
    /// Flash used (.text + .data), bytes.
    pub flash: u64,
    /// Static RAM used (.data + .bss + .noinit), bytes.
    pub ram: u64,
}

/// The output directory: `firmware/` in the target directory.
pub fn out_dir(root: &Path) -> PathBuf {
    crate::target_dir(root).join("firmware")
}

/// Builds the firmware and checks its size; fails if it is over a budget.
pub fn build(root: &Path) -> anyhow::Result<Firmware> {
    for tool in ["avr-gcc", "avr-objcopy", "avr-size"] {
        if cmd::output(Command::new(tool).arg("--version")).is_none() {
            bail!(
                "{tool} is not installed; cargo xtask test installs the AVR toolchain \
                 (Debian: apt-get install gcc-avr avr-libc binutils-avr)"
            );
        }
    }
    let src = root.join("firmware/src");
    let mut sources: Vec<PathBuf> = std::fs::read_dir(&src)
        .with_context(|| format!("cannot list {}", src.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "c"))
        .collect();
    sources.sort();
    if sources.is_empty() {
        bail!("no C sources in {}", src.display());
    }
    let out = out_dir(root);
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let elf = out.join("delta.elf");
    let hex = out.join("delta.hex");
    let map = out.join("delta.map");

    let mut gcc = Command::new("avr-gcc");
    gcc.current_dir(root)
        .args(CFLAGS)
        .arg("-Ifirmware/include")
        .args(sources.iter().map(|p| p.strip_prefix(root).unwrap_or(p)))
        .arg("-Wl,--gc-sections")
        .arg(format!("-Wl,-Map={}", map.display()))
        .arg("-o")
        .arg(&elf);
    cmd::run(&mut gcc)?;
    cmd::run(
        Command::new("avr-objcopy")
            .args(["-O", "ihex", "-R", ".eeprom"])
            .arg(&elf)
            .arg(&hex),
    )?;
    let sizes = cmd::output(Command::new("avr-size").arg("-A").arg(&elf))
        .with_context(|| format!("avr-size could not read {}", elf.display()))?;
    let (flash, ram) = usage(&sizes)?;
    let firmware = Firmware {
        elf,
        hex,
        flash,
        ram,
    };
    println!("{}", firmware.table());
    if flash > FLASH_BUDGET || ram > RAM_BUDGET {
        bail!(
            "the firmware is over budget: flash {flash} B (budget {FLASH_BUDGET}), RAM {ram} B \
             (budget {RAM_BUDGET})"
        );
    }
    Ok(firmware)
}

impl Firmware {
    /// Flash and RAM against the budgets, as a table.
    pub fn table(&self) -> String {
        let pct = |n: u64, of: u64| 100.0 * n as f64 / of as f64;
        format!(
            "| firmware | used, bytes | budget, bytes | of budget |\n\
             |---|---:|---:|---:|\n\
             | flash (.text + .data) | {} | {FLASH_BUDGET} | {:.1}% |\n\
             | RAM (.data + .bss + .noinit) | {} | {RAM_BUDGET} | {:.1}% |\n\
             {} and {}",
            self.flash,
            pct(self.flash, FLASH_BUDGET),
            self.ram,
            pct(self.ram, RAM_BUDGET),
            self.elf.display(),
            self.hex.display(),
        )
    }
}

/// Flash and static RAM from `avr-size -A` (System V format: one `name size address` line per
/// section).
fn usage(sysv: &str) -> anyhow::Result<(u64, u64)> {
    let section = |name: &str| -> u64 {
        sysv.lines()
            .filter_map(|l| {
                let mut f = l.split_whitespace();
                if f.next() == Some(name) {
                    f.next().and_then(|s| s.parse::<u64>().ok())
                } else {
                    None
                }
            })
            .sum()
    };
    let (text, data, bss, noinit) = (
        section(".text"),
        section(".data"),
        section(".bss"),
        section(".noinit"),
    );
    if text == 0 {
        bail!("avr-size shows no .text:\n{sysv}");
    }
    Ok((text + data, data + bss + noinit))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flash_and_ram_come_out_of_avr_size() {
        let sysv = "target/firmware/delta.elf  :\n\
                    section                     size      addr\n\
                    .data                          2   8389120\n\
                    .text                      12396         0\n\
                    .bss                         576   8389122\n\
                    .noinit                        1   8389698\n\
                    .comment                      17         0\n\
                    Total                      15000\n";
        assert_eq!(usage(sysv).expect("parse"), (12398, 579));
        assert!(usage("nothing here").is_err());
    }
}

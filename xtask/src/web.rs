//! Building the WASM front end into `web/dist/`: cargo for wasm32, then wasm-bindgen as a library
//! (pinned to the exact wasm-bindgen version in Cargo.lock), then the static files from `web/`.

use std::path::Path;

use anyhow::{Context, bail};

use crate::cmd;

/// Which cargo profile to build the bundle with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Profile {
    /// Small: `wasm-release` (opt-level z, fat LTO, one codegen unit, stripped).
    Release,
    /// Quick to build: `dev`.
    Debug,
}

impl Profile {
    fn cargo_name(self) -> &'static str {
        match self {
            Profile::Release => "wasm-release",
            Profile::Debug => "dev",
        }
    }

    fn dir_name(self) -> &'static str {
        match self {
            Profile::Release => "wasm-release",
            Profile::Debug => "debug",
        }
    }
}

/// Builds the bundle into `root/web/dist`.
pub fn build(root: &Path, profile: Profile) -> anyhow::Result<()> {
    crate::deps::ensure_wasm_target()?;
    // `rustc --crate-type cdylib` rather than a cdylib in the manifest: native builds then link no
    // shared library they never load.
    cmd::run(cmd::cargo(root).args([
        "rustc",
        "--package",
        "delta-app",
        "--lib",
        "--crate-type",
        "cdylib",
        "--target",
        "wasm32-unknown-unknown",
        "--profile",
        profile.cargo_name(),
    ]))?;
    let wasm = crate::target_dir(root)
        .join("wasm32-unknown-unknown")
        .join(profile.dir_name())
        .join("delta_app.wasm");
    if !wasm.is_file() {
        bail!("cargo built no {}", wasm.display());
    }

    let dist = root.join("web/dist");
    if dist.exists() {
        std::fs::remove_dir_all(&dist)
            .with_context(|| format!("cannot clear {}", dist.display()))?;
    }
    std::fs::create_dir_all(&dist).with_context(|| format!("cannot create {}", dist.display()))?;
    println!(
        "xtask: wasm-bindgen {} -> {}",
        wasm.display(),
        dist.display()
    );
    wasm_bindgen_cli_support::Bindgen::new()
        .input_path(&wasm)
        .web(true)
        .context("wasm-bindgen: web target")?
        // The library's default differs from the CLI's and leaves `init()` without a default
        // module path: a blank page.
        .omit_default_module_path(false)
        .typescript(false)
        // Function names for backtraces: 1.4 MB raw, about 0.4 MB gzipped, of no use to a page
        // (a panic's message still reaches it through the panic hook).
        .remove_name_section(true)
        .remove_producers_section(true)
        .generate(&dist)
        .context("wasm-bindgen failed")?;

    copy_static_files(&root.join("web"), &dist)?;
    report_size(&dist.join("delta_app_bg.wasm"))?;
    println!("xtask: web bundle ready in {}", dist.display());
    Ok(())
}

/// What issue 13 caps the gzipped `.wasm` at, bytes (2.5 MiB).
pub const GZIP_BUDGET: u64 = 5 * 1024 * 1024 / 2;

/// Prints the `.wasm`'s size, raw and gzipped at level 9 (what `gzip -9` does, by flate2's
/// miniz_oxide; within a fraction of a percent of GNU gzip's), and warns past the budget.
fn report_size(wasm: &Path) -> anyhow::Result<()> {
    let (raw, gzipped) = sizes(wasm)?;
    let mib = |n: u64| n as f64 / (1024.0 * 1024.0);
    println!(
        "xtask: {}: {raw} bytes ({:.2} MiB) raw, {gzipped} bytes ({:.2} MiB) gzip -9",
        wasm.file_name()
            .map_or_else(Default::default, |n| n.to_string_lossy()),
        mib(raw),
        mib(gzipped)
    );
    if gzipped > GZIP_BUDGET {
        println!(
            "xtask: warning: the gzipped .wasm is over its {:.2} MiB budget",
            mib(GZIP_BUDGET)
        );
    }
    Ok(())
}

/// The `.wasm` at `wasm`: its length raw and gzipped at level 9, bytes.
pub fn sizes(wasm: &Path) -> anyhow::Result<(u64, u64)> {
    let bytes = std::fs::read(wasm).with_context(|| format!("cannot read {}", wasm.display()))?;
    Ok((bytes.len() as u64, gzip9_len(&bytes)?))
}

/// The length of `bytes` gzipped at level 9.
fn gzip9_len(bytes: &[u8]) -> anyhow::Result<u64> {
    use std::io::Write as _;
    let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    encoder.write_all(bytes).context("gzip")?;
    Ok(encoder.finish().context("gzip")?.len() as u64)
}

/// Copies the files directly in `web/` (the page and its loader) next to the generated ones.
fn copy_static_files(web: &Path, dist: &Path) -> anyhow::Result<()> {
    let entries =
        std::fs::read_dir(web).with_context(|| format!("cannot read {}", web.display()))?;
    let mut copied = 0;
    for entry in entries {
        let path = entry?.path();
        if path.is_file() {
            let name = path.file_name().context("file without a name")?;
            std::fs::copy(&path, dist.join(name))
                .with_context(|| format!("cannot copy {}", path.display()))?;
            copied += 1;
        }
    }
    if !dist.join("index.html").is_file() {
        bail!("web/index.html is missing: the bundle would have no page");
    }
    println!(
        "xtask: copied {copied} static file(s) from {}",
        web.display()
    );
    Ok(())
}

//! `cargo xtask snapshots [--update]`: the app's golden images (`app/tests/snapshots/*.png`, one
//! per named UI state), checked, or with `--update` rendered anew for a person to look at and
//! commit. Rendered on Mesa's CPU Vulkan (lavapipe), as CI renders them; installed if missing.

use std::path::Path;

use anyhow::bail;

use crate::{cmd, deps, quiet_mesa};

/// Runs the snapshot tests; `update` rewrites the golden images instead of comparing.
pub fn run(root: &Path, args: &[String]) -> anyhow::Result<()> {
    let update = match args {
        [] => false,
        [flag] if flag == "--update" => true,
        _ => bail!("usage: cargo xtask snapshots [--update]"),
    };
    deps::ensure_render_packages()?;
    let mut command = cmd::cargo(root);
    command.args([
        "test",
        "--package",
        "delta-app",
        "--test",
        "app",
        "snapshots::",
    ]);
    if update {
        command.env("UPDATE_SNAPSHOTS", "1");
    }
    quiet_mesa(root, &mut command)?;
    cmd::run(&mut command)?;
    let dir = root.join("app/tests/snapshots");
    if update {
        println!(
            "xtask: golden images rewritten in {}: look at each, then commit them",
            dir.display()
        );
    } else {
        println!("xtask: every golden image in {} matches", dir.display());
    }
    Ok(())
}

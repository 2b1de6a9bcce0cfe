//! Builds the firmware's C implementation of the link for the host and runs its test program
//! against the golden frames (`firmware/test/test_delta_link.c`). `cc` (or `$CC`) is the C compiler
//! Rust itself links with on Linux, so every machine that runs these tests has one.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn the_c_implementation_agrees_with_the_golden_frames() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = std::env::temp_dir().join(format!("delta-link-host-test-{}", std::process::id()));
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let build = Command::new(&cc)
        .args([
            "-std=c11",
            "-O1",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
            "-I",
        ])
        .arg(root.join("firmware/include"))
        .arg(root.join("firmware/src/delta_link.c"))
        .arg(root.join("firmware/test/test_delta_link.c"))
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}`: {e}"));
    assert!(
        build.status.success(),
        "C build failed:\n{}",
        String::from_utf8_lossy(&build.stderr)
    );
    let run = Command::new(&out).output().expect("run the host test");
    let _ = std::fs::remove_file(&out);
    assert!(
        run.status.success(),
        "C host test failed:\n{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
}

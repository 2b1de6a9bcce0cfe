//! The real `delta-app` binary in snapshot mode: what CI and people run.

use crate::common;

use std::path::PathBuf;
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("delta-app-cli");
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir.join(name)
}

fn delta_app() -> Command {
    Command::new(env!("CARGO_BIN_EXE_delta-app"))
}

#[test]
fn snapshot_writes_a_png_of_the_requested_size() {
    let state = scratch("home.json");
    let out = scratch("home.png");
    std::fs::write(
        &state,
        serde_json::to_string(&common::home()).expect("json"),
    )
    .expect("write state");
    std::fs::remove_file(&out).ok();

    let run = delta_app()
        .args([
            "--snapshot".as_ref(),
            out.as_os_str(),
            "--state".as_ref(),
            state.as_os_str(),
            "--size".as_ref(),
            "320x200".as_ref(),
        ])
        .output()
        .expect("run delta-app");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let png = image::open(&out).expect("a PNG");
    assert_eq!((png.width(), png.height()), (320, 200));
}

#[test]
fn a_malformed_state_is_an_error_not_a_panic() {
    let state = scratch("bad.json");
    std::fs::write(&state, r#"{"seq": 1, "joints": "three"}"#).expect("write state");
    let out = scratch("bad.png");
    std::fs::remove_file(&out).ok();

    let run = delta_app()
        .args([
            "--snapshot".as_ref(),
            out.as_os_str(),
            "--state".as_ref(),
            state.as_os_str(),
        ])
        .output()
        .expect("run delta-app");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("is not a robot state"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!out.exists());
}

#[test]
fn bad_arguments_are_refused() {
    for args in [
        &["--snapshot", "x.png"][..],
        &["--snapshot", "x.png", "--state", "/nonexistent.json"],
        &["--size", "12", "--snapshot", "x.png", "--state", "s.json"],
        &["--token", "two words"],
        &["--token", ""],
    ] {
        let run = delta_app().args(args).output().expect("run delta-app");
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{args:?}");
        assert!(
            !stderr.is_empty() && !stderr.contains("panicked"),
            "{args:?}: {stderr}"
        );
    }
}

/// A token from the environment that could not go into a header is refused before any window
/// opens (so this test needs no display).
#[test]
fn a_malformed_token_in_the_environment_is_refused() {
    let run = delta_app()
        .env("DELTA_TOKEN", "line\nbreak")
        .output()
        .expect("run delta-app");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("DELTA_TOKEN"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

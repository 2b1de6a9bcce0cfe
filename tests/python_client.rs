//! The Python example client (`examples/python/`) against the real server: its own end-to-end
//! script, `test_client.py`, claims control, jogs +2 mm and waits on the state frames for the
//! end-effector to get there, streams 1 s of state to CSV and checks it, sees its typed errors for
//! bad commands, releases, and runs the client's command line. The server runs on 127.0.0.2 with
//! `--private` and a token, so the client shows the token both ways (the WebSocket subprotocol
//! `delta-token.TOKEN`, `Authorization: Bearer TOKEN`) and is refused without it.
//!
//! Needs `python3` with `venv` (Debian: `python3` and `python3-venv`, which `cargo xtask test`
//! installs) and PyPI, or a wheel of `websockets` in `PIP_FIND_LINKS`, the first time: the
//! virtual environment is made under `target/python-venv/` and reused while
//! `examples/python/requirements.txt` stays the same. Set `DELTA_SKIP_PYTHON=1` to skip it
//! deliberately.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::common::Server;

const TOKEN: &str = "t0ken-for-the-python-client";

/// `examples/python/`.
fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/python")
}

/// `target/python-venv/`.
fn venv_dir() -> PathBuf {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    tmp.parent().unwrap_or(tmp).join("python-venv")
}

/// A finished process's status and output, for failure messages.
fn show(output: &Output) -> String {
    format!(
        "{}\n--- stdout\n{}\n--- stderr\n{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

fn run(command: &mut Command, what: &str) -> Output {
    command
        .output()
        .unwrap_or_else(|e| panic!("cannot run {what}: {e}"))
}

/// The virtual environment's Python, with `requirements.txt` installed: made once, reused after.
fn python() -> PathBuf {
    let dir = venv_dir();
    let python = dir.join("bin").join("python");
    let works = Command::new(&python)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !works {
        let found = Command::new("python3").arg("--version").output();
        assert!(
            found.as_ref().is_ok_and(|o| o.status.success()),
            "python3 is needed for the Python client's test (Debian: apt install python3 \
             python3-venv; `cargo xtask test` installs them): {found:?}"
        );
        let made = run(
            Command::new("python3")
                .args(["-m", "venv", "--clear"])
                .arg(&dir),
            "python3 -m venv",
        );
        assert!(
            made.status.success(),
            "python3 -m venv {} failed (Debian: apt install python3-venv; `cargo xtask test` \
             installs it): {}",
            dir.display(),
            show(&made)
        );
    }
    let requirements = examples().join("requirements.txt");
    let wanted = std::fs::read_to_string(&requirements).expect("read requirements.txt");
    // What was installed last, so a run with the same requirements needs no network.
    let stamp = dir.join("delta-requirements.txt");
    if std::fs::read_to_string(&stamp).ok().as_deref() != Some(wanted.as_str()) {
        // pip reads PIP_FIND_LINKS, PIP_INDEX_URL and the rest from the environment itself.
        let installed = run(
            Command::new(&python)
                .args([
                    "-m",
                    "pip",
                    "install",
                    "--quiet",
                    "--disable-pip-version-check",
                    "-r",
                ])
                .arg(&requirements),
            "pip install",
        );
        assert!(
            installed.status.success(),
            "pip install -r {} failed (PyPI unreachable? a wheel in PIP_FIND_LINKS does \
             too): {}",
            requirements.display(),
            show(&installed)
        );
        std::fs::write(&stamp, &wanted).expect("write the requirements stamp");
    }
    python
}

#[test]
fn the_python_client_claims_jogs_streams_and_releases() {
    if std::env::var_os("DELTA_SKIP_PYTHON").is_some() {
        eprintln!("DELTA_SKIP_PYTHON is set: skipping the Python client's test");
        return;
    }
    let interpreter = python();
    let server = Server::spawn(&[
        "serve",
        "--addr",
        "127.0.0.2:0",
        "--private",
        "--token",
        TOKEN,
    ]);
    assert_eq!(server.token.as_deref(), Some(TOKEN));
    let csv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("python-client-state.csv");
    let output = run(
        Command::new(interpreter)
            .arg(examples().join("test_client.py"))
            .args([
                "--url",
                server.base.as_str(),
                "--token",
                TOKEN,
                "--private",
                "--csv",
            ])
            .arg(&csv)
            // No __pycache__ in the source tree; lines as they come.
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .env("PYTHONUNBUFFERED", "1"),
        "examples/python/test_client.py",
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success() && stdout.contains("every check passed"),
        "examples/python/test_client.py failed (its CSV: {}): {}",
        csv.display(),
        show(&output)
    );
    println!("{stdout}");
}

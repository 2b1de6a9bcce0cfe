//! What the benches share: the real `delta-server` binary on a free loopback port, read back over
//! its REST API. (The e2e tests have their own, richer harness in `tests/common`; the benches need
//! only this much, and stay free of its waits and assertions.)

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

use serde_json::Value;

/// The binary the benches run.
pub const SERVER: &str = env!("CARGO_BIN_EXE_delta-server");

/// A running `delta-server serve`, killed when dropped.
pub struct Server {
    /// The process (its pid for CPU figures).
    pub child: Child,
    /// `http://127.0.0.1:PORT`.
    pub base: String,
}

impl Server {
    /// `delta-server serve --addr 127.0.0.1:0` with `args` after it; returns once it listens.
    pub fn start(args: &[&str]) -> Self {
        let mut child = Command::new(SERVER)
            .args(["serve", "--addr", "127.0.0.1:0"])
            .args(args)
            .env("RUST_LOG", "error")
            .stdout(Stdio::piped())
            .spawn()
            .expect("start delta-server");
        let mut lines = BufReader::new(child.stdout.take().expect("stdout"));
        let mut line = String::new();
        lines.read_line(&mut line).expect("address");
        let base = line
            .trim()
            .trim_start_matches("delta-server: listening on ")
            .to_owned();
        std::thread::Builder::new()
            .name("bench-stdout".into())
            .spawn(move || for _ in lines.lines() {})
            .expect("stdout drain thread");
        Self { child, base }
    }

    /// `GET path` as JSON.
    pub fn get(&self, path: &str) -> Value {
        let mut r = ureq::get(format!("{}{path}", self.base))
            .call()
            .expect("GET");
        serde_json::from_str(&r.body_mut().read_to_string().expect("body")).expect("json")
    }

    /// The WebSocket URL of `path_and_query` (e.g. `/ws?hz=1000`).
    pub fn ws(&self, path_and_query: &str) -> String {
        format!("{}{path_and_query}", self.base.replacen("http", "ws", 1))
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

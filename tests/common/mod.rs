//! The one harness of the end-to-end tests: it starts the real `delta-server` binary (a server on
//! a free loopback port, or a one-shot CLI command), talks to it over HTTP and WebSocket, and waits
//! for what the tests expect to happen (see [`wait`]: never for a fixed time). [`machine`] says
//! which tests may run side by side in this one test binary; [`board`] starts the board processes
//! (the emulator, the HIL harness) and [`side`] a server on any of them or on the simulator.

pub mod board;
pub mod machine;
pub mod raw;
pub mod side;
pub mod wait;
pub mod ws;

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

use serde_json::Value;

pub use wait::{TIMEOUT, holds_for, wait_for, wait_until};

/// The binary under test, built by Cargo for these tests.
pub const SERVER: &str = env!("CARGO_BIN_EXE_delta-server");

/// Runs `delta-server` with `args` (a one-shot command: `info`, `ik`, `report`, ...) to the end.
pub fn run(args: &[&str]) -> Output {
    run_with_stdin(args, "")
}

/// Runs `delta-server` with `args`, `input` on its standard input, to the end.
pub fn run_with_stdin(args: &[&str], input: &str) -> Output {
    let _machine = machine::share();
    let mut child = Command::new(SERVER)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn delta-server");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(input.as_bytes())
        .expect("write stdin");
    child.wait_with_output().expect("wait for delta-server")
}

/// A running server, killed when dropped.
pub struct Server {
    child: Child,
    /// `http://127.0.0.1:PORT`
    pub base: String,
    agent: ureq::Agent,
    /// The token printed at start, off local-only addresses.
    pub token: Option<String>,
    /// Held while the server runs (see [`machine`]).
    _machine: machine::Machine,
}

/// For a test that must have the machine to itself but starts its server with `Server::start()`
/// (the browser test): importing this `Server` instead makes it wait for the machine and hold it
/// while the server runs.
pub mod alone {
    /// Starts servers that hold the machine alone.
    pub struct Server;

    impl Server {
        /// Waits until no other test runs, then starts the simulator on a free port; the server
        /// holds the machine until it is dropped.
        pub fn start() -> super::Server {
            let _machine = super::machine::alone();
            super::Server::start()
        }
    }
}

impl Server {
    /// Starts the simulator on a free port.
    pub fn start() -> Self {
        Self::start_with(&[])
    }

    /// Starts with extra arguments to `serve`.
    pub fn start_with(args: &[&str]) -> Self {
        let mut all = vec!["serve", "--addr", "127.0.0.1:0"];
        all.extend_from_slice(args);
        Self::spawn(&all)
    }

    /// Starts `delta-server` with exactly these arguments (a subcommand and `--addr` included).
    pub fn spawn(args: &[&str]) -> Self {
        Self::spawn_reading(args, 0).0
    }

    /// [`spawn`](Self::spawn), also reading the `more` lines the server prints after the address
    /// (and token) lines: `--foxglove`'s address, say.
    pub fn spawn_reading(args: &[&str], more: usize) -> (Self, Vec<String>) {
        let machine = machine::share();
        let mut child = Command::new(SERVER)
            .args(args)
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start delta-server");
        let stdout = child.stdout.take().expect("stdout");
        let mut lines = BufReader::new(stdout);
        let mut line = String::new();
        lines.read_line(&mut line).expect("read the address line");
        let base = line
            .trim()
            .strip_prefix("delta-server: listening on ")
            .unwrap_or_else(|| panic!("unexpected first line: {line:?}"))
            .to_owned();
        // Off local-only addresses a second line gives the URL with the token.
        let mut token = None;
        if !base.starts_with("http://127.0.0.1:") && !base.starts_with("http://[::1]:") {
            let mut second = String::new();
            lines.read_line(&mut second).expect("read the token line");
            token = second.trim().split("?token=").nth(1).map(str::to_owned);
        }
        let extra = (0..more)
            .map(|_| {
                let mut next = String::new();
                lines.read_line(&mut next).expect("read a start-up line");
                next.trim().to_owned()
            })
            .collect();
        // Keep draining stdout so the server never blocks on a full pipe.
        std::thread::Builder::new()
            .name("server-stdout".into())
            .spawn(move || for _ in lines.lines() {})
            .expect("start the stdout drain");
        let agent = ureq::Agent::config_builder()
            .http_status_as_error(false)
            .timeout_global(Some(Duration::from_secs(10)))
            // A fresh connection per request: the server closes a connection after refusing an
            // oversized body (413), and a pooled client would reuse the closed socket.
            .max_idle_connections(0)
            .build()
            .into();
        (
            Self {
                child,
                base,
                agent,
                token,
                _machine: machine,
            },
            extra,
        )
    }

    /// The server's process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Sends a signal to the server (SIGTERM, SIGKILL, ...).
    pub fn signal(&self, signal: &str) {
        let status = Command::new("kill")
            .args([&format!("-{signal}"), &self.pid().to_string()])
            .status()
            .expect("kill");
        assert!(status.success(), "kill -{signal}");
    }

    /// Waits for the server to exit, up to `timeout`; its exit status.
    pub fn wait_exit(&mut self, timeout: Duration) -> std::process::ExitStatus {
        let child = &mut self.child;
        wait_for(timeout, "the server to exit", || match child.try_wait() {
            Ok(Some(status)) => Ok(status),
            other => Err(other),
        })
    }

    /// POST with extra headers; returns status and body parsed as JSON.
    pub fn post_with(&self, path: &str, body: &str, headers: &[(&str, &str)]) -> (u16, Value) {
        let mut request = self
            .agent
            .post(format!("{}{path}", self.base))
            .header("content-type", "application/json");
        for (k, v) in headers {
            request = request.header(*k, *v);
        }
        let mut r = request.send(body).expect("POST");
        let status = r.status().as_u16();
        let text = r.body_mut().read_to_string().expect("body");
        (
            status,
            serde_json::from_str(&text).unwrap_or(Value::String(text)),
        )
    }

    /// DELETE (no body) with extra headers; returns status and body parsed as JSON.
    pub fn delete_with(&self, path: &str, headers: &[(&str, &str)]) -> (u16, Value) {
        let mut request = self.agent.delete(format!("{}{path}", self.base));
        for (k, v) in headers {
            request = request.header(*k, *v);
        }
        let mut r = request.call().expect("DELETE");
        let status = r.status().as_u16();
        let text = r.body_mut().read_to_string().expect("body");
        (
            status,
            serde_json::from_str(&text).unwrap_or(Value::String(text)),
        )
    }

    /// GET with extra headers; returns status and body.
    pub fn get_with(&self, path: &str, headers: &[(&str, &str)]) -> (u16, String) {
        let mut request = self.agent.get(format!("{}{path}", self.base));
        for (k, v) in headers {
            request = request.header(*k, *v);
        }
        let mut r = request.call().expect("GET");
        (
            r.status().as_u16(),
            r.body_mut().read_to_string().expect("body"),
        )
    }

    /// `ws://127.0.0.1:PORT/ws`
    pub fn ws_url(&self) -> String {
        format!("{}/ws", self.base.replacen("http", "ws", 1))
    }

    /// GET a path; returns status and body.
    pub fn get(&self, path: &str) -> (u16, String) {
        let mut r = self
            .agent
            .get(format!("{}{path}", self.base))
            .call()
            .expect("GET");
        (
            r.status().as_u16(),
            r.body_mut().read_to_string().expect("body"),
        )
    }

    /// POST a raw body to a path; returns status and body parsed as JSON.
    pub fn post(&self, path: &str, body: &str) -> (u16, Value) {
        let mut r = self
            .agent
            .post(format!("{}{path}", self.base))
            .header("content-type", "application/json")
            .send(body)
            .expect("POST");
        let status = r.status().as_u16();
        let text = r.body_mut().read_to_string().expect("body");
        let json = serde_json::from_str(&text)
            .unwrap_or_else(|_| panic!("non-JSON reply {status}: {text}"));
        (status, json)
    }

    /// DELETE a path (no body); returns status and body parsed as JSON.
    pub fn delete(&self, path: &str) -> (u16, Value) {
        let mut r = self
            .agent
            .delete(format!("{}{path}", self.base))
            .call()
            .expect("DELETE");
        let status = r.status().as_u16();
        let text = r.body_mut().read_to_string().expect("body");
        let json = serde_json::from_str(&text)
            .unwrap_or_else(|_| panic!("non-JSON reply {status}: {text}"));
        (status, json)
    }

    /// The current `/api/state`.
    pub fn state(&self) -> Value {
        let (status, body) = self.get("/api/state");
        assert_eq!(status, 200, "{body}");
        serde_json::from_str(&body).expect("state JSON")
    }

    /// `/api/metrics`.
    pub fn metrics(&self) -> Value {
        let (status, body) = self.get("/api/metrics");
        assert_eq!(status, 200, "{body}");
        serde_json::from_str(&body).expect("metrics JSON")
    }

    /// The first `/api/state` for which `condition` holds; fails after [`TIMEOUT`] saying `what`
    /// did not happen.
    pub fn wait_state(&self, what: &str, condition: impl Fn(&Value) -> bool) -> Value {
        wait_for(TIMEOUT, what, || {
            let state = self.state();
            if condition(&state) {
                Ok(state)
            } else {
                Err(state)
            }
        })
    }

    /// The first state at or after loop time `t` (s since the loop started): what "`t` seconds in"
    /// means to the robot, however late a busy machine lets this test look.
    pub fn wait_loop_time(&self, t: f64) -> Value {
        self.wait_state(&format!("the loop's clock to reach {t:.3} s"), |s| {
            loop_time(s) >= t
        })
    }

    /// Waits until the end-effector is within `tolerance` of the target (after start-up, the robot
    /// rises from its end stops).
    pub fn wait_settled(&self, tolerance: f64, timeout: Duration) -> Value {
        let what = format!(
            "the setpoint to reach the target and the end-effector to settle within {tolerance} m \
             of it"
        );
        wait_for(timeout, &what, || {
            let state = self.state();
            // The setpoint first: an end-effector passing within the tolerance while the setpoint
            // still moves towards the target has not settled.
            if distance(&state["setpoint"], &state["target"]) < 1e-6
                && distance(&state["ee"], &state["target"]) < tolerance
            {
                Ok(state)
            } else {
                Err(state)
            }
        })
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A JSON `[x, y, z]` as numbers.
pub fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    assert_eq!(a.len(), 3, "{v}");
    [0, 1, 2].map(|i| a[i].as_f64().unwrap_or_else(|| panic!("not a number: {v}")))
}

/// A state's loop time, s since the control loop started.
pub fn loop_time(state: &Value) -> f64 {
    state["t"]
        .as_f64()
        .unwrap_or_else(|| panic!("no loop time: {state}"))
}

/// A state's loop cycle.
pub fn seq(state: &Value) -> u64 {
    state["seq"]
        .as_u64()
        .unwrap_or_else(|| panic!("no seq: {state}"))
}

/// What a latched driver fault says, if one is latched: `fault` is a message today, and becomes
/// `{"kind", "joint"?, "message"}` with issue 9's protocol split; both read the same here.
pub fn fault_message(state: &Value) -> Option<&str> {
    match &state["fault"] {
        Value::String(message) => Some(message.as_str()),
        Value::Object(fault) => fault.get("message").and_then(Value::as_str),
        _ => None,
    }
}

/// Euclidean distance between two JSON points.
pub fn distance(a: &Value, b: &Value) -> f64 {
    let (a, b) = (vec3(a), vec3(b));
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

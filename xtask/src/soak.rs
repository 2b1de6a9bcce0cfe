//! `cargo xtask soak [--minutes N] [--seed S] [--clients C]`: the real server under random clients
//! for N minutes (default 2): the ignored `soak::soak` test of the end-to-end binary
//! (`tests/soak.rs`, which says what it checks), run with its output shown. It reuses the e2e
//! binary and its clients, so the soak costs one test module's build, not a crate's.

use std::path::Path;
use std::process::Command;

use anyhow::{Context, bail};

use crate::cmd;

const USAGE: &str = "usage: cargo xtask soak [--minutes N] [--seed S] [--clients C]";

/// The soak's settings, as the test reads them from its environment.
#[derive(Debug, Clone, Default)]
pub struct Settings {
    minutes: Option<f64>,
    seed: Option<u64>,
    clients: Option<usize>,
}

impl Settings {
    /// `minutes` long, the rest by default.
    pub fn minutes(minutes: f64) -> Self {
        Self {
            minutes: Some(minutes),
            ..Self::default()
        }
    }

    fn parse(args: &[String]) -> anyhow::Result<Self> {
        let mut settings = Self::default();
        let mut args = args.iter();
        while let Some(flag) = args.next() {
            let value = args.next().context(USAGE)?;
            let bad = || format!("{flag} {value}: {USAGE}");
            match flag.as_str() {
                "--minutes" => settings.minutes = Some(value.parse().with_context(bad)?),
                "--seed" => settings.seed = Some(value.parse().with_context(bad)?),
                "--clients" => settings.clients = Some(value.parse().with_context(bad)?),
                _ => bail!("{USAGE}"),
            }
        }
        Ok(settings)
    }

    /// The soak test's filter, flags and environment on `command` (the e2e test binary, or
    /// `cargo test ... --` before them).
    pub fn apply(&self, command: &mut Command) {
        command.args(["--ignored", "--exact", "soak::soak", "--nocapture"]);
        if let Some(m) = self.minutes {
            command.env("DELTA_SOAK_MINUTES", m.to_string());
        }
        if let Some(s) = self.seed {
            command.env("DELTA_SOAK_SEED", s.to_string());
        }
        if let Some(c) = self.clients {
            command.env("DELTA_SOAK_CLIENTS", c.to_string());
        }
    }
}

/// Builds the e2e tests (and the server) if needed, then runs the soak.
pub fn run(root: &Path, args: &[String]) -> anyhow::Result<()> {
    let settings = Settings::parse(args)?;
    let mut command = cmd::cargo(root);
    command.args(["test", "--package", "delta-server", "--test", "e2e", "--"]);
    settings.apply(&mut command);
    cmd::run(&mut command)
}

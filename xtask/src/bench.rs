//! `cargo xtask bench`: every benchmark, each printing its own table as it runs, then one table
//! of the figures they report, each beside its goal, printed and written to `target/bench.md`.
//!
//! A benchmark reports a figure for the table with a line `@figure<TAB>what<TAB>value<TAB>goal`
//! on its stdout; the table adds the web bundle's size, measured here.

use std::io::{BufRead as _, BufReader};
use std::path::Path;
use std::process::Stdio;

use anyhow::{Context as _, bail};

use crate::{cmd, web};

/// The benchmarks, in the order they run: package and bench target.
const BENCHES: [(&str, &str); 7] = [
    ("delta-core", "kinematics"),
    ("delta-core", "sim"),
    ("delta-core", "trajectory"),
    ("delta-server", "serve"),
    ("delta-server", "link"),
    ("delta-server", "faults"),
    ("delta-app", "ui_frame"),
];

/// What the issue (or we, where it set none) asks the `.wasm` to stay under.
const WASM_GOAL: &str = "≤ 2.5 MiB gzipped (issue 13)";

/// One row of the table.
struct Figure {
    what: String,
    value: String,
    goal: String,
    from: String,
}

/// Runs every benchmark and writes the table.
pub fn run(root: &Path) -> anyhow::Result<()> {
    let mut figures = Vec::new();
    for (package, bench) in BENCHES {
        figures.extend(run_one(root, package, bench)?);
    }
    web::build(root, web::Profile::Release)?;
    let (raw, gzipped) = web::sizes(&root.join("web/dist/delta_app_bg.wasm"))?;
    let mib = |n: u64| n as f64 / (1024.0 * 1024.0);
    figures.push(Figure {
        what: "`.wasm` size (web bundle, wasm-release profile)".into(),
        value: format!(
            "{:.2} MiB raw, {:.2} MiB gzip -9 ({raw} / {gzipped} bytes)",
            mib(raw),
            mib(gzipped)
        ),
        goal: WASM_GOAL.into(),
        from: "cargo xtask web".into(),
    });
    let table = render(&figures);
    println!("\n{table}");
    let path = crate::target_dir(root).join("bench.md");
    std::fs::write(&path, &table).with_context(|| format!("cannot write {}", path.display()))?;
    println!("xtask: the table is in {}", path.display());
    Ok(())
}

/// Runs one benchmark, echoing its output, and returns the figures it reported.
fn run_one(root: &Path, package: &str, bench: &str) -> anyhow::Result<Vec<Figure>> {
    let mut command = cmd::cargo(root);
    command
        .args(["bench", "--package", package, "--bench", bench])
        .stdout(Stdio::piped());
    println!("xtask: $ cargo bench --package {package} --bench {bench}");
    let mut child = command.spawn().context("cannot start cargo bench")?;
    let stdout = child.stdout.take().context("no stdout from cargo bench")?;
    let mut figures = Vec::new();
    for line in BufReader::new(stdout).lines() {
        let line = line.context("reading the bench's output")?;
        match parse(&line) {
            Some((what, value, goal)) => figures.push(Figure {
                what: what.into(),
                value: value.into(),
                goal: goal.into(),
                from: format!("{package} --bench {bench}"),
            }),
            None => println!("{line}"),
        }
    }
    let status = child.wait().context("waiting for cargo bench")?;
    if !status.success() {
        bail!("`cargo bench --package {package} --bench {bench}` failed ({status})");
    }
    Ok(figures)
}

/// A figure line's three fields.
fn parse(line: &str) -> Option<(&str, &str, &str)> {
    let mut fields = line.strip_prefix("@figure\t")?.split('\t');
    let what = fields.next()?;
    let value = fields.next()?;
    let goal = fields.next()?;
    fields.next().is_none().then_some((what, value, goal))
}

/// The table as Markdown, with the machine it ran on.
fn render(figures: &[Figure]) -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find_map(|l| l.strip_prefix("model name"))
                .map(|m| m.trim_start_matches([' ', '\t', ':']).to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, usize::from);
    let mut out = format!(
        "# delta-teleop benchmarks\n\n`cargo xtask bench` on {cores} cores ({cpu}).\n\n\
         | figure | measured | goal | bench |\n|---|---|---|---|\n"
    );
    for f in figures {
        out.push_str(&format!(
            "| {} | {} | {} | `{}` |\n",
            f.what, f.value, f.goal, f.from
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_line_has_three_fields_and_nothing_else_is_one() {
        assert_eq!(
            parse("@figure\tIK\t120 ns\t< 1 µs"),
            Some(("IK", "120 ns", "< 1 µs"))
        );
        assert_eq!(parse("| IK | 120 |"), None);
        assert_eq!(parse("@figure\tIK\t120 ns"), None);
        assert_eq!(parse("@figure\ta\tb\tc\td"), None);
    }
}

//! A table of the steps a task ran and how long each took, printed at the end whether the task
//! passed or not: where a cold CI run spends its time is the first thing to know when it is slow.

use std::time::{Duration, Instant};

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Passed,
    Failed,
    /// Nothing to do (already installed, already built).
    Skipped,
}

impl Outcome {
    fn label(self) -> &'static str {
        match self {
            Outcome::Passed => "ok",
            Outcome::Failed => "FAILED",
            Outcome::Skipped => "skipped",
        }
    }
}

/// The steps run so far, in order.
#[derive(Debug)]
pub struct Steps {
    started: Instant,
    rows: Vec<(String, Duration, Outcome)>,
}

impl Default for Steps {
    fn default() -> Self {
        Self {
            started: Instant::now(),
            rows: Vec::new(),
        }
    }
}

impl Steps {
    /// Runs `step`, timing it; its error is returned after the row is recorded.
    pub fn run<T>(
        &mut self,
        name: impl Into<String>,
        step: impl FnOnce() -> anyhow::Result<T>,
    ) -> anyhow::Result<T> {
        let name = name.into();
        let start = Instant::now();
        let result = step();
        let outcome = if result.is_ok() {
            Outcome::Passed
        } else {
            Outcome::Failed
        };
        self.rows.push((name, start.elapsed(), outcome));
        result
    }

    /// Marks the last step as skipped (it ran, but only found that nothing was needed).
    pub fn mark_last_skipped(&mut self) {
        if let Some(row) = self.rows.last_mut() {
            row.2 = Outcome::Skipped;
        }
    }

    /// The table, as Markdown: one row per step and the total.
    pub fn table(&self) -> String {
        let width = self
            .rows
            .iter()
            .map(|(name, ..)| name.chars().count())
            .max()
            .unwrap_or(4)
            .max(4);
        let mut out = format!("| {:<width$} | {:>9} | result  |\n", "step", "seconds");
        out.push_str(&format!(
            "|{:-<w$}|{:->11}|---------|\n",
            "",
            "",
            w = width + 2
        ));
        for (name, took, outcome) in &self.rows {
            out.push_str(&format!(
                "| {name:<width$} | {:>9.1} | {:<7} |\n",
                took.as_secs_f64(),
                outcome.label()
            ));
        }
        out.push_str(&format!(
            "| {:<width$} | {:>9.1} |         |\n",
            "total",
            self.started.elapsed().as_secs_f64()
        ));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_lists_every_step_with_its_outcome_and_a_total() {
        let mut steps = Steps::default();
        steps.run("fmt", || Ok(())).expect("passes");
        assert!(steps.run::<()>("clippy", || anyhow::bail!("lint")).is_err());
        steps.run("apt packages", || Ok(())).expect("passes");
        steps.mark_last_skipped();
        let table = steps.table();
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(lines.len(), 2 + 3 + 1, "{table}");
        assert!(lines[2].starts_with("| fmt ") && lines[2].contains("| ok "));
        assert!(lines[3].contains("clippy") && lines[3].contains("FAILED"));
        assert!(lines[4].contains("apt packages") && lines[4].contains("skipped"));
        assert!(lines[5].starts_with("| total"));
    }
}

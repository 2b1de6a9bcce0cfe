//! `GET /api/metrics` (JSON) and `GET /metrics` (Prometheus text): the loop's timing summary, the
//! clients and the recording, read from what the loop and the registry publish.

use axum::Json;
use axum::extract::State as AppState;
use axum::http::header::CONTENT_TYPE;
use axum::response::IntoResponse;

use crate::control_loop::stats::Quantiles;
use crate::shared::Shared;

/// `GET /api/metrics`: the loop's timing and the clients, as JSON.
pub async fn json(AppState(shared): AppState<Shared>) -> Json<serde_json::Value> {
    let clients = shared.clients.list();
    let dropped: u64 = clients.iter().map(|c| c.dropped).sum();
    Json(serde_json::json!({
        "loop": shared.source.stats(),
        "clients": {
            "connected": clients.len(),
            "operator": shared.clients.operator(),
            "dropped_frames": dropped,
            "list": clients,
        },
        "recording": shared.recorder.as_ref().and_then(|r| r.active()),
        // The serial link's counters, rates and round trip; `null` on the simulator.
        "link": shared.link.as_ref().and_then(|l| l.lock().ok().map(|m| *m)),
    }))
}

/// `GET /metrics`: the same in the Prometheus text format.
pub async fn prometheus(AppState(shared): AppState<Shared>) -> impl IntoResponse {
    use std::fmt::Write;
    let mut out = String::new();
    let mut gauge = |name: &str, help: &str, kind: &str, lines: &[(String, f64)]| {
        let _ = writeln!(out, "# HELP {name} {help}\n# TYPE {name} {kind}");
        for (labels, value) in lines {
            let _ = writeln!(out, "{name}{labels} {value}");
        }
    };
    if let Some(s) = shared.source.stats() {
        let quantiles = |q: &Quantiles| {
            [
                ("0.5", q.p50_us),
                ("0.99", q.p99_us),
                ("0.999", q.p999_us),
                ("1", q.max_us),
            ]
            .map(|(k, v)| (format!("{{quantile=\"{k}\"}}"), v / 1e6))
            .to_vec()
        };
        gauge(
            "delta_loop_period_seconds",
            "Time between control cycle starts.",
            "summary",
            &quantiles(&s.period),
        );
        gauge(
            "delta_loop_compute_seconds",
            "Time each control cycle's work took.",
            "summary",
            &quantiles(&s.compute),
        );
        gauge(
            "delta_loop_overruns_total",
            "Control cycles skipped after a deadline overrun.",
            "counter",
            &[(String::new(), s.overruns as f64)],
        );
        gauge(
            "delta_loop_cycles_total",
            "Control cycles run.",
            "counter",
            &[(String::new(), s.cycles as f64)],
        );
    }
    let clients = shared.clients.list();
    gauge(
        "delta_clients_connected",
        "WebSocket clients connected.",
        "gauge",
        &[(String::new(), clients.len() as f64)],
    );
    let dropped: Vec<(String, f64)> = clients
        .iter()
        .map(|c| (format!("{{client=\"{}\"}}", c.id), c.dropped as f64))
        .collect();
    gauge(
        "delta_client_dropped_frames_total",
        "State frames dropped for a slow client.",
        "counter",
        &dropped,
    );
    ([(CONTENT_TYPE, "text/plain; version=0.0.4")], out)
}

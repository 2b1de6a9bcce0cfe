//! `GET /`: the WASM front end from `web/dist/`, or, when it has not been built, a page that says
//! how to build it.

use std::path::{Path, PathBuf};

use axum::Router;
use axum::http::StatusCode;
use axum::response::Html;
use axum::routing::get;
use tower_http::services::ServeDir;

/// Where the bundle is: `--web-dir`, else `web/dist` under the working directory, else the checkout
/// this binary was built from.
pub fn locate(explicit: Option<&Path>) -> PathBuf {
    if let Some(dir) = explicit {
        return dir.to_owned();
    }
    let local = PathBuf::from("web/dist");
    if local.join("index.html").is_file() {
        return local;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../web/dist")
}

const MISSING: &str = r#"<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>delta-teleop: web bundle not built</title></head>
<body style="font-family: sans-serif; max-width: 40em; margin: 3em auto">
<h1>delta-teleop</h1>
<p>The server is running, but the web front end has not been built.</p>
<p>Build it with <code>cargo xtask web</code> (or start everything with <code>cargo xtask run</code>),
then reload this page.</p>
<p>The API works meanwhile: <a href="/api/state">/api/state</a>.</p>
</body></html>"#;

/// Routes for the front end, served from `dir`.
pub fn routes<S: Clone + Send + Sync + 'static>(dir: &Path) -> Router<S> {
    if dir.join("index.html").is_file() {
        tracing::info!("serving the web front end from {}", dir.display());
        Router::new().fallback_service(ServeDir::new(dir))
    } else {
        tracing::warn!(
            "no web bundle at {}: run `cargo xtask web`; serving a placeholder page",
            dir.display()
        );
        Router::new()
            .route("/", get(|| async { Html(MISSING) }))
            .fallback(|| async { (StatusCode::NOT_FOUND, "not found") })
    }
}

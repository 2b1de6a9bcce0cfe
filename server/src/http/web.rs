//! `GET /`: the WASM front end from `web/dist/`, or, when it has not been built, a page that says
//! how to build it.

use std::path::{Path, PathBuf};

use axum::Router;
use axum::http::StatusCode;
use axum::response::{Html, IntoResponse, Response};
use tower::ServiceExt;
use tower_http::services::{ServeDir, ServeFile};

use crate::serve::Shared;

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

/// The page at `/`.
pub async fn index(shared: &Shared, request: axum::extract::Request) -> Response {
    let page = shared.web_dir.join("index.html");
    if !page.is_file() {
        return Html(MISSING).into_response();
    }
    match ServeFile::new(page).oneshot(request).await {
        Ok(response) => response.into_response(),
        Err(e) => (
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("cannot serve the page: {e}"),
        )
            .into_response(),
    }
}

/// Routes for the rest of the front end's files, served from `dir`.
pub fn routes<S: Clone + Send + Sync + 'static>(dir: &Path) -> Router<S> {
    if dir.join("index.html").is_file() {
        tracing::info!("serving the web front end from {}", dir.display());
        Router::new().fallback_service(ServeDir::new(dir))
    } else {
        tracing::warn!(
            "no web bundle at {}: run `cargo xtask web`; serving a placeholder page",
            dir.display()
        );
        Router::new().fallback(|| async { (StatusCode::NOT_FOUND, "not found") })
    }
}

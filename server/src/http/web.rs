//! `GET /`: the WASM front end from `web/dist/`, or, when it has not been built, a page that says
//! how to build it. These are the server's only public routes: a private server serves its page
//! and bundle to anyone (the page is how a person arrives with `/?token=`), and nothing else.

use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

use axum::Router;
use axum::extract::{Query, Request, State as AppState};
use axum::http::header::SET_COOKIE;
use axum::http::{HeaderValue, StatusCode};
use axum::response::{Html, IntoResponse, Redirect, Response};
use serde::Deserialize;
use tower::ServiceExt;
use tower_http::services::{ServeDir, ServeFile};

use crate::auth::COOKIE_NAME;
use crate::shared::Shared;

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

/// `/?token=...` for browsers.
#[derive(Deserialize)]
pub struct TokenQuery {
    token: Option<String>,
}

impl std::fmt::Debug for TokenQuery {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never the token itself.
        f.debug_struct("TokenQuery")
            .field("token", &self.token.as_ref().map(|_| "<redacted>"))
            .finish()
    }
}

/// `GET /`: the page; with `?token=`, keep the token in a cookie and go to the page without it in
/// the URL.
pub async fn landing(
    AppState(shared): AppState<Shared>,
    Query(q): Query<TokenQuery>,
    request: Request,
) -> Response {
    match q.token {
        Some(token) => {
            let cookie = format!("{COOKIE_NAME}={token}; Path=/; HttpOnly; SameSite=Strict");
            let mut response = Redirect::to("/").into_response();
            if let Ok(value) = HeaderValue::from_str(&cookie) {
                response.headers_mut().insert(SET_COOKIE, value);
            }
            response
        }
        None => index(&shared, request).await,
    }
}

/// The page at `/`.
async fn index(shared: &Shared, request: Request) -> Response {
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

/// The file under `root` (a canonical path) that a request for `path` names, resolved the way
/// `ServeDir` resolves it (percent-decoded; `..`, absolute and drive components refused), and then
/// with every symlink followed: `None` unless it exists and lies inside `root`. `ServeDir` itself
/// follows a symlink wherever it points, so without this a link in `web/dist` would serve any
/// file the server can read.
async fn inside(root: &Path, path: &str) -> Option<PathBuf> {
    let decoded = percent_encoding::percent_decode_str(path.trim_start_matches('/'))
        .decode_utf8()
        .ok()?;
    let mut file = root.to_path_buf();
    for component in Path::new(&*decoded).components() {
        match component {
            Component::Normal(part) => file.push(part),
            Component::CurDir => {}
            Component::ParentDir | Component::RootDir | Component::Prefix(_) => return None,
        }
    }
    let real = tokio::fs::canonicalize(&file).await.ok()?;
    if !real.starts_with(root) {
        return None;
    }
    if real.is_dir() {
        // ServeDir answers a directory with its index.html: that must lie inside too.
        let index = tokio::fs::canonicalize(real.join("index.html"))
            .await
            .ok()?;
        index.starts_with(root).then_some(real)
    } else {
        Some(real)
    }
}

/// Routes for the rest of the front end's files, served from `dir`: only files that really lie
/// inside it, symlinks followed; anything else is 404.
pub fn routes<S: Clone + Send + Sync + 'static>(dir: &Path) -> Router<S> {
    if dir.join("index.html").is_file() {
        tracing::info!("serving the web front end from {}", dir.display());
        let root = match std::fs::canonicalize(dir) {
            Ok(root) => Arc::new(root),
            Err(e) => {
                tracing::warn!("cannot resolve {}: {e}; serving no files", dir.display());
                return Router::new().fallback(|| async { (StatusCode::NOT_FOUND, "not found") });
            }
        };
        let files = ServeDir::new(root.as_path());
        Router::new().fallback(move |request: Request| {
            let (root, files) = (root.clone(), files.clone());
            async move {
                if inside(&root, request.uri().path()).await.is_none() {
                    return (StatusCode::NOT_FOUND, "not found").into_response();
                }
                match files.oneshot(request).await {
                    Ok(response) => response.into_response(),
                    Err(e) => (
                        StatusCode::INTERNAL_SERVER_ERROR,
                        format!("cannot serve the file: {e}"),
                    )
                        .into_response(),
                }
            }
        })
    } else {
        tracing::warn!(
            "no web bundle at {}: run `cargo xtask web`; serving a placeholder page",
            dir.display()
        );
        Router::new().fallback(|| async { (StatusCode::NOT_FOUND, "not found") })
    }
}

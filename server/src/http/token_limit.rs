//! Failed token checks, limited per peer ([`crate::lockout`]). [`count_failures`] sits on every
//! guarded route (the API, the metrics and the WebSocket upgrade: where a token is read) and counts
//! a request that shows a wrong one; [`refuse_locked`] sits on every route, the page and its bundle
//! included, and answers 429 with `Retry-After` to a locked-out peer, right token or not. The page
//! and bundle do not count failures: they read no token, and a browser holding a stale cookie
//! from the server's last run would otherwise lock itself out loading the page.

use std::net::SocketAddr;
use std::time::Instant;

use axum::extract::{ConnectInfo, Request, State};
use axum::http::header::RETRY_AFTER;
use axum::http::{HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::auth::TokenCheck;
use crate::error::ApiError;
use crate::shared::Shared;

fn peer(request: &Request) -> Option<std::net::IpAddr> {
    request
        .extensions()
        .get::<ConnectInfo<SocketAddr>>()
        .map(|ConnectInfo(addr)| addr.ip())
}

/// 429 for a locked-out peer.
fn too_many(wait: std::time::Duration) -> Response {
    let seconds = wait.as_secs() + u64::from(wait.subsec_nanos() > 0);
    let mut response = ApiError::new(
        StatusCode::TOO_MANY_REQUESTS,
        format!("too many wrong tokens from this address; try again in {seconds} s"),
    )
    .into_response();
    if let Ok(value) = HeaderValue::from_str(&seconds.to_string()) {
        response.headers_mut().insert(RETRY_AFTER, value);
    }
    response
}

/// Every route: a locked-out peer gets 429.
pub async fn refuse_locked(State(shared): State<Shared>, request: Request, next: Next) -> Response {
    if let Some(ip) = peer(&request)
        && let Some(wait) = shared.lockout.locked(ip, Instant::now())
    {
        return too_many(wait);
    }
    next.run(request).await
}

/// The guarded routes: a wrong token counts against the peer (and is answered as the route
/// answers it, 401 where the token matters); the requests after the one that starts a lock-out get
/// 429 from [`refuse_locked`].
pub async fn count_failures(
    State(shared): State<Shared>,
    request: Request,
    next: Next,
) -> Response {
    if shared.access.check(request.headers()) == TokenCheck::Wrong
        && let Some(ip) = peer(&request)
        && let Some(wait) = shared.lockout.failed(ip, Instant::now())
    {
        tracing::warn!("{ip}: too many wrong tokens, locked out for {wait:?}");
    }
    next.run(request).await
}

//! The gate of a private server. The router puts every route but the page and its bundle behind
//! it, so a route added later is private by default; the handlers behind it do not check viewing
//! rights themselves. (Commanding needs the token on any server with one, private or not: that is
//! checked on the one command path.)

use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::{Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::auth::Access;
use crate::error::ApiError;

/// A request that may change something (any method but GET, HEAD and OPTIONS) from a page of
/// another origin is refused with 403, token or not: a browser sends a cookie (and, on a
/// local-only server, needs none) with a cross-site form post, so without this any web page could
/// jog the robot. Scripts send no `Origin` and pass.
pub async fn command_origin(
    State(access): State<Arc<Access>>,
    request: Request,
    next: Next,
) -> Response {
    let safe = [Method::GET, Method::HEAD, Method::OPTIONS];
    if !safe.contains(request.method()) && !access.origin_allowed(request.headers()) {
        return ApiError::new(
            StatusCode::FORBIDDEN,
            "this page's origin may not command the robot; see --allow-origin",
        )
        .into_response();
    }
    next.run(request).await
}

/// A request that may change something, without the token on a server that has one, is refused
/// with 401 before its body is read: every command route, whatever it parses.
pub async fn command_token(
    State(access): State<Arc<Access>>,
    request: Request,
    next: Next,
) -> Response {
    let safe = [Method::GET, Method::HEAD, Method::OPTIONS];
    if !safe.contains(request.method()) && !access.authorised(request.headers()) {
        return ApiError::unauthorised("to command the robot").into_response();
    }
    next.run(request).await
}

/// With `--private`, 401 for a request without the token; otherwise on to the route.
pub async fn private(State(access): State<Arc<Access>>, request: Request, next: Next) -> Response {
    if access.viewing_needs_token() && !access.authorised(request.headers()) {
        return ApiError::unauthorised("on this private server").into_response();
    }
    next.run(request).await
}

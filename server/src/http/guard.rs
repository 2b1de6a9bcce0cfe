//! The gate of a private server. The router puts every route but the page and its bundle behind
//! it, so a route added later is private by default; the handlers behind it do not check viewing
//! rights themselves. (Commanding needs the token on any server with one, private or not: that is
//! checked on the one command path.)

use std::sync::Arc;

use axum::extract::{Request, State};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::auth::Access;
use crate::error::ApiError;

/// With `--private`, 401 for a request without the token; otherwise on to the route.
pub async fn private(State(access): State<Arc<Access>>, request: Request, next: Next) -> Response {
    if access.viewing_needs_token() && !access.authorised(request.headers()) {
        return ApiError::unauthorised("on this private server").into_response();
    }
    next.run(request).await
}

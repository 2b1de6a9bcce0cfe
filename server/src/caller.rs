//! Who is calling over HTTP, as an axum extractor: the peer address, the lease it presented
//! (`X-Delta-Lease`), and whether it showed the token.

use std::net::SocketAddr;

use axum::extract::{ConnectInfo, FromRequestParts};
use axum::http::StatusCode;
use axum::http::request::Parts;

use crate::clients::{Lease, Who};
use crate::error::ApiError;
use crate::shared::Shared;

/// The header an HTTP operator sends its lease in.
pub const LEASE_HEADER: &str = "x-delta-lease";

/// Who is calling, and whether they showed the token.
#[derive(Debug)]
pub struct Caller {
    pub who: Who,
    pub authorised: bool,
}

impl FromRequestParts<Shared> for Caller {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &Shared) -> Result<Self, ApiError> {
        let ConnectInfo(addr) = ConnectInfo::<SocketAddr>::from_request_parts(parts, state)
            .await
            .map_err(|_| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "no peer address"))?;
        let lease = parts
            .headers
            .get(LEASE_HEADER)
            .and_then(|v| v.to_str().ok())
            .map(Lease::new);
        let authorised = state.access.authorised(&parts.headers);
        Ok(Caller {
            who: Who::Http { addr, lease },
            authorised,
        })
    }
}

impl Caller {
    /// The checks every command passes first: the token, then the operator and the rate limit.
    pub fn may_command(&self, shared: &Shared) -> Result<(), ApiError> {
        crate::commands::authorised(self.authorised)?;
        Ok(shared.clients.permit(&self.who, false)?)
    }
}

//! The one refusal every route and the WebSocket answer with: a status and a message, sent as
//! `{"error": message}` (or, on a WebSocket, as an error frame carrying the message). Each kind of
//! failure below the routes maps to its status here, once.

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use delta_core::supervisor::CommandError;
use serde_json::json;

use crate::clients::Refusal;
use crate::control_loop::SubmitError;
use crate::replay::ReplayError;

/// A refusal: a status and a message, sent as `{"error": message}`.
#[derive(Debug)]
pub struct ApiError {
    status: StatusCode,
    message: String,
}

impl ApiError {
    pub fn new(status: StatusCode, message: impl Into<String>) -> Self {
        Self {
            status,
            message: message.into(),
        }
    }

    /// 401: the request did not carry the server's token.
    pub fn unauthorised(what: &str) -> Self {
        Self::new(
            StatusCode::UNAUTHORIZED,
            format!("a token is required {what}"),
        )
    }

    /// The status.
    pub fn status(&self) -> StatusCode {
        self.status
    }

    /// The message.
    pub fn message(&self) -> &str {
        &self.message
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.status, Json(json!({ "error": self.message }))).into_response()
    }
}

impl From<CommandError> for ApiError {
    fn from(e: CommandError) -> Self {
        let status = match e {
            CommandError::EstopLatched
            | CommandError::Faulted { .. }
            | CommandError::FaultPresent { .. }
            | CommandError::Unsupported(_)
            | CommandError::StartingUp { .. }
            | CommandError::WrongMode { .. } => StatusCode::CONFLICT,
            _ => StatusCode::UNPROCESSABLE_ENTITY,
        };
        Self::new(status, e.to_string())
    }
}

impl From<SubmitError> for ApiError {
    fn from(e: SubmitError) -> Self {
        match e {
            SubmitError::Refused(e) => e.into(),
            SubmitError::Busy | SubmitError::Stopped => {
                Self::new(StatusCode::SERVICE_UNAVAILABLE, e.to_string())
            }
        }
    }
}

impl From<Refusal> for ApiError {
    fn from(e: Refusal) -> Self {
        let status = match e {
            Refusal::RateLimited { .. } => StatusCode::TOO_MANY_REQUESTS,
            _ => StatusCode::FORBIDDEN,
        };
        Self::new(status, e.to_string())
    }
}

impl From<ReplayError> for ApiError {
    fn from(e: ReplayError) -> Self {
        let status = match e {
            ReplayError::Invalid(_) => StatusCode::UNPROCESSABLE_ENTITY,
            _ => StatusCode::SERVICE_UNAVAILABLE,
        };
        Self::new(status, e.to_string())
    }
}

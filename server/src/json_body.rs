//! A JSON body extractor whose refusals say what was wrong, with the status a client can act on:
//! 400 for text that is not JSON, 422 for JSON of the wrong shape, 413 for a body over the limit.
//! Unlike axum's `Json` it does not insist on a `Content-Type`, so `curl -d` works.

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::StatusCode;
use serde::de::DeserializeOwned;

use crate::error::ApiError;

/// A request body parsed as JSON into `T`.
pub struct JsonBody<T>(pub T);

impl<S, T> FromRequest<S> for JsonBody<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        let bytes = Bytes::from_request(req, state)
            .await
            .map_err(|rejection| ApiError::new(rejection.status(), rejection.body_text()))?;
        parse(&bytes).map(JsonBody)
    }
}

/// Parses a body that may be left out: an empty (or all-whitespace) body is `T::default()`.
pub fn parse_or_default<T: DeserializeOwned + Default>(bytes: &[u8]) -> Result<T, ApiError> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        Ok(T::default())
    } else {
        parse(bytes)
    }
}

/// Parses a body, classifying the failure.
pub fn parse<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(ApiError::new(
            StatusCode::BAD_REQUEST,
            "expected a JSON body",
        ));
    }
    serde_json::from_slice(bytes).map_err(|e| match e.classify() {
        serde_json::error::Category::Data => ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!("invalid request: {e}"),
        ),
        _ => ApiError::new(StatusCode::BAD_REQUEST, format!("malformed JSON: {e}")),
    })
}

#[cfg(test)]
mod tests {
    use delta_core::protocol::ClientMessage;
    use delta_fuzz::command::{Refused, parse as fuzzed_parse};

    use super::*;

    /// The fuzz targets parse with a copy of [`parse`] (delta-fuzz has no axum): over every
    /// WebSocket message of the fuzz corpus, the two agree on the outcome and the status.
    #[test]
    fn the_fuzz_targets_parse_as_the_server_does() {
        let dir =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/ws_command");
        let mut lines = 0;
        for entry in std::fs::read_dir(&dir).expect("the ws_command corpus") {
            let data = std::fs::read(entry.expect("entry").path()).expect("read");
            for line in data.split(|&b| b == b'\n') {
                let server = parse::<ClientMessage>(line).map_err(|e| e.status());
                let fuzzed = fuzzed_parse::<ClientMessage>(line).map_err(|e| match e {
                    Refused::Malformed(_) => StatusCode::BAD_REQUEST,
                    Refused::Invalid(_) => StatusCode::UNPROCESSABLE_ENTITY,
                });
                assert_eq!(server, fuzzed, "{}", String::from_utf8_lossy(line));
                lines += 1;
            }
        }
        assert!(lines > 20, "{lines} messages");
    }
}

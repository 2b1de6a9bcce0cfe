//! The REST API: state, commands, settings. Handlers only translate between HTTP and the control
//! loop's command channel; all decisions are the supervisor's.

use axum::Json;
use axum::extract::State as AppState;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use delta_core::protocol::{
    ClientMessage, ComplianceRequest, GainsRequest, Jog, JogVelocity, ModeRequest, Push, State,
    Target, TrajectoryRequest, WallRequest,
};
use delta_core::supervisor::{Command, CommandError, Outcome};
use serde::de::DeserializeOwned;
use serde_json::json;

use crate::control_loop::SubmitError;
use crate::json_body::JsonBody;
use crate::serve::Shared;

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
            | CommandError::Unsupported(_)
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

/// Validates a protocol message and runs it through the loop: the one path for REST and WebSocket.
pub async fn submit(shared: &Shared, message: &ClientMessage) -> Result<Outcome, ApiError> {
    let command = Command::try_from(message)?;
    Ok(shared.control.submit(command).await?)
}

fn reply(outcome: Outcome) -> Json<serde_json::Value> {
    Json(json!({
        "ok": true,
        "clamped": outcome.clamped,
        "target": [outcome.target.x, outcome.target.y, outcome.target.z],
    }))
}

/// `GET /api/state`.
pub async fn state(AppState(shared): AppState<Shared>) -> Json<State> {
    Json(State::clone(&shared.control.state()))
}

/// `GET /api/robot`: the full robot description.
pub async fn robot(AppState(shared): AppState<Shared>) -> Response {
    Json(&shared.hello.robot).into_response()
}

/// A request body that is one command.
pub trait IntoMessage: DeserializeOwned + Send {
    /// The command as a protocol message.
    fn into_message(self) -> ClientMessage;
}

macro_rules! into_message {
    ($($body:ty => $variant:ident),* $(,)?) => {
        $(impl IntoMessage for $body {
            fn into_message(self) -> ClientMessage {
                ClientMessage::$variant(self)
            }
        })*
    };
}

into_message! {
    Jog => Jog,
    Target => Target,
    Push => Push,
    ModeRequest => Mode,
    ComplianceRequest => Compliance,
    GainsRequest => Gains,
    WallRequest => Wall,
    TrajectoryRequest => Trajectory,
    JogVelocity => JogVelocity,
}

/// `POST /api/jog`, `/api/target`, `/api/push`, `/api/mode`, `/api/compliance`, `/api/gains`,
/// `/api/wall`, `/api/trajectory`, `/api/jog_velocity`: a JSON body that is one command.
pub async fn command<T: IntoMessage>(
    AppState(shared): AppState<Shared>,
    JsonBody(body): JsonBody<T>,
) -> Result<impl IntoResponse, ApiError> {
    submit(&shared, &body.into_message()).await.map(reply)
}

/// `GET /api/gains`: the joint PIDs' gains now.
pub async fn gains(AppState(shared): AppState<Shared>) -> Response {
    Json(shared.control.state().gains).into_response()
}

/// `POST /api/home`.
pub async fn home(AppState(shared): AppState<Shared>) -> Result<impl IntoResponse, ApiError> {
    submit(&shared, &ClientMessage::Home).await.map(reply)
}

/// `POST /api/estop`.
pub async fn estop(AppState(shared): AppState<Shared>) -> Result<impl IntoResponse, ApiError> {
    submit(&shared, &ClientMessage::Estop).await.map(reply)
}

/// `POST /api/reset`.
pub async fn reset(AppState(shared): AppState<Shared>) -> Result<impl IntoResponse, ApiError> {
    submit(&shared, &ClientMessage::Reset).await.map(reply)
}

/// Unknown `/api/...` paths.
pub async fn not_found() -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        "no such endpoint; see README.md for the API",
    )
}

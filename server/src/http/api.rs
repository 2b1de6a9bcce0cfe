//! The REST API. Handlers only translate between HTTP and the one command path
//! ([`commands::handle`]) that the WebSocket shares. On a private server the router's guard has
//! checked the token before any of these runs.

use axum::Json;
use axum::extract::State as AppState;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use delta_core::injection::{FaultFilter, InjectedFault};
use delta_core::protocol::{
    Claim, ClientMessage, ComplianceRequest, GainsRequest, Jog, JogVelocity, ModeRequest, Push,
    ReplayControl, SimFaultRequest, State, Target, TrajectoryRequest, WallRequest,
};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use serde_json::json;

use crate::caller::Caller;
use crate::commands::{self, Reply};
use crate::error::ApiError;
use crate::json_body::JsonBody;
use crate::shared::Shared;

fn reply(reply: Reply) -> Json<serde_json::Value> {
    Json(match reply {
        Reply::Moved(outcome) => json!({
            "ok": true,
            "clamped": outcome.clamped,
            "target": [outcome.target.x, outcome.target.y, outcome.target.z],
        }),
        Reply::Injected(_, t_ns) => json!({ "ok": true, "t_ns": t_ns }),
        Reply::Claimed(lease) => json!({ "ok": true, "lease": lease.as_ref().map(|l| l.reveal()) }),
        Reply::Done => json!({ "ok": true }),
    })
}

/// `GET /api/state`.
pub async fn state(AppState(shared): AppState<Shared>) -> Json<State> {
    let mut state = State::clone(&shared.source.state());
    state.operator = shared.clients.operator();
    Json(state)
}

/// `GET /api/robot`: the full robot description.
pub async fn robot(AppState(shared): AppState<Shared>) -> Response {
    Json(&shared.hello.robot).into_response()
}

/// `GET /api/gains`: the joint PIDs' gains now.
pub async fn gains(AppState(shared): AppState<Shared>) -> Response {
    Json(shared.source.state().gains).into_response()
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
    ReplayControl => Replay,
    SimFaultRequest => SimFault,
    InjectedFault => InjectFault,
}

/// `GET /api/faults`: the faults the simulator acts out.
pub async fn faults(AppState(shared): AppState<Shared>) -> Response {
    Json(json!({ "faults": *shared.source.injected() })).into_response()
}

/// `DELETE /api/faults {"kind"?, "joint"?}` (the body may be empty: all of them).
pub async fn clear_faults(
    AppState(shared): AppState<Shared>,
    caller: Caller,
    body: axum::body::Bytes,
) -> Result<impl IntoResponse, ApiError> {
    // An empty body is the default filter: every fault.
    let filter: FaultFilter = crate::json_body::parse_or_default(&body)?;
    commands::handle(
        &shared,
        &caller.who,
        caller.authorised,
        &ClientMessage::ClearFaults(filter),
    )
    .await?;
    Ok(Json(
        json!({ "ok": true, "faults": *shared.source.injected() }),
    ))
}

/// `POST /api/jog`, `/api/target`, `/api/push`, `/api/mode`, `/api/compliance`, `/api/gains`,
/// `/api/wall`, `/api/trajectory`, `/api/jog_velocity`, `/api/replay`, `/api/sim/fault`: a JSON body
/// that is one command.
pub async fn command<T: IntoMessage>(
    AppState(shared): AppState<Shared>,
    caller: Caller,
    JsonBody(body): JsonBody<T>,
) -> Result<impl IntoResponse, ApiError> {
    commands::handle(
        &shared,
        &caller.who,
        caller.authorised,
        &body.into_message(),
    )
    .await
    .map(reply)
}

/// `POST /api/home`, `/api/estop`, `/api/reset`, `/api/release`: commands without a body.
pub async fn bodiless(
    shared: Shared,
    caller: Caller,
    message: ClientMessage,
) -> Result<impl IntoResponse, ApiError> {
    commands::handle(&shared, &caller.who, caller.authorised, &message)
        .await
        .map(reply)
}

/// `POST /api/claim {"name"?}` (the body may be empty).
pub async fn claim(
    AppState(shared): AppState<Shared>,
    caller: Caller,
    body: axum::body::Bytes,
) -> Result<impl IntoResponse, ApiError> {
    let claim: Claim = crate::json_body::parse_or_default(&body)?;
    commands::handle(
        &shared,
        &caller.who,
        caller.authorised,
        &ClientMessage::Claim(claim),
    )
    .await
    .map(reply)
}

/// `POST /api/record {"action": "start", "path": "x.mcap"}` or `{"action": "stop"}`.
#[derive(Debug, Deserialize)]
#[serde(tag = "action", rename_all = "snake_case", deny_unknown_fields)]
pub enum RecordRequest {
    /// Start a new file.
    Start {
        /// A new `.mcap` file.
        path: std::path::PathBuf,
    },
    /// Finish the file.
    Stop,
}

/// `POST /api/record`.
pub async fn record(
    AppState(shared): AppState<Shared>,
    caller: Caller,
    JsonBody(request): JsonBody<RecordRequest>,
) -> Result<impl IntoResponse, ApiError> {
    caller.may_command(&shared)?;
    let recorder = shared
        .recorder
        .as_ref()
        .ok_or_else(|| ApiError::new(StatusCode::CONFLICT, "a replay does not record"))?;
    let conflict = |e: anyhow::Error| ApiError::new(StatusCode::CONFLICT, format!("{e:#}"));
    // The recorder answers from its own thread (a stop finishes the file: its summary and index):
    // waited for off the runtime, whose one worker serves every stream.
    let recorder = recorder.clone();
    let answer = tokio::task::spawn_blocking(move || match request {
        RecordRequest::Start { path } => recorder
            .start(&path)
            .map(|()| json!({ "ok": true, "recording": path })),
        RecordRequest::Stop => recorder
            .stop()
            .map(|finished| json!({ "ok": true, "finished": finished })),
    })
    .await
    .map_err(|e| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("the recorder: {e}"),
        )
    })?;
    Ok(Json(answer.map_err(conflict)?))
}

/// Unknown `/api/...` paths.
pub async fn not_found() -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        "no such endpoint; see README.md for the API",
    )
}

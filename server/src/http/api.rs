//! The REST API. Handlers only translate between HTTP and the one command path ([`handle`]) that the
//! WebSocket shares: check the token, the operator and the rate, then run the command on the robot
//! (or the server's own commands: claim, release, record, replay).

use std::net::SocketAddr;

use axum::Json;
use axum::extract::{ConnectInfo, FromRequestParts, State as AppState};
use axum::http::request::Parts;
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use delta_core::driver::SimFault;
use delta_core::protocol::{
    Claim, ClientMessage, ComplianceRequest, GainsRequest, Jog, JogVelocity, ModeRequest, Push,
    ReplayControl, State, Target, TrajectoryRequest, WallRequest,
};
use delta_core::supervisor::{Command, CommandError, Outcome};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use serde_json::json;

use crate::clients::{Refusal, Who};
use crate::control_loop::SubmitError;
use crate::json_body::JsonBody;
use crate::record::CommandRecord;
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

impl From<Refusal> for ApiError {
    fn from(e: Refusal) -> Self {
        let status = match e {
            Refusal::RateLimited { .. } => StatusCode::TOO_MANY_REQUESTS,
            _ => StatusCode::FORBIDDEN,
        };
        Self::new(status, e.to_string())
    }
}

/// Who is calling, and whether they showed the token.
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
            .get("x-delta-lease")
            .and_then(|v| v.to_str().ok())
            .map(str::to_owned);
        let authorised = state.access.authorised(&parts.headers);
        Ok(Caller {
            who: Who::Http { addr, lease },
            authorised,
        })
    }
}

impl Caller {
    /// The checks every command passes first: the token, then the operator and the rate limit.
    fn may_command(&self, shared: &Shared) -> Result<(), ApiError> {
        if !self.authorised {
            return Err(ApiError::new(
                StatusCode::UNAUTHORIZED,
                "a token is required to command the robot",
            ));
        }
        Ok(shared.clients.permit(&self.who, false)?)
    }
}

/// What a command did.
pub enum Reply {
    /// A robot command: the target after it.
    Moved(Outcome),
    /// Control taken; an HTTP client's lease.
    Claimed(Option<String>),
    /// Done, nothing to report.
    Done,
}

/// The one path for every command, REST and WebSocket.
pub async fn handle(
    shared: &Shared,
    who: &Who,
    authorised: bool,
    message: &ClientMessage,
) -> Result<Reply, ApiError> {
    if !authorised {
        return Err(ApiError::new(
            StatusCode::UNAUTHORIZED,
            "a token is required to command the robot",
        ));
    }
    let estop = matches!(message, ClientMessage::Estop);
    match message {
        ClientMessage::Claim(Claim { name }) => {
            shared.clients.permit(who, false).or_else(|e| match e {
                // Claiming is how one asks for control: only the rate limit applies here.
                Refusal::Held { .. } => Ok(()),
                other => Err(other),
            })?;
            return Ok(Reply::Claimed(shared.clients.claim(who, name.as_deref())?));
        }
        ClientMessage::Release => {
            shared.clients.release(who)?;
            return Ok(Reply::Done);
        }
        _ => shared.clients.permit(who, estop)?,
    }
    if let ClientMessage::Replay(control) = message {
        let replay = shared.source.replay().ok_or_else(|| {
            ApiError::new(
                StatusCode::CONFLICT,
                "this server is live, not replaying a recording",
            )
        })?;
        replay
            .control(*control)
            .map_err(|e| ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e))?;
        return Ok(Reply::Done);
    }
    let command = Command::try_from(message)?;
    let outcome = shared.source.submit(command).await?;
    if let Some(recorder) = &shared.recorder {
        recorder.command(CommandRecord {
            t_ns: crate::serve::now_ns(),
            client: format!("{who:?}"),
            command: message.clone(),
        });
    }
    Ok(Reply::Moved(outcome))
}

fn reply(reply: Reply) -> Json<serde_json::Value> {
    Json(match reply {
        Reply::Moved(outcome) => json!({
            "ok": true,
            "clamped": outcome.clamped,
            "target": [outcome.target.x, outcome.target.y, outcome.target.z],
        }),
        Reply::Claimed(lease) => json!({ "ok": true, "lease": lease }),
        Reply::Done => json!({ "ok": true }),
    })
}

/// Refuses viewing without the token when the server is private.
fn viewing(shared: &Shared, headers: &HeaderMap) -> Result<(), ApiError> {
    if shared.access.viewing_needs_token() && !shared.access.authorised(headers) {
        return Err(ApiError::new(
            StatusCode::UNAUTHORIZED,
            "a token is required",
        ));
    }
    Ok(())
}

/// `GET /api/state`.
pub async fn state(
    AppState(shared): AppState<Shared>,
    headers: HeaderMap,
) -> Result<Json<State>, ApiError> {
    viewing(&shared, &headers)?;
    let mut state = State::clone(&shared.source.state());
    state.operator = shared.clients.operator();
    Ok(Json(state))
}

/// `GET /api/robot`: the full robot description.
pub async fn robot(
    AppState(shared): AppState<Shared>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    viewing(&shared, &headers)?;
    Ok(Json(&shared.hello.robot).into_response())
}

/// `GET /api/gains`: the joint PIDs' gains now.
pub async fn gains(
    AppState(shared): AppState<Shared>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    viewing(&shared, &headers)?;
    Ok(Json(shared.source.state().gains).into_response())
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
}

/// `POST /api/jog`, `/api/target`, `/api/push`, `/api/mode`, `/api/compliance`, `/api/gains`,
/// `/api/wall`, `/api/trajectory`, `/api/jog_velocity`, `/api/replay`: a JSON body that is one command.
pub async fn command<T: IntoMessage>(
    AppState(shared): AppState<Shared>,
    caller: Caller,
    JsonBody(body): JsonBody<T>,
) -> Result<impl IntoResponse, ApiError> {
    handle(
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
    handle(&shared, &caller.who, caller.authorised, &message)
        .await
        .map(reply)
}

/// `POST /api/claim {"name"?}` (the body may be empty).
pub async fn claim(
    AppState(shared): AppState<Shared>,
    caller: Caller,
    body: axum::body::Bytes,
) -> Result<impl IntoResponse, ApiError> {
    let claim: Claim = if body.iter().all(u8::is_ascii_whitespace) {
        Claim::default()
    } else {
        crate::json_body::parse(&body)?
    };
    handle(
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
    Ok(Json(match request {
        RecordRequest::Start { path } => {
            recorder.start(&path).map_err(conflict)?;
            json!({ "ok": true, "recording": path })
        }
        RecordRequest::Stop => {
            json!({ "ok": true, "finished": recorder.stop().map_err(conflict)? })
        }
    }))
}

/// `POST /api/sim/fault {"kind": "stall" | "recover"}`: make the simulator act out a dead link.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultRequest {
    kind: SimFault,
}

/// `POST /api/sim/fault`.
pub async fn sim_fault(
    AppState(shared): AppState<Shared>,
    caller: Caller,
    JsonBody(request): JsonBody<FaultRequest>,
) -> Result<impl IntoResponse, ApiError> {
    caller.may_command(&shared)?;
    let outcome = shared.source.submit(Command::Fault(request.kind)).await?;
    Ok(reply(Reply::Moved(outcome)))
}

/// Unknown `/api/...` paths.
pub async fn not_found() -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        "no such endpoint; see README.md for the API",
    )
}

//! Which routes exist: the table of the API, the stream and the metrics, then the page at `/` and
//! the files of its bundle ([`web`]).

use axum::Router;
use axum::extract::{DefaultBodyLimit, State as AppState};
use axum::routing::{MethodRouter, any, get, post};
use delta_core::protocol::{
    ClientMessage, ComplianceRequest, GainsRequest, Jog, JogVelocity, ModeRequest, Push,
    ReplayControl, Target, TrajectoryRequest, WallRequest,
};

use crate::caller::Caller;
use crate::http::{api, metrics, web, ws};
use crate::shared::Shared;

/// Largest accepted request body, bytes. Commands are a few dozen bytes.
pub const MAX_BODY: usize = 16 * 1024;

/// Every route but the page and its bundle: path and handlers.
fn guarded() -> Vec<(&'static str, MethodRouter<Shared>)> {
    let bodiless = |message: ClientMessage| {
        post(move |AppState(shared): AppState<Shared>, caller: Caller| {
            let message = message.clone();
            async move { api::bodiless(shared, caller, message).await }
        })
    };
    vec![
        ("/api/state", get(api::state)),
        ("/api/robot", get(api::robot)),
        ("/api/metrics", get(metrics::json)),
        (
            "/api/gains",
            get(api::gains).post(api::command::<GainsRequest>),
        ),
        ("/api/jog", post(api::command::<Jog>)),
        ("/api/target", post(api::command::<Target>)),
        ("/api/push", post(api::command::<Push>)),
        ("/api/mode", post(api::command::<ModeRequest>)),
        ("/api/compliance", post(api::command::<ComplianceRequest>)),
        ("/api/wall", post(api::command::<WallRequest>)),
        ("/api/trajectory", post(api::command::<TrajectoryRequest>)),
        ("/api/jog_velocity", post(api::command::<JogVelocity>)),
        ("/api/replay", post(api::command::<ReplayControl>)),
        ("/api/home", bodiless(ClientMessage::Home)),
        ("/api/estop", bodiless(ClientMessage::Estop)),
        ("/api/reset", bodiless(ClientMessage::Reset)),
        ("/api/release", bodiless(ClientMessage::Release)),
        ("/api/claim", post(api::claim)),
        ("/api/record", post(api::record)),
        ("/api/sim/fault", post(api::sim_fault)),
        // Unknown API paths answer a JSON 404.
        ("/api", any(api::not_found)),
        ("/api/{*rest}", any(api::not_found)),
        ("/ws", get(ws::upgrade)),
        ("/metrics", get(metrics::prometheus)),
    ]
}

/// The server's routes: the table, then the page and bundle.
pub fn router(shared: Shared) -> Router {
    let guarded = guarded()
        .into_iter()
        .fold(Router::new(), |router, (path, route)| {
            router.route(path, route)
        });
    let public = Router::new()
        .route("/", get(web::landing))
        .merge(web::routes(&shared.web_dir));
    guarded
        .merge(public)
        .layer(DefaultBodyLimit::max(MAX_BODY))
        .with_state(shared)
}

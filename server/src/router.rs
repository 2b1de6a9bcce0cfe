//! Which routes exist, and which of them are public.
//!
//! Every route in the table below sits behind the private-server guard ([`guard::private`]): with
//! `--private`, each needs the token, and so will a route added to the table later. Only the page
//! at `/` and the files of its bundle ([`web`]) are public. [`guarded_paths`] reads the same table
//! the router is built from, so a test can knock on every door. A request that may change something
//! from another origin's page is refused on all of them ([`guard::command_origin`]); wrong tokens
//! are counted on them and a peer that showed too many is refused everywhere ([`token_limit`]).

use axum::extract::{DefaultBodyLimit, State as AppState};
use axum::routing::{MethodRouter, any, get, post};
use axum::{Router, middleware};
use delta_core::protocol::{
    ClientMessage, ComplianceRequest, GainsRequest, Jog, JogVelocity, ModeRequest, Push,
    ReplayControl, SimFaultRequest, Target, TrajectoryRequest, WallRequest,
};

use delta_core::injection::InjectedFault;

use crate::caller::Caller;
use crate::http::{api, guard, metrics, token_limit, web, ws};
use crate::shared::Shared;

/// Largest accepted request body, bytes. Commands are a few dozen bytes.
pub const MAX_BODY: usize = 16 * 1024;

/// Every route but the public ones: path and handlers.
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
        ("/api/sim/fault", post(api::command::<SimFaultRequest>)),
        (
            "/api/faults",
            get(api::faults)
                .post(api::command::<InjectedFault>)
                .delete(api::clear_faults),
        ),
        // Unknown API paths answer a JSON 404, behind the guard like the rest of the API.
        ("/api", any(api::not_found)),
        ("/api/{*rest}", any(api::not_found)),
        ("/ws", get(ws::upgrade)),
        ("/metrics", get(metrics::prometheus)),
    ]
}

/// The path of every guarded route, from the table the router is built from (`{*rest}` stands for
/// any path below it).
pub fn guarded_paths() -> Vec<&'static str> {
    guarded().into_iter().map(|(path, _)| path).collect()
}

/// The server's routes: the guarded table, then the public page and bundle.
pub fn router(shared: Shared) -> Router {
    let guarded = guarded()
        .into_iter()
        .fold(Router::new(), |router, (path, route)| {
            router.route(path, route)
        })
        .route_layer(middleware::from_fn_with_state(
            shared.access.clone(),
            guard::private,
        ))
        .route_layer(middleware::from_fn_with_state(
            shared.access.clone(),
            guard::command_token,
        ))
        .route_layer(middleware::from_fn_with_state(
            shared.access.clone(),
            guard::command_origin,
        ))
        .route_layer(middleware::from_fn_with_state(
            shared.clone(),
            token_limit::count_failures,
        ));
    let public = Router::new()
        .route("/", get(web::landing))
        .merge(web::routes(&shared.web_dir));
    guarded
        .merge(public)
        .layer(DefaultBodyLimit::max(MAX_BODY))
        .layer(middleware::from_fn_with_state(
            shared.clone(),
            token_limit::refuse_locked,
        ))
        .with_state(shared)
}

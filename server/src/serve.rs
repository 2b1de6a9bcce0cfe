//! `delta-server serve`: start the control loop, bind, serve until Ctrl-C or SIGTERM.

use std::io::Write;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Context;
use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::routing::{any, get, post};
use axum::serve::ListenerExt;
use delta_core::driver::Driver;
use delta_core::protocol::{
    ComplianceRequest, GainsRequest, Hello, Jog, JogVelocity, ModeRequest, PROTOCOL_VERSION, Push,
    Target, TrajectoryRequest, WallRequest,
};
use delta_core::sim::SimDriver;
use delta_core::supervisor::Supervisor;

use crate::cli::{DriverKind, ServeArgs};
use crate::control_loop::{ControlLoop, LoopHandle};
use crate::{api, robot_source, web, ws};

/// Largest accepted request body, bytes. Commands are a few dozen bytes.
pub const MAX_BODY: usize = 16 * 1024;

/// What every handler can reach.
#[derive(Clone)]
pub struct Shared {
    pub control: LoopHandle,
    pub hello: Arc<Hello>,
    pub stream_hz: f64,
}

pub fn run(args: ServeArgs) -> anyhow::Result<ExitCode> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();

    let robot = robot_source::load(&args.robot.robot)?;
    let supervisor = Supervisor::new(&robot)
        .context("the robot has no usable home pose")?
        .with_period(1.0 / args.rate);
    let driver: Box<dyn Driver> = match args.driver {
        DriverKind::Sim => Box::new(SimDriver::new(&robot)),
    };
    let hello = Arc::new(Hello {
        protocol: PROTOCOL_VERSION,
        server: env!("CARGO_PKG_VERSION").to_owned(),
        driver: driver.name().to_owned(),
        robot: robot.clone(),
    });
    let control = ControlLoop::spawn(supervisor, driver, args.rate)
        .context("cannot start the control loop thread")?;
    tracing::info!(
        "control loop: {} at {} Hz, driver {}",
        robot.name,
        args.rate,
        hello.driver
    );

    let shared = Shared {
        control: control.handle(),
        hello,
        stream_hz: args.stream_hz,
    };
    let app = router(shared, &web::locate(args.web_dir.as_deref()));

    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("delta-http")
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    let served = runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(args.addr)
            .await
            .with_context(|| format!("cannot listen on {}", args.addr))?;
        let addr = listener.local_addr()?;
        // The first line on stdout, for people and for tests that start on port 0.
        println!("delta-server: listening on http://{addr}");
        std::io::stdout().flush()?;
        let listener = listener.tap_io(|tcp| {
            // State frames are small and latency matters more than packet count.
            if let Err(e) = tcp.set_nodelay(true) {
                tracing::debug!("cannot set TCP_NODELAY: {e}");
            }
        });
        axum::serve(listener, app)
            .with_graceful_shutdown(shutdown_signal())
            .await
            .context("server failed")
    });
    let overruns = control.handle().overruns();
    control.shutdown();
    tracing::info!("stopped; the control loop overran {overruns} cycle(s)");
    served.map(|()| ExitCode::SUCCESS)
}

fn router(shared: Shared, web_dir: &std::path::Path) -> Router {
    let api = Router::new()
        .route("/state", get(api::state))
        .route("/robot", get(api::robot))
        .route("/gains", get(api::gains).post(api::command::<GainsRequest>))
        .route("/jog", post(api::command::<Jog>))
        .route("/target", post(api::command::<Target>))
        .route("/push", post(api::command::<Push>))
        .route("/mode", post(api::command::<ModeRequest>))
        .route("/compliance", post(api::command::<ComplianceRequest>))
        .route("/wall", post(api::command::<WallRequest>))
        .route("/trajectory", post(api::command::<TrajectoryRequest>))
        .route("/jog_velocity", post(api::command::<JogVelocity>))
        .route("/home", post(api::home))
        .route("/estop", post(api::estop))
        .route("/reset", post(api::reset))
        .fallback(any(api::not_found));
    Router::new()
        .nest("/api", api)
        .route("/ws", get(ws::upgrade))
        .merge(web::routes(web_dir))
        .layer(DefaultBodyLimit::max(MAX_BODY))
        .with_state(shared)
}

async fn shutdown_signal() {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        let mut term =
            match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                Ok(s) => s,
                Err(e) => {
                    tracing::warn!("cannot watch SIGTERM: {e}");
                    let _ = ctrl_c.await;
                    return;
                }
            };
        tokio::select! {
            _ = ctrl_c => {}
            _ = term.recv() => {}
        }
    }
    #[cfg(not(unix))]
    let _ = ctrl_c.await;
    tracing::info!("shutting down");
}

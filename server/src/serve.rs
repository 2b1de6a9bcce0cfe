//! `delta-server serve` and `delta-server replay`: start the source of states (the control loop, or
//! a recording), bind, serve until Ctrl-C or SIGTERM, then stop safely: coils off first, close
//! frames to every client, the recording flushed, all within two seconds.

use std::io::Write;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use delta_core::driver::{self, Driver};
use delta_core::protocol::{Hello, PROTOCOL_VERSION};
use delta_core::robot::RobotDescription;
use delta_core::sim::SimDriver;
use delta_core::supervisor::{Command, Supervisor};
use tokio::sync::watch;

use crate::accept::{self, Limits};
use crate::auth::Access;
use crate::cli::{AccessArgs, DriverChoice, ListenArgs, ReplayArgs, ServeArgs};
use crate::clients::Clients;
use crate::control_loop::ControlLoop;
use crate::drivers::serial::{LinkCell, SerialDriver, SerialOptions};
use crate::foxglove::{self, Foxglove};
use crate::http::web;
use crate::lockout::Lockout;
use crate::record::{RecordedRobot, Recorder};
use crate::replay;
use crate::router::router;
use crate::shared::Shared;
use crate::source::Source;
use crate::streams::Hub;

/// How long shutdown waits for connections before giving up on them.
const SHUTDOWN_GRACE: Duration = Duration::from_millis(1200);

fn logging() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
}

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    // One worker: every client's task on one thread, so a state frame's fan-out to 50 clients wakes
    // no other thread. Measured with the anchors' clients at 50 × 1 kHz, alternating, quiet machine:
    // 44-50% of a core with one worker against 66-76% with two (docs/PERFORMANCE.md). The loop,
    // the recorder and Foxglove have threads of their own; nothing on the runtime blocks (a
    // recording's start and stop go through `spawn_blocking`).
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .thread_name("delta-http")
        .enable_all()
        .build()
        .context("cannot start the async runtime")
}

/// `delta-server serve`.
pub fn run(args: ServeArgs) -> anyhow::Result<ExitCode> {
    logging();
    // Refused before anything starts: a clear error and a nonzero exit.
    if let Some(addr) = args.foxglove {
        foxglove::check(addr, args.access.private)?;
    }
    let (robot, robot_toml) = delta_assets::resolve_with_text(&args.robot.robot)?;
    let supervisor = Supervisor::new(&robot)
        .context("the robot has no usable home pose")?
        .with_period(1.0 / args.rate);
    let (driver, link): (Box<dyn Driver>, Option<LinkCell>) = match &args.driver {
        DriverChoice::Sim => (Box::new(SimDriver::new(&robot)), None),
        DriverChoice::Serial(port) => {
            let options = SerialOptions::from_args(port, &args.serial, args.rate);
            tracing::info!("serial: opening {port} at {} baud", options.baud);
            let serial = SerialDriver::open(&robot, &options)?;
            let link = serial.metrics();
            (Box::new(serial), Some(link))
        }
    };
    let hello = Hello {
        protocol: PROTOCOL_VERSION,
        server: env!("CARGO_PKG_VERSION").to_owned(),
        driver: driver.info().kind.name().to_owned(),
        robot: robot.clone(),
    };
    let control = ControlLoop::spawn(supervisor, driver, args.rate)
        .context("cannot start the control loop thread")?;
    tracing::info!(
        "control loop: {} at {} Hz, driver {}",
        robot.name,
        args.rate,
        hello.driver
    );
    let handle = control.handle();
    let recorded = RecordedRobot {
        description: robot.clone(),
        toml: robot_toml,
    };
    let recorder =
        Recorder::spawn(handle.samples(), recorded).context("cannot start the recorder thread")?;
    if let Some(path) = &args.record {
        recorder.start(path)?;
    }
    let runtime = runtime()?;
    let foxglove = match args.foxglove {
        Some(addr) => Some(runtime.block_on(Foxglove::start(addr, handle.samples(), &robot))?),
        None => None,
    };
    let served = runtime.block_on(serve(
        Source::Live(handle.clone()),
        hello,
        &args.listen,
        &args.access,
        args.rate,
        Extras {
            recorder: Some(recorder.clone()),
            link,
            foxglove: foxglove.as_ref().map(Foxglove::addr),
        },
    ));
    // Coils off (the loop latches the e-stop and runs its last cycles unpowered), then the recording,
    // which so ends with the currents at zero, then Foxglove, whose thread forwards the loop's last
    // samples before it ends.
    control.shutdown();
    recorder.shutdown();
    if let Some(foxglove) = foxglove {
        runtime.block_on(foxglove.shutdown());
    }
    served.map(|()| ExitCode::SUCCESS)
}

/// `delta-server replay FILE.mcap`.
pub fn replay(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    logging();
    let replay::Recording { states, robot_toml } = replay::load(&args.file)?;
    let first = states.first().cloned().unwrap_or_default();
    let last = states.last().map_or(0.0, |s| s.t);
    tracing::info!(
        "replaying {}: {} samples over {:.1} s",
        args.file.display(),
        states.len(),
        last - first.t
    );
    // The robot it was recorded with; a recording made before they carried it is drawn as the
    // default robot, saying so.
    let robot = match robot_toml {
        Some(text) => RobotDescription::from_toml(&text).with_context(|| {
            format!(
                "the robot description in {} does not load",
                args.file.display()
            )
        })?,
        None => {
            tracing::warn!(
                "{} carries no robot description (recorded before they did): drawing {}",
                args.file.display(),
                delta_assets::DEFAULT
            );
            delta_assets::resolve(delta_assets::DEFAULT)?
        }
    };
    tracing::info!("replaying robot {}", robot.name);
    let hello = Hello {
        protocol: PROTOCOL_VERSION,
        server: env!("CARGO_PKG_VERSION").to_owned(),
        driver: driver::DriverKind::Replay.name().into(),
        robot,
    };
    let runtime = runtime()?;
    let result = runtime.block_on(async {
        let handle = replay::spawn(states);
        serve(
            Source::Replay(handle),
            hello,
            &args.listen,
            &args.access,
            1000.0,
            Extras::default(),
        )
        .await
    });
    result.map(|()| ExitCode::SUCCESS)
}

/// What a live robot adds to a served source; a replay has none of it.
#[derive(Default)]
struct Extras {
    /// The MCAP recorder, for `POST /api/record`.
    recorder: Option<Recorder>,
    /// The serial link's metrics.
    link: Option<LinkCell>,
    /// Where `--foxglove` listens, to print.
    foxglove: Option<std::net::SocketAddr>,
}

async fn serve(
    source: Source,
    hello: Hello,
    listen: &ListenArgs,
    access_args: &AccessArgs,
    max_hz: f64,
    extras: Extras,
) -> anyhow::Result<()> {
    let Extras {
        recorder,
        link,
        foxglove,
    } = extras;
    let (addr, stream_hz, web_dir) = (listen.addr, listen.stream_hz, listen.web_dir.as_deref());
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .with_context(|| format!("cannot listen on {addr}"))?;
    let bound = listener.local_addr()?;
    let access = Access::new(
        &bound,
        access_args.token.clone(),
        access_args.private,
        access_args.allow_origin.clone(),
    )?;
    // The first line on stdout, for people and for tests that start on port 0.
    println!("delta-server: listening on http://{bound}");
    if let Some(token) = access.token() {
        // Like Jupyter: the one place the token appears, so a person can open the page.
        println!("delta-server: control needs a token; open http://{bound}/?token={token}");
    }
    if let Some(addr) = foxglove {
        // After the lines above, whose order the tests and scripts read.
        println!("delta-server: foxglove on ws://{addr}");
    }
    std::io::stdout().flush()?;
    let clients = Arc::new(Clients::default());
    let (stop, shutdown) = watch::channel(false);
    let shared = Shared {
        hub: Hub::new(source.clone(), clients.clone(), shutdown.clone()),
        source,
        clients,
        access: Arc::new(access),
        lockout: Arc::new(Lockout::new(Duration::from_secs(u64::from(
            access_args.token_lockout_s,
        )))),
        hello: Arc::new(hello),
        stream_hz: stream_hz.min(max_hz),
        max_hz,
        recorder,
        link,
        shutdown,
        web_dir: Arc::new(web::locate(web_dir)),
    };
    let app = router(shared.clone());
    let signalled = {
        let shared = shared.clone();
        async move {
            shutdown_signal().await;
            // Stop motion and unpower first; then tell every stream to close.
            let _ = shared.source.submit(Command::Estop).await;
            let _ = stop.send(true);
        }
    };
    let limits = Limits {
        max_connections: usize::from(listen.max_connections),
        ..Limits::default()
    };
    let server = accept::serve(listener, app, limits, signalled);
    let mut shutdown = shared.shutdown.clone();
    let server = tokio::spawn(server);
    // Serve until shut down, then give the connections a moment to close before leaving anyway.
    let _ = shutdown.wait_for(|stopped| *stopped).await;
    match tokio::time::timeout(SHUTDOWN_GRACE, server).await {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => Err(anyhow::anyhow!("server task failed: {e}")),
        Err(_) => {
            tracing::warn!("some connections did not close in time; leaving anyway");
            Ok(())
        }
    }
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

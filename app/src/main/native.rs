//! The native binary's body: the command line, the window, `--snapshot`, `--demo`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::anyhow;
use clap::Parser;
use delta_app::connection::{self, check_token};
use delta_app::snapshot;
use delta_app::{DEFAULT_SERVER, DeltaApp, LinkStatus};

/// Where the token is read from when `--token` is not given.
const TOKEN_ENV: &str = "DELTA_TOKEN";

/// egui + wgpu front end of delta-teleop.
#[derive(Debug, Parser)]
#[command(name = "delta-app", version, about)]
struct Cli {
    /// WebSocket URL of delta-server.
    #[arg(long, value_name = "URL", default_value = DEFAULT_SERVER)]
    server: String,

    /// Token for a server reached off loopback (sent as `Authorization: Bearer TOKEN`); the
    /// DELTA_TOKEN environment variable when not given.
    #[arg(long, value_name = "TOKEN", value_parser = check_token)]
    token: Option<String>,

    /// Run the offline demo: the robot simulated in this app, no server.
    #[arg(long, conflicts_with_all = ["server", "token", "snapshot"])]
    demo: bool,

    /// Render one frame of the UI to this PNG and exit, instead of opening a window.
    #[arg(long, value_name = "OUT.png", requires = "state")]
    snapshot: Option<PathBuf>,

    /// The state to render with --snapshot: JSON as `GET /api/state` returns it.
    #[arg(long, value_name = "STATE.json", requires = "snapshot")]
    state: Option<PathBuf>,

    /// Snapshot size, pixels.
    #[arg(long, value_name = "WIDTHxHEIGHT", default_value = "1280x800", value_parser = snapshot::parse_size)]
    size: [u32; 2],

    /// Robot to draw in the snapshot: a shipped robot's name or a path to a .toml description
    /// (live, the server's hello names the robot)
    #[arg(
        long,
        value_name = "NAME_OR_PATH",
        default_value = "vca-delta",
        requires = "snapshot"
    )]
    robot: String,
}

/// The native `main`.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    logger::init();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // `{:#}` keeps the whole context chain on one line, without a backtrace.
            eprintln!("delta-app: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match (&cli.snapshot, &cli.state) {
        (Some(out), Some(state)) => {
            let robot = delta_assets::resolve(&cli.robot)?;
            let state = snapshot::load_state(state)?;
            snapshot::write_png(&robot, &state, cli.size, out)?;
            log::info!("wrote {}", out.display());
            Ok(())
        }
        _ => {
            let token = match cli.token {
                Some(token) => Some(token),
                None => env_token()?,
            };
            if token.is_some() && connection::exposes_token(&cli.server) {
                log::warn!(
                    "{} is plain ws:// off this machine: the token travels unencrypted",
                    cli.server
                );
            }
            run_window((!cli.demo).then_some(cli.server), token)
        }
    }
}

/// The token in [`TOKEN_ENV`], if set and not empty.
fn env_token() -> anyhow::Result<Option<String>> {
    match std::env::var(TOKEN_ENV) {
        Ok(token) if token.is_empty() => Ok(None),
        Ok(token) => check_token(&token)
            .map(Some)
            .map_err(|e| anyhow!("{TOKEN_ENV}: {e}")),
        Err(std::env::VarError::NotPresent) => Ok(None),
        Err(std::env::VarError::NotUnicode(_)) => Err(anyhow!("{TOKEN_ENV} is not valid text")),
    }
}

/// A window on the server at `url`, or on the offline demo when there is none.
fn run_window(url: Option<String>, token: Option<String>) -> anyhow::Result<()> {
    let title = match url {
        Some(_) => LinkStatus::Connecting.title(),
        None => LinkStatus::Demo.title(),
    };
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title(title)
            .with_inner_size([1280.0, 800.0]),
        // The 3D view's copy pipeline assumes eframe's default egui pass: one sample, no depth.
        multisampling: 1,
        depth_buffer: 0,
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        "delta-teleop",
        options,
        Box::new(move |cc| {
            Ok(Box::new(match url {
                Some(url) => DeltaApp::live(cc, &url, token),
                None => DeltaApp::demo(cc),
            }))
        }),
    )
    .map_err(|e| anyhow!("cannot run the window: {e}"))
}

/// Log lines on stderr: `info` and up from this app, `warn` and up from the graphics stack,
/// which is chatty at `info`. `RUST_LOG=debug` (or `trace`, `warn`, …) changes the app's level.
mod logger {
    use log::{Level, LevelFilter, Log, Metadata, Record};

    struct Stderr {
        level: Level,
    }

    const QUIET: [&str; 5] = ["wgpu", "naga", "egui_wgpu", "eframe", "winit"];

    impl Log for Stderr {
        fn enabled(&self, metadata: &Metadata<'_>) -> bool {
            let quiet = QUIET
                .iter()
                .any(|prefix| metadata.target().starts_with(prefix));
            metadata.level()
                <= if quiet {
                    Level::Warn.min(self.level)
                } else {
                    self.level
                }
        }

        fn log(&self, record: &Record<'_>) {
            if self.enabled(record.metadata()) {
                eprintln!("[{} {}] {}", record.level(), record.target(), record.args());
            }
        }

        fn flush(&self) {}
    }

    pub fn init() {
        let level = std::env::var("RUST_LOG")
            .ok()
            .and_then(|l| l.parse().ok())
            .unwrap_or(Level::Info);
        if log::set_boxed_logger(Box::new(Stderr { level })).is_ok() {
            log::set_max_level(LevelFilter::Trace);
        }
    }
}

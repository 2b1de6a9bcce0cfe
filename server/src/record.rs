//! Recording to MCAP: every loop sample (at the loop rate) on `/delta/state` and every accepted command
//! on `/delta/command`, JSON with JSON schemas, so Foxglove and the `mcap` tools open the file; and,
//! as `--foxglove` serves them live, the robot drawn on `/delta/scene` (`foxglove.SceneUpdate`) and
//! the end-effector on `/delta/ee` (`foxglove.PoseInFrame`), protobuf with Foxglove's own schemas,
//! at most [`SCENE_HZ`] by the loop's clock: Foxglove's 3D panel draws a recording with no custom
//! panel, and its plots read the state's fields. The
//! robot description the server runs (its TOML text, as read) goes in at the start, before any
//! message, twice over: as the attachment [`ROBOT_ATTACHMENT`] (Foxglove lists and downloads it)
//! and in the metadata record [`ROBOT_METADATA`] (key `toml`). `delta-server replay` reads it back
//! and draws that robot; written first, it survives a crash that cuts the file short.
//!
//! A recorder thread (never the control loop) drains the loop's sample broadcast every few
//! milliseconds and writes zstd-compressed chunks, closing the chunk and flushing the file at least
//! once a second: a server killed with SIGKILL leaves a file that reads back to within the last second.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::{ClientMessage, State};
use delta_core::robot::RobotDescription;
use foxglove::Encode;
use schemars::JsonSchema;
use serde::Serialize;
use tokio::sync::broadcast::{self, error::TryRecvError};

use crate::foxglove::scene::{self, SCENE_HZ};

/// How often the recorder wakes to drain samples.
const POLL: Duration = Duration::from_millis(5);
/// How often the current chunk is closed and the file flushed.
const FLUSH_EVERY: Duration = Duration::from_millis(500);

/// The attachment holding the robot description's TOML (media type `application/toml`).
pub const ROBOT_ATTACHMENT: &str = "robot.toml";
/// The metadata record holding it too: keys `name` (the robot's) and `toml`.
pub const ROBOT_METADATA: &str = "delta.robot";

/// The robot a recording was made with, as the recorder writes it.
#[derive(Debug, Clone)]
pub struct RecordedRobot {
    /// Its description.
    pub description: RobotDescription,
    /// The TOML text it was read from.
    pub toml: String,
}

/// An accepted command, as recorded.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct CommandRecord {
    /// When it was accepted, ns since the Unix epoch.
    pub t_ns: u64,
    /// Who sent it, by name ([`Clients::label`](crate::clients::Clients::label)): never a lease or
    /// a token.
    pub client: String,
    /// The command.
    pub command: ClientMessage,
}

enum Control {
    Start(PathBuf, SyncSender<anyhow::Result<()>>),
    Stop(SyncSender<anyhow::Result<Option<PathBuf>>>),
    Command(CommandRecord),
    Quit,
}

/// The recorder's handle: start, stop, and log commands.
#[derive(Clone)]
pub struct Recorder {
    tx: SyncSender<Control>,
    active: Arc<Mutex<Option<PathBuf>>>,
    thread: Arc<Mutex<Option<std::thread::JoinHandle<()>>>>,
}

impl Recorder {
    /// A recorder fed by `samples` of `robot` (nothing is written until [`start`](Self::start)).
    pub fn spawn(
        samples: broadcast::Receiver<Arc<State>>,
        robot: RecordedRobot,
    ) -> std::io::Result<Self> {
        let (tx, rx) = mpsc::sync_channel(1024);
        let active = Arc::new(Mutex::new(None));
        let thread = std::thread::Builder::new()
            .name("delta-recorder".into())
            .spawn({
                let active = active.clone();
                move || run(samples, &rx, &active, &robot)
            })?;
        Ok(Self {
            tx,
            active,
            thread: Arc::new(Mutex::new(Some(thread))),
        })
    }

    /// The file being written, if any.
    pub fn active(&self) -> Option<PathBuf> {
        self.active
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone()
    }

    /// Starts writing `path` (a new `.mcap` file).
    pub fn start(&self, path: &Path) -> anyhow::Result<()> {
        let (reply, answer) = mpsc::sync_channel(1);
        self.tx
            .send(Control::Start(path.to_owned(), reply))
            .context("the recorder has stopped")?;
        answer.recv().context("the recorder has stopped")?
    }

    /// Finishes the file; returns its path.
    pub fn stop(&self) -> anyhow::Result<Option<PathBuf>> {
        let (reply, answer) = mpsc::sync_channel(1);
        self.tx
            .send(Control::Stop(reply))
            .context("the recorder has stopped")?;
        answer.recv().context("the recorder has stopped")?
    }

    /// Logs an accepted command (dropped, with a warning, if the recorder is flooded).
    pub fn command(&self, record: CommandRecord) {
        if self.active().is_some() && self.tx.try_send(Control::Command(record)).is_err() {
            tracing::warn!("recorder busy: a command went unrecorded");
        }
    }

    /// Finishes any file and ends the thread.
    pub fn shutdown(&self) {
        let _ = self.tx.send(Control::Quit);
        if let Some(t) = self
            .thread
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take()
            && t.join().is_err()
        {
            tracing::error!("the recorder thread panicked");
        }
    }
}

/// An open MCAP file.
struct Recording {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    state_channel: u16,
    command_channel: u16,
    scene_channel: u16,
    ee_channel: u16,
    /// Loop time at which the next scene and pose are due, s.
    scene_due: Option<f64>,
    sequence: u32,
    last_flush: Instant,
}

/// A channel of Foxglove's schema for `T` on `topic`.
fn foxglove_channel<T: Encode>(
    writer: &mut mcap::Writer<BufWriter<File>>,
    topic: &str,
) -> anyhow::Result<u16> {
    let schema = T::get_schema().context("a Foxglove schema")?;
    let id = writer.add_schema(&schema.name, &schema.encoding, &schema.data)?;
    Ok(writer.add_channel(id, topic, &T::get_message_encoding(), &BTreeMap::new())?)
}

/// `message` as its Foxglove channel carries it.
fn foxglove_bytes<T: Encode>(message: &T) -> Vec<u8> {
    let mut buf = Vec::with_capacity(message.encoded_len().unwrap_or(256));
    if let Err(e) = message.encode(&mut buf) {
        tracing::error!("a Foxglove message did not encode: {e}");
    }
    buf
}

fn open(path: &Path, robot: &RecordedRobot) -> anyhow::Result<Recording> {
    if path.extension().and_then(|e| e.to_str()) != Some("mcap") {
        bail!(
            "a recording's file name must end in .mcap, got {}",
            path.display()
        );
    }
    let file = File::options()
        .write(true)
        .create_new(true)
        .open(path)
        .with_context(|| format!("cannot create {} (it must not exist yet)", path.display()))?;
    let mut writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .library(concat!("delta-server ", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(file))?;
    let schema = |s: schemars::Schema| serde_json::to_vec(&s).unwrap_or_default();
    let state_schema = writer.add_schema(
        "delta.State",
        "jsonschema",
        &schema(schemars::schema_for!(State)),
    )?;
    let command_schema = writer.add_schema(
        "delta.Command",
        "jsonschema",
        &schema(schemars::schema_for!(CommandRecord)),
    )?;
    let state_channel =
        writer.add_channel(state_schema, "/delta/state", "json", &BTreeMap::new())?;
    let command_channel =
        writer.add_channel(command_schema, "/delta/command", "json", &BTreeMap::new())?;
    let scene_channel =
        foxglove_channel::<foxglove::schemas::SceneUpdate>(&mut writer, "/delta/scene")?;
    let ee_channel = foxglove_channel::<foxglove::schemas::PoseInFrame>(&mut writer, "/delta/ee")?;
    let now = crate::clock::now_ns();
    writer.attach(&mcap::Attachment {
        log_time: now,
        create_time: now,
        name: ROBOT_ATTACHMENT.into(),
        media_type: "application/toml".into(),
        data: std::borrow::Cow::Borrowed(robot.toml.as_bytes()),
    })?;
    writer.write_metadata(&mcap::records::Metadata {
        name: ROBOT_METADATA.into(),
        metadata: BTreeMap::from([
            ("name".to_owned(), robot.description.name.clone()),
            ("toml".to_owned(), robot.toml.clone()),
        ]),
    })?;
    // On disk now, with the header and schemas: a file cut short after this still names its robot.
    writer.flush()?;
    Ok(Recording {
        path: path.to_owned(),
        writer,
        state_channel,
        command_channel,
        scene_channel,
        ee_channel,
        scene_due: None,
        sequence: 0,
        last_flush: Instant::now(),
    })
}

impl Recording {
    fn write(&mut self, channel: u16, t_ns: u64, json: &[u8]) -> anyhow::Result<()> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.writer.write_to_known_channel(&header, json)?;
        Ok(())
    }

    /// One loop sample: the state, and the scene and pose where one is due.
    fn sample(&mut self, kin: &DeltaKinematics, state: &State) -> anyhow::Result<()> {
        let json = serde_json::to_vec(state).unwrap_or_default();
        self.write(self.state_channel, state.t_ns, &json)?;
        if self.scene_due.is_some_and(|due| state.t < due) {
            return Ok(());
        }
        // Due times a period apart in loop time; after a gap, from this sample on (no burst).
        let period = 1.0 / SCENE_HZ;
        self.scene_due = Some(match self.scene_due {
            Some(due) if state.t < due + period => due + period,
            _ => state.t + period,
        });
        let scene = foxglove_bytes(&scene::scene(kin, state));
        self.write(self.scene_channel, state.t_ns, &scene)?;
        let ee = foxglove_bytes(&scene::ee_pose(state));
        self.write(self.ee_channel, state.t_ns, &ee)
    }
}

fn run(
    mut samples: broadcast::Receiver<Arc<State>>,
    control: &Receiver<Control>,
    active: &Mutex<Option<PathBuf>>,
    robot: &RecordedRobot,
) {
    let kin = DeltaKinematics::new(&robot.description.geometry);
    let mut file: Option<Recording> = None;
    let mut lost = 0u64;
    let set_active = |p: Option<PathBuf>| {
        *active
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = p
    };
    loop {
        if file.is_none() {
            // Not recording: nothing to drain, so sleep on the control queue instead of waking
            // every 5 ms (1.2% of a core on an idle server), and start from the samples to come.
            let Ok(message) = control.recv() else {
                return;
            };
            samples = samples.resubscribe();
            if handle(message, &mut file, &mut lost, robot, &set_active) == Next::Quit {
                return;
            }
            continue;
        }
        std::thread::sleep(POLL);
        loop {
            match samples.try_recv() {
                Ok(state) => {
                    if let Some(f) = &mut file
                        && let Err(e) = f.sample(&kin, &state)
                    {
                        tracing::error!("recording to {} failed: {e:#}; stopped", f.path.display());
                        file = None;
                        set_active(None);
                    }
                }
                Err(TryRecvError::Lagged(n)) => {
                    if file.is_some() {
                        lost += n;
                        tracing::warn!("recorder fell behind: {n} samples lost ({lost} in all)");
                    }
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Closed) => {
                    if let Err(e) = finish(&mut file, &set_active) {
                        tracing::error!("{e:#}");
                    }
                    return;
                }
            }
        }
        while let Ok(message) = control.try_recv() {
            if handle(message, &mut file, &mut lost, robot, &set_active) == Next::Quit {
                return;
            }
        }
        if let Some(f) = &mut file
            && f.last_flush.elapsed() >= FLUSH_EVERY
        {
            // Closes the chunk and pushes it to the file: what a SIGKILL would lose is at most this.
            if let Err(e) = f.writer.flush() {
                tracing::error!("flushing {} failed: {e}", f.path.display());
            }
            f.last_flush = Instant::now();
        }
    }
}

/// What the recorder does after a control message.
#[derive(Debug, PartialEq, Eq)]
enum Next {
    GoOn,
    Quit,
}

/// Acts on one control message.
fn handle(
    message: Control,
    file: &mut Option<Recording>,
    lost: &mut u64,
    robot: &RecordedRobot,
    set_active: &dyn Fn(Option<PathBuf>),
) -> Next {
    match message {
        Control::Start(path, reply) => {
            let result = if file.is_some() {
                Err(anyhow::anyhow!("already recording; stop first"))
            } else {
                open(&path, robot).map(|f| {
                    tracing::info!("recording to {}", path.display());
                    set_active(Some(path.clone()));
                    *lost = 0;
                    *file = Some(f);
                })
            };
            let _ = reply.send(result);
        }
        Control::Stop(reply) => {
            let path = file.as_ref().map(|f| f.path.clone());
            let _ = reply.send(finish(file, set_active).map(|()| path));
        }
        Control::Command(record) => {
            if let Some(f) = file {
                let json = serde_json::to_vec(&record).unwrap_or_default();
                if let Err(e) = f.write(f.command_channel, record.t_ns, &json) {
                    tracing::error!("recording a command failed: {e:#}");
                }
            }
        }
        Control::Quit => {
            if let Err(e) = finish(file, set_active) {
                tracing::error!("{e:#}");
            }
            return Next::Quit;
        }
    }
    Next::GoOn
}

fn finish(
    file: &mut Option<Recording>,
    set_active: &dyn Fn(Option<PathBuf>),
) -> anyhow::Result<()> {
    set_active(None);
    if let Some(mut f) = file.take() {
        f.writer
            .finish()
            .with_context(|| format!("finishing {}", f.path.display()))?;
        tracing::info!("recording {} finished", f.path.display());
    }
    Ok(())
}

//! The eframe app: the side panel on the left, the plots along the bottom (with the
//! replay timeline above them while the server replays a recording), the 3D view filling the rest,
//! and the link to the server underneath. Every frame: take in what arrived (`receive.rs`), draw,
//! send what the person asked for, less what the session's lock holds back.

mod inspect;
mod receive;

use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::{ClientMessage, ServerMessage, State, TracesRequest};
use delta_core::robot::RobotDescription;

use crate::backdrop::{self, Backdrop};
use crate::connection::{Connection, Incoming, LinkStatus};
use crate::gamepad::{self, Gamepads};
use crate::history::History;
use crate::jog::{self, ContinuousJog};
use crate::lag::StreamLag;
use crate::latency::{self, Latency};
use crate::offline_demo;
use crate::page::{self, PageStatus};
use crate::panel::topbar::{self, TopBar};
use crate::panel::{self, Controls, Note, PanelModel, RobotFacts};
use crate::plot;
use crate::session::{self, Session};
use crate::tally::LimitTally;
use crate::timeline;
use crate::view3d::View3d;
use crate::view3d::model::RobotModel;
use crate::view3d::renderer;

/// Width of the side panel, points.
const PANEL_WIDTH: f32 = 360.0;

/// The robot being drawn.
struct Robot {
    name: String,
    driver: String,
    model: RobotModel,
    facts: Option<RobotFacts>,
}

/// What the panel needs to know of `robot`: home, the wall's range (as the server works it out:
/// the platform's height with every joint at either end of its stroke) and the speed limit.
/// None when the robot has no home pose, which a validated description always has.
fn facts(robot: &RobotDescription, kin: &DeltaKinematics) -> Option<RobotFacts> {
    let home = kin.home().ok()?.p;
    let z = |theta: f64| kin.forward(&[theta; 3]).map_or(home.z, |pose| pose.p.z);
    let [low, high] = robot.geometry.joint_range;
    Some(RobotFacts {
        home: home.into(),
        wall_range: [z(low), z(high)],
        max_speed: robot.motion.max_speed,
    })
}

/// The delta-teleop front end.
pub struct DeltaApp {
    connection: Connection,
    snapshot: bool,
    backdrop: Backdrop,
    robot: Option<Robot>,
    state: Option<State>,
    /// The recent samples, for the plots.
    history: History,
    /// What the plot bar is set to: tab, window, paused.
    plots: plot::PlotView,
    controls: Controls,
    /// The claim on control and the server's notices, for this connection.
    session: Session,
    /// The replay timeline's slider.
    scrub: timeline::Scrub,
    /// The continuous jog (Shift + jog key, or a held jog button).
    continuous: ContinuousJog,
    note: Option<Note>,
    view: View3d,
    /// Whether the 3D view is drawn at all (off only to time the rest of the UI, in a bench).
    draw_3d: bool,
    /// How far behind the server the stream is taken in, and whether the traces flow.
    lag: StreamLag,
    /// State frames taken in, commands sent and step jogs among them, since the link came up.
    states_taken: u64,
    commands_sent: u64,
    jogs_sent: u64,
    /// The status last shown in the title and the page.
    shown: Option<PageStatus>,
    /// The state's age and the jog round trip, for the top bar.
    latency: Latency,
    /// Limit events and time limiting since the link came up.
    tally: LimitTally,
    /// Gamepads (live apps only).
    gamepads: Gamepads,
    /// The app's clock at the start of this frame, s.
    now: f64,
    /// A snapshot of a link that is down: the status and error it shows instead of "snapshot".
    shown_link: Option<(LinkStatus, String)>,
}

impl DeltaApp {
    /// The live app, talking to the server at `url` (`ws://host:port/ws`), presenting `token`
    /// where the server wants one (native; the browser carries the server's cookie).
    pub fn live(cc: &eframe::CreationContext<'_>, url: &str, token: Option<String>) -> Self {
        let ctx = cc.egui_ctx.clone();
        let connection = Connection::live_with_token(url, token, move || ctx.request_repaint());
        let mut app = Self::new(cc, connection, false);
        app.gamepads = Gamepads::start();
        app
    }

    /// The live app in the browser: like [`Self::live`], but when no server answers within
    /// [`crate::offline_demo::FALLBACK_AFTER_S`] it runs the offline demo instead.
    pub fn live_or_demo(cc: &eframe::CreationContext<'_>, url: &str) -> Self {
        let ctx = cc.egui_ctx.clone();
        let connection = Connection::live_or_demo(url, move || ctx.request_repaint());
        Self::new(cc, connection, false)
    }

    /// The offline demo: the robot simulated in the app, no server (`?demo`, `--demo`).
    pub fn demo(cc: &eframe::CreationContext<'_>) -> Self {
        Self::new(cc, Connection::demo(), false)
    }

    /// An app without a server, showing `robot` in `state`: for tests, which read what it would
    /// have sent with [`Self::sent`].
    pub fn offline(
        cc: &eframe::CreationContext<'_>,
        robot: &RobotDescription,
        state: Option<State>,
    ) -> Self {
        let mut app = Self::new(cc, Connection::offline(), false);
        app.set_robot(robot, "offline");
        if let Some(state) = state {
            app.take_state(state);
        }
        app
    }

    /// One still frame of `robot` in `state`: fixed camera, no server, the panel says "snapshot".
    /// The plots show `state` alone; [`Self::receive`] more states first for a history.
    pub fn snapshot(
        cc: &eframe::CreationContext<'_>,
        robot: &RobotDescription,
        state: State,
    ) -> Self {
        let mut app = Self::new(cc, Connection::offline(), true);
        app.set_robot(robot, "snapshot");
        app.take_state(state);
        app
    }

    /// One still frame of `robot` as the app shows it after its link dropped: no state, the link
    /// "disconnected, retrying" with `error`, for the golden image of that state.
    pub fn snapshot_disconnected(
        cc: &eframe::CreationContext<'_>,
        robot: &RobotDescription,
        error: &str,
    ) -> Self {
        let mut app = Self::new(cc, Connection::offline(), true);
        app.set_robot(robot, "sim");
        app.shown_link = Some((LinkStatus::Disconnected, error.to_owned()));
        app
    }

    fn new(cc: &eframe::CreationContext<'_>, connection: Connection, snapshot: bool) -> Self {
        cc.egui_ctx.set_theme(egui::Theme::Dark);
        // Circles as feathered polygons, not as pre-drawn discs scaled from the font atlas: the
        // atlas is sampled nearest (third_party/egui-wgpu/PATCH.md), right for text, which is
        // drawn texel for pixel, but not for a disc drawn larger than the atlas holds it.
        cc.egui_ctx
            .tessellation_options_mut(|o| o.prerasterized_discs = false);
        let gpu = cc
            .wgpu_render_state
            .as_ref()
            .inspect(|rs| renderer::install(rs))
            .is_some();
        if !gpu {
            log::warn!("no wgpu render state: the 3D view is disabled");
        }
        Self {
            connection,
            snapshot,
            backdrop: Backdrop::Cleared,
            robot: None,
            state: None,
            history: History::default(),
            plots: plot::PlotView::default(),
            controls: Controls::default(),
            session: Session::default(),
            scrub: timeline::Scrub::default(),
            continuous: ContinuousJog::default(),
            note: None,
            view: View3d::new(gpu, !snapshot),
            draw_3d: true,
            lag: StreamLag::default(),
            states_taken: 0,
            commands_sent: 0,
            jogs_sent: 0,
            shown: None,
            latency: Latency::default(),
            tally: LimitTally::default(),
            gamepads: Gamepads::default(),
            now: 0.0,
            shown_link: None,
        }
    }

    fn take_state(&mut self, state: State) {
        self.states_taken += 1;
        self.history.push(&state);
        self.tally.observe(&state);
        self.session.follow(&state);
        self.view.observe(&state);
        self.state = Some(state);
    }

    fn set_robot(&mut self, robot: &RobotDescription, driver: &str) {
        let model = RobotModel::new(robot);
        self.history.set_kinematics(Some(model.kin));
        self.controls.haptics.follow(&robot.haptics);
        self.continuous.set_deadman(robot.motion.deadman);
        // Reframe only for a different robot, so a reconnect keeps the view the person chose.
        if self
            .robot
            .as_ref()
            .is_none_or(|r| r.model.kin.geometry() != &robot.geometry)
        {
            self.view.frame(&model.kin);
        }
        self.robot = Some(Robot {
            name: robot.name.clone(),
            driver: driver.to_owned(),
            facts: facts(robot, &model.kin),
            model,
        });
    }

    /// Sends `command`, unless the session's lock holds it back (a key jog in a replay, say):
    /// then the note says why, as a greyed-out button would.
    fn send(&mut self, command: ClientMessage) {
        let kind = command.kind();
        if let Some(lock) = self.session.lock(self.state.as_ref())
            && !lock.permits(&command)
        {
            self.note = Some(Note {
                text: format!("{}: {kind} not sent", lock.reason()),
                is_error: true,
            });
            return;
        }
        self.session.sent(&command);
        let jog = matches!(command, ClientMessage::Jog(_));
        if jog {
            self.latency
                .jog_sent(self.now, self.state.as_ref().map(|s| s.target));
        }
        if self.connection.send(command) {
            self.commands_sent += 1;
            self.jogs_sent += u64::from(jog);
        } else {
            self.note = Some(Note {
                text: format!("not connected: {kind} not sent"),
                is_error: true,
            });
        }
    }

    /// Shows the link status in the window title (native) or the tab title (web), where
    /// end-to-end tests wait for `delta-teleop: connected`, and in the browser what the tests wait
    /// on next (see [`page`]).
    fn show_status(&mut self, ctx: &egui::Context) {
        if self.snapshot {
            return;
        }
        let status = PageStatus {
            link: self.connection.status(),
            states: self.states_taken,
            focused: ctx.input(|i| i.focused),
            sent: self.commands_sent,
            jogs: self.jogs_sent,
            lag_ms: (self.lag.lag() * 1e3).round() as u64,
            estop: self.state.as_ref().is_some_and(|s| s.estop),
            limiting: self.state.as_ref().is_some_and(|s| {
                s.joints
                    .iter()
                    .any(|j| crate::status::joint_look(j).limiting)
            }),
            target_z_um: self
                .state
                .as_ref()
                .map(|s| (s.target[2] * 1e6).round() as i64),
        };
        page::show(ctx, status, &mut self.shown);
    }

    /// Turns the full-rate traces off when the app falls behind its stream, and on again once it
    /// keeps up (see [`crate::lag`]).
    fn pace_traces(&mut self, now: f64) {
        let Some(enabled) = self.lag.switch(now) else {
            return;
        };
        self.send(ClientMessage::Traces(TracesRequest { enabled }));
        if !enabled {
            self.note = Some(Note {
                text: format!(
                    "this machine fell {:.1} s behind the stream: full-rate traces off until it \
                     keeps up",
                    self.lag.lag()
                ),
                is_error: false,
            });
        }
    }
}

impl eframe::App for DeltaApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        let now = ctx.input(|i| i.time);
        self.now = now;
        for incoming in self.connection.poll(now) {
            match incoming {
                Incoming::Status(status) => {
                    if status != LinkStatus::Connected {
                        // What we knew may be stale; the next hello and state replace it. The
                        // server let go of whatever this connection held.
                        self.state = None;
                        self.history.clear();
                        self.view.clear_trail();
                        self.session.disconnected();
                        self.lag = StreamLag::default();
                        self.states_taken = 0;
                        self.commands_sent = 0;
                        self.jogs_sent = 0;
                        self.latency = Latency::default();
                        self.tally = LimitTally::default();
                    }
                }
                Incoming::Message(message) => {
                    if let ServerMessage::State(state) = &*message {
                        self.lag.observe(now, state.t_ns);
                        self.latency.observe(state, now, latency::wall_clock_s());
                    }
                    self.receive(*message);
                }
                Incoming::Unreadable {
                    kind: Some(kind),
                    error,
                } if kind == "hello" => {
                    self.note = Some(Note {
                        text: format!("cannot read the server's hello: {error}"),
                        is_error: true,
                    });
                }
                Incoming::Unreadable { .. } => {}
            }
        }
        match self.connection.poll_in(now) {
            // The demo's loop runs on frames: in the browser, one per requestAnimationFrame.
            Some(wait) if wait <= 0.0 => ctx.request_repaint(),
            Some(wait) => ctx.request_repaint_after_secs(wait as f32 + 0.01),
            None => {}
        }
        self.pace_traces(now);
        self.show_status(ctx);
    }

    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        backdrop::clear_color(visuals)
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let now = ui.input(|i| i.time);
        backdrop::paint(ui.ctx(), self.backdrop);
        let panel = backdrop::panel_frame(ui.style());
        // First, before any widget can take Space as a click (see `topbar`).
        let mut commands = Vec::new();
        if !self.snapshot && topbar::estop_keys(ui.ctx()) {
            commands.push(ClientMessage::Estop);
        }
        commands.extend(jog::from_keys(ui.ctx(), self.controls.step_mm));
        let held_keys = jog::held_keys(ui.ctx());
        let lock = self.session.lock(self.state.as_ref());
        let (status, link_error) = match &self.shown_link {
            Some((status, error)) => (*status, Some(error.as_str())),
            None => (self.connection.status(), self.connection.last_error()),
        };
        let model = PanelModel {
            status,
            snapshot: self.snapshot && self.shown_link.is_none(),
            url: self.connection.url(),
            robot: self
                .robot
                .as_ref()
                .map(|r| (r.name.as_str(), r.driver.as_str())),
            facts: self.robot.as_ref().and_then(|r| r.facts.as_ref()),
            state: self.state.as_ref(),
            note: self.note.as_ref(),
            link_error,
            holder: self.session.holder(self.state.as_ref()),
            lock: lock.as_ref(),
            dropped: [self.session.dropped_frames(), self.session.lost_samples()],
            tally: self.state.as_ref().map(|_| &self.tally),
        };
        let bar = TopBar {
            status: model.status,
            snapshot: model.snapshot,
            can_reset: model.status.can_send() && lock.is_none(),
            state: self.state.as_ref(),
            latency: &self.latency,
        };
        egui::Panel::top("topbar")
            .resizable(false)
            .exact_size(topbar::HEIGHT)
            .frame(panel)
            .show(ui, |ui| topbar::show(ui, &bar, &mut commands));
        if model.status == LinkStatus::Demo {
            offline_demo::show_banner(ui);
        }
        let controls = &mut self.controls;
        egui::Panel::left("panel")
            .resizable(false)
            .exact_size(PANEL_WIDTH)
            .frame(panel)
            .show(ui, |ui| {
                egui::ScrollArea::vertical()
                    .show(ui, |ui| commands.extend(panel::show(ui, &model, controls)));
            });
        let [low, high] = plot::PANEL_HEIGHT_RANGE;
        egui::Panel::bottom("currents")
            .resizable(true)
            .default_size(plot::PANEL_HEIGHT)
            .size_range(low..=high)
            .frame(panel)
            .show(ui, |ui| {
                plot::show(ui, &self.history, self.state.as_ref(), &mut self.plots);
            });
        if let Some(replay) = self.state.as_ref().and_then(|s| s.replay.as_ref()) {
            // Added after the plots, so it sits above them.
            let can_send = model.status.can_send();
            // The replay's own controls stay live in a replay, unless someone else steers it.
            let held_by = lock
                .as_ref()
                .and_then(|l| l.held_by.as_deref())
                .map(session::held_by);
            let scrub = &mut self.scrub;
            let steer = egui::Panel::bottom("timeline")
                .resizable(false)
                .exact_size(timeline::HEIGHT)
                .frame(panel)
                .show(ui, |ui| {
                    timeline::show(
                        ui,
                        replay,
                        can_send && held_by.is_none(),
                        held_by.as_deref(),
                        scrub,
                    )
                })
                .inner;
            commands.extend(steer);
        }
        let robot = self.robot.as_ref().map(|r| &r.model);
        let view = &mut self.view;
        view.set_pushable(lock.is_none());
        let state = self.state.as_ref();
        let draw_3d = self.draw_3d;
        let pushes = egui::CentralPanel::no_frame()
            .show(ui, |ui| {
                if draw_3d {
                    view.show(ui, robot, state)
                } else {
                    Vec::new()
                }
            })
            .inner;
        commands.extend(pushes);
        let locked = lock.is_some();
        commands.extend(self.continuous_jog(ui.ctx(), held_keys, now, locked));
        for command in commands {
            self.send(command);
        }
        // Again after this frame's commands, so the page says at once that a key press was sent.
        self.show_status(ui.ctx());
    }
}

impl DeltaApp {
    /// The continuous jog's command this frame, if one is due: the held jog keys (with Shift)
    /// and held jog buttons together, at the panel's speed. While moving, the app wakes itself
    /// for the next refresh, as a held key sends no events of its own.
    fn continuous_jog(
        &mut self,
        ctx: &egui::Context,
        held_keys: [bool; 6],
        now: f64,
        locked: bool,
    ) -> Option<ClientMessage> {
        let buttons = self.controls.held_buttons;
        let held = std::array::from_fn(|i| held_keys[i] || buttons[i]);
        let speed = self.controls.jog_speed_mm_s;
        let pad = self.gamepads.poll();
        if pad.is_some() {
            // A pad sends no events: look at it again soon.
            ctx.request_repaint_after_secs(0.05);
        }
        let from_pad = pad.map_or([0.0; 3], |p| gamepad::velocity(&p, speed));
        // Locked (a replay, another operator): nothing to hold, and a jog under way stops.
        let wanted = if self.snapshot || locked {
            [0.0; 3]
        } else if from_pad != [0.0; 3] {
            from_pad
        } else {
            jog::velocity(&held, speed)
        };
        let command = self.continuous.update(wanted, now);
        if let Some(wait) = self.continuous.due_in(now) {
            ctx.request_repaint_after_secs(wait as f32);
        }
        command
    }
}

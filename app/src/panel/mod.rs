//! The side panel (the e-stop is in the top bar, [`topbar`], which never scrolls away): link and
//! what the robot is doing at the top, then the controls in collapsing sections. It shows what it
//! is given and returns the commands the person asked for; sending them is the app's business.
//!
//! Units: the protocol is SI; the panel shows millimetres, degrees, amperes, newtons and N/mm.
//!
//! - [`readouts`]: positions, the joint table with its status badges, the drive table;
//! - [`topbar`]: the bar across the top: E-STOP, Reset, link, latency, alerts;
//! - [`motion`]: the Jog and Push sections; [`trajectory`]: the Trajectory section;
//! - [`control`]: the Control section (mode, current limit, gains); [`gains`]: the gains fields;
//! - [`operator`]: who holds control, `Take control` and `Release control`;
//! - [`wall`]: the Wall section;
//! - [`synced`]: fields that follow the server's value until the person edits them.

pub mod control;
pub mod gains;
pub mod motion;
pub mod operator;
pub mod readouts;
pub mod synced;
pub mod topbar;
pub mod trajectory;
pub mod wall;

use delta_core::driver::{LinkQuality, Startup};
use delta_core::protocol::{ClientMessage, CommandKind, Fault, State};
use egui::{Button, CollapsingHeader, Color32, Grid, Response, RichText, Ui};

use crate::connection::LinkStatus;
use crate::jog;
use crate::session::{self, Holder, Lock};
pub use crate::status::status_label;
use crate::status::{AMBER, GREEN, RED};
use synced::Synced;

/// What the panel shows.
pub struct PanelModel<'a> {
    /// The link's status.
    pub status: LinkStatus,
    /// True when rendering a snapshot (no server at all).
    pub snapshot: bool,
    /// The server URL, when live.
    pub url: Option<&'a str>,
    /// The robot's name and the server's driver, once known.
    pub robot: Option<(&'a str, &'a str)>,
    /// What the panel needs to know of the robot, once known.
    pub facts: Option<&'a RobotFacts>,
    /// The latest state, once known.
    pub state: Option<&'a State>,
    /// The outcome of the last command, for people.
    pub note: Option<&'a Note>,
    /// Why the link last failed, while it is down.
    pub link_error: Option<&'a str>,
    /// Who holds control.
    pub holder: Holder<'a>,
    /// What holds the motion controls back, if anything.
    pub lock: Option<&'a Lock>,
    /// State frames the server dropped for this connection, and trace samples lost, in all.
    pub dropped: [u64; 2],
    /// Limit events and time limiting since the link came up.
    pub tally: Option<&'a crate::tally::LimitTally>,
}

/// What the panel needs to know of the robot: where home is (wall heights are shown from it),
/// the heights a wall may have and the speed limit (the fields' ranges).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotFacts {
    /// The home position, m.
    pub home: [f64; 3],
    /// The lowest and highest wall the server accepts: the platform's range along Z, m.
    pub wall_range: [f64; 2],
    /// The fastest setpoint speed, m/s.
    pub max_speed: f64,
}

/// What the person has set in the panel, kept between frames.
#[derive(Debug, Clone, PartialEq)]
pub struct Controls {
    /// The selected jog step, mm.
    pub step_mm: f64,
    /// The force the `Push` button sends, N, robot frame.
    pub push_n: [f64; 3],
    /// Continuous jog speed, mm/s.
    pub jog_speed_mm_s: f64,
    /// The jog buttons move while held instead of stepping once per click.
    pub hold_to_move: bool,
    /// The jog buttons held down this frame, in [`jog::DIRECTIONS`] order (the panel sets this
    /// every frame; only while `hold_to_move`).
    pub held_buttons: [bool; 6],
    /// The current limit's margin, A.
    pub margin_a: Synced<f64>,
    /// The Wall section's fields.
    pub wall: wall::WallFields,
    /// The haptic modes' parameters.
    pub haptics: control::HapticFields,
    /// The circle trajectory's radius, mm.
    pub circle_radius_mm: f64,
    /// The circle trajectory's period, s.
    pub circle_period_s: f64,
    /// The name `Take control` claims with.
    pub operator_name: String,
    /// The gains fields.
    pub gains: gains::GainsFields,
    /// The Trajectory section's line and waypoints.
    pub trajectory: trajectory::TrajectoryFields,
    /// The server's last refusal, and of which kind of command, until that kind is accepted:
    /// the section that sent it shows it.
    pub refusal: Option<(CommandKind, String)>,
}

impl Default for Controls {
    fn default() -> Self {
        Self {
            step_mm: jog::DEFAULT_STEP_MM,
            push_n: [0.0; 3],
            jog_speed_mm_s: jog::DEFAULT_SPEED_MM_S,
            hold_to_move: false,
            held_buttons: [false; 6],
            margin_a: Synced::new(0.3),
            wall: wall::WallFields::default(),
            haptics: control::HapticFields::default(),
            circle_radius_mm: trajectory::CIRCLE_RADIUS_MM,
            circle_period_s: trajectory::CIRCLE_PERIOD_S,
            operator_name: session::DEFAULT_NAME.to_owned(),
            gains: gains::GainsFields::default(),
            trajectory: trajectory::TrajectoryFields::default(),
            refusal: None,
        }
    }
}

impl Controls {
    /// Takes the server's values into the fields that show them, where they changed.
    pub fn follow(&mut self, state: &State, facts: Option<&RobotFacts>) {
        self.margin_a.follow(state.compliance.margin);
        self.wall.follow(&state.wall, facts);
    }

    /// The server refused a `command` for `why`: the fields it came from show the server's
    /// values again, and the section shows why.
    pub fn refused(&mut self, command: CommandKind, why: &str) {
        match command {
            CommandKind::Compliance => self.margin_a.forget(),
            CommandKind::Wall => self.wall.forget(),
            CommandKind::Gains => self.gains.forget(),
            _ => {}
        }
        self.refusal = Some((command, why.to_owned()));
    }

    /// The server accepted a `command`: an earlier refusal of its kind is over.
    pub fn accepted(&mut self, command: CommandKind) {
        if self
            .refusal
            .as_ref()
            .is_some_and(|(kind, _)| *kind == command)
        {
            self.refusal = None;
        }
    }

    /// Why the server last refused a command of `kind`, while it stands.
    pub fn refusal_of(&self, kind: CommandKind) -> Option<&str> {
        self.refusal
            .as_ref()
            .filter(|(k, _)| *k == kind)
            .map(|(_, why)| why.as_str())
    }
}

/// The outcome of the last command or a notice from the server.
#[derive(Debug, Clone, PartialEq)]
pub struct Note {
    /// What happened.
    pub text: String,
    /// True when something was refused or could not be sent.
    pub is_error: bool,
}

/// Draws the panel into `ui`; `controls` are what the person set, which the panel's fields
/// change. Returns the commands to send, in the order they were asked for.
pub fn show(ui: &mut Ui, model: &PanelModel<'_>, controls: &mut Controls) -> Vec<ClientMessage> {
    let mut commands = Vec::new();
    controls.held_buttons = [false; 6];
    if let Some(state) = model.state {
        controls.follow(state, model.facts);
    }
    ui.heading("delta-teleop");
    link(ui, model);
    let can_send = model.status.can_send();
    operator::show(ui, can_send, model, controls, &mut commands);
    ui.separator();
    match model.state {
        Some(state) => {
            readouts::positions(ui, state);
            ui.add_space(6.0);
            readouts::joints(ui, state);
            if let Some(tally) = model.tally {
                hint(ui, &tally.summary());
            }
            ui.add_space(6.0);
            readouts::drive(ui, state);
            alarms(ui, state);
        }
        None => {
            ui.label(RichText::new("no state yet").color(Color32::GRAY));
        }
    }
    ui.add_space(6.0);
    // Motion controls are greyed out, not hidden, while locked: the panel keeps its shape, and
    // the reason shows right under them.
    let can_move = can_send && model.lock.is_none();
    actions(ui, can_move, &mut commands);
    if let Some(lock) = model.lock {
        ui.label(RichText::new(lock.reason()).color(AMBER).strong());
    }
    if let Some(note) = model.note {
        let colour = if note.is_error { RED } else { Color32::GRAY };
        ui.label(RichText::new(&note.text).color(colour));
    }
    ui.separator();
    let cmds = &mut commands;
    section(ui, "Jog", true, |ui| {
        motion::jogging(ui, can_move, model, controls, cmds);
    });
    section(ui, "Push", false, |ui| {
        motion::pushing(ui, can_move, model, controls, cmds);
    });
    section(ui, "Control", false, |ui| {
        control::show(ui, can_move, model, controls, cmds);
    });
    section(ui, "Wall", false, |ui| {
        wall::show(ui, can_move, model, controls, cmds);
    });
    section(ui, "Trajectory", false, |ui| {
        trajectory::show(ui, can_move, model, controls, cmds);
    });
    commands
}

/// A collapsing section of the panel, open at start when `open`. Closed sections draw nothing,
/// so what they hold is neither shown nor sent.
fn section(ui: &mut Ui, title: &str, open: bool, body: impl FnOnce(&mut Ui)) {
    CollapsingHeader::new(RichText::new(title).strong())
        .id_salt(title)
        .default_open(open)
        .show(ui, body);
}

/// Beside the connection: the board's start-up step until it is ready, and the serial link's
/// quality (the simulator has neither, so its panel is unchanged).
fn board(ui: &mut Ui, state: &State) {
    if state.startup != Startup::Ready {
        ui.label("Start-up");
        ui.label(RichText::new(state.startup.name()).color(AMBER).strong())
            .on_hover_text("The board is starting up: motion waits until it is ready");
        ui.end_row();
    }
    if let Some(quality) = &state.link {
        ui.label("Board link");
        let colour = if quality.degraded { AMBER } else { GREEN };
        ui.label(RichText::new(board_link(quality)).color(colour))
            .on_hover_text(
                "Telemetry per second of the board's clock, frames dropped (bad CRC, other), \
                 reconnections; GET /api/metrics has the rest",
            );
        ui.end_row();
    }
}

/// The serial link's quality in a line.
fn board_link(q: &LinkQuality) -> String {
    format!(
        "{:.0} Hz, {} CRC errors, {} dropped, {} reconnects",
        q.telemetry_hz, q.crc_errors, q.dropped, q.reconnects
    )
}

/// The link, and what the controller is doing in a word each: mode, limit, wall, trajectory.
fn link(ui: &mut Ui, model: &PanelModel<'_>) {
    Grid::new("link").num_columns(2).show(ui, |ui| {
        ui.label("Link");
        let (text, colour) = match (model.snapshot, model.status) {
            (true, _) => ("snapshot", Color32::GRAY),
            (false, LinkStatus::Connected) => ("connected", GREEN),
            (false, LinkStatus::Connecting) => ("connecting", AMBER),
            (false, LinkStatus::Disconnected) => ("disconnected, retrying", RED),
            (false, LinkStatus::Offline) => ("offline", Color32::GRAY),
            (false, LinkStatus::Demo) => ("offline demo (simulated here)", AMBER),
        };
        ui.label(RichText::new(text).color(colour).strong());
        ui.end_row();
        if let Some(state) = model.state {
            board(ui, state);
        }
        if let Some(url) = model.url {
            ui.label("Server");
            ui.label(url);
            ui.end_row();
        }
        if let Some((robot, driver)) = model.robot {
            ui.label("Robot");
            ui.label(format!("{robot} ({driver})"));
            ui.end_row();
        }
        if let Some(text) = dropped(model.dropped) {
            ui.label("Stream");
            ui.label(RichText::new(text).color(AMBER))
                .on_hover_text("The link is too slow for the stream: the server skipped these");
            ui.end_row();
        }
        if let Some(state) = model.state {
            ui.label("Mode");
            ui.label(RichText::new(state.mode.name()).strong());
            ui.end_row();
            ui.label("Limit");
            ui.label(control::limit_summary(state));
            ui.end_row();
            ui.label("Wall");
            ui.label(wall::summary(&state.wall, model.facts));
            ui.end_row();
            ui.label("Trajectory");
            ui.label(trajectory::summary(state));
            ui.end_row();
            // Only while pushed: a push changes every current, so say so where it is seen.
            if let Some(magnitude) = motion::push_magnitude(state) {
                ui.label("Push force");
                ui.label(RichText::new(format!("{magnitude:.2} N")).color(AMBER));
                ui.end_row();
            }
        }
    });
    // Below the grid, where a long message can wrap within the panel.
    if let Some(error) = model.link_error {
        ui.label(RichText::new(link_error(error)).color(RED));
    }
}

/// "dropped 12 frames", "lost 30 trace samples", both, or nothing while nothing was lost.
fn dropped([frames, samples]: [u64; 2]) -> Option<String> {
    let mut parts = Vec::new();
    if frames > 0 {
        parts.push(format!("dropped {frames} frame{}", plural(frames)));
    }
    if samples > 0 {
        parts.push(format!("lost {samples} trace sample{}", plural(samples)));
    }
    (!parts.is_empty()).then(|| parts.join(", "))
}

fn plural(n: u64) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// The link's last error, with what to do about the one people meet most: a missing token.
fn link_error(error: &str) -> String {
    if !error.contains("401") {
        return error.to_owned();
    }
    let fix = if cfg!(target_arch = "wasm32") {
        "open the page once as /?token=TOKEN"
    } else {
        "start with --token TOKEN or set DELTA_TOKEN"
    };
    format!("{error}: the server wants a token ({fix})")
}

/// "Fault (driver_timeout): driver did not answer within 5 ms", with the joint (1-3, as the panel
/// numbers them) where the fault is one joint's.
pub fn fault_text(fault: &Fault) -> String {
    let joint = fault
        .joint
        .map(|j| format!(", joint {}", j + 1))
        .unwrap_or_default();
    format!("Fault ({}{joint}): {}", fault.kind, fault.message)
}

fn alarms(ui: &mut Ui, state: &State) {
    if state.estop {
        ui.add_space(4.0);
        ui.label(
            RichText::new("E-STOP LATCHED: coils unpowered, Reset to resume")
                .color(RED)
                .strong(),
        );
    }
    if let Some(fault) = &state.fault {
        ui.add_space(4.0);
        ui.label(RichText::new(fault_text(fault)).color(RED).strong());
    }
}

fn actions(ui: &mut Ui, enabled: bool, commands: &mut Vec<ClientMessage>) {
    // E-STOP and Reset are in the top bar ([`topbar`]), always in view.
    let size = egui::vec2(72.0, 28.0);
    if ui
        .add_enabled(enabled, Button::new("Home").min_size(size))
        .on_hover_text("Target the home pose")
        .clicked()
    {
        commands.push(ClientMessage::Home);
    }
}

/// True when the person has finished changing a field: a drag let go, or a change made without
/// dragging (typed and confirmed, arrow keys, a screen reader). Fields send then, not on every
/// frame of a drag, so a drag is one command and the server sees no half-way values.
pub fn committed(response: &Response) -> bool {
    response.drag_stopped() || (response.changed() && !response.dragged())
}

/// A small grey line of explanation.
pub fn hint(ui: &mut Ui, text: &str) {
    ui.label(RichText::new(text).small().color(Color32::GRAY));
}

/// `value` with `decimals` places, without a "-0.000" for values that round to zero, and with a
/// leading space for positive values so columns of mixed signs line up in a monospace font.
pub fn fixed(value: f64, decimals: usize) -> String {
    if !value.is_finite() {
        return format!("{value}");
    }
    let text = format!("{value:.decimals$}");
    let zero = text
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.');
    if zero || !text.starts_with('-') {
        format!(" {}", text.trim_start_matches('-'))
    } else {
        text
    }
}

#[cfg(test)]
mod tests {
    use super::{dropped, fixed, link_error};

    #[test]
    fn losses_and_link_errors_read_plainly() {
        assert_eq!(dropped([0, 0]), None);
        assert_eq!(dropped([12, 0]).as_deref(), Some("dropped 12 frames"));
        assert_eq!(
            dropped([1, 30]).as_deref(),
            Some("dropped 1 frame, lost 30 trace samples")
        );
        assert!(link_error("Connect: HTTP error: 401 Unauthorized").contains("--token"));
        assert_eq!(link_error("Connection refused"), "Connection refused");
    }

    #[test]
    fn fixed_has_no_negative_zero() {
        assert_eq!(fixed(-1e-9, 3), " 0.000");
        assert_eq!(fixed(-1.5, 1), "-1.5");
        assert_eq!(fixed(160.0, 3), " 160.000");
        assert_eq!(fixed(f64::NAN, 3), "NaN");
    }
}

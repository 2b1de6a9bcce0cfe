//! What the app knows of its session with the server beyond the state: whether it holds control,
//! how many frames the server dropped for it, and what may be sent now.
//!
//! The server has one operator at a time. While someone else holds control it refuses their
//! commands ("control is held by NAME"), and a replay refuses every motion command, so the app
//! greys those controls out with the reason beside them instead of sending commands that can only
//! bounce. The e-stop is never held back (the server takes it from its own machine whoever holds
//! control, and the app cannot tell whether it runs there), nor is anything that only stops
//! motion.
//!
//! Whether the app holds control comes from the server's answers, not from names: a name is not
//! unique (two people may both be "operator"), but an acknowledged claim on this connection is.
//! The server keeps a WebSocket operator until it releases or disconnects, so the claim lasts until
//! it is released or the link drops. State frames run a little behind the acknowledgements (one
//! made just before a claim or release may arrive just after), so for a moment after either the
//! app believes its own answer over the frames.

use delta_core::protocol::{ClientMessage, CommandKind, Push, State, TrajectoryRequest};

/// The most characters of a name the server keeps.
pub const MAX_NAME_CHARS: usize = 64;
/// The name the control row offers at start.
pub const DEFAULT_NAME: &str = "operator";
/// State frames after a release that may still name this app as the operator (half a second at
/// the default 60 Hz): the server took the release, the frames had not caught up.
const STALE_FRAMES: u32 = 30;

/// Who holds control, as the app sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Holder<'a> {
    /// Nobody: any client may command the robot.
    Nobody,
    /// This app.
    You,
    /// Someone else, by the name they claimed with.
    Other(&'a str),
}

impl Holder<'_> {
    /// "control: nobody", "control: you", "control: alice".
    pub fn summary(&self) -> String {
        match self {
            Holder::Nobody => "control: nobody".to_owned(),
            Holder::You => "control: you".to_owned(),
            Holder::Other(name) => format!("control: {name}"),
        }
    }
}

/// Why motion commands are held back: a replay, someone else holding control, or both.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Lock {
    /// The server replays a recording: nothing moves the robot.
    pub replay: bool,
    /// Who else holds control, if anyone.
    pub held_by: Option<String>,
}

impl Lock {
    /// The reason, for people: "replay: read-only" (which says it all for the motion controls),
    /// or "control is held by alice".
    pub fn reason(&self) -> String {
        match (&self.held_by, self.replay) {
            (_, true) | (None, false) => "replay: read-only".to_owned(),
            (Some(name), false) => held_by(name),
        }
    }

    /// Whether `command` may still be sent: the e-stop, claiming and releasing, traces, anything
    /// that only stops motion, and the replay's own controls unless someone else holds control.
    pub fn permits(&self, command: &ClientMessage) -> bool {
        match command {
            ClientMessage::Estop
            | ClientMessage::Claim(_)
            | ClientMessage::Release
            | ClientMessage::Traces(_) => true,
            ClientMessage::Replay(_) => self.held_by.is_none(),
            other => stops(other),
        }
    }
}

/// "control is held by alice".
pub fn held_by(name: &str) -> String {
    format!("control is held by {name}")
}

/// True for commands that only stop motion: a zero continuous jog, a zero push, a trajectory stop.
/// Sending these costs nothing, and holding one back could leave something moving.
fn stops(command: &ClientMessage) -> bool {
    match command {
        ClientMessage::JogVelocity(v) => [v.vx, v.vy, v.vz] == [0.0; 3],
        ClientMessage::Push(p) => *p == Push::default(),
        ClientMessage::Trajectory(TrajectoryRequest::Stop) => true,
        _ => false,
    }
}

/// Where this app's claim stands.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
enum Claim {
    /// Not claimed (or released).
    #[default]
    None,
    /// Claim sent, no answer yet.
    Asked,
    /// The server acknowledged the claim.
    Held,
    /// Released; the next few frames may still name this app.
    Released {
        /// Frames still to be taken as stale.
        frames_left: u32,
    },
}

/// The claim the control row sends for `name`: trimmed; none when blank (the server then names
/// the client after its address).
pub fn claim(name: &str) -> ClientMessage {
    ClientMessage::Claim(delta_core::protocol::Claim {
        name: server_name(name),
    })
}

/// The session: the claim and the server's notices.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Session {
    claim: Claim,
    /// The name the last claim was sent with, as the server keeps it (trimmed, shortened).
    claimed_as: Option<String>,
    /// State frames the server dropped for this connection, in all.
    dropped_frames: u64,
    /// Trace samples lost on this connection, in all.
    lost_samples: u64,
}

impl Session {
    /// A command went out: a claim now waits for its answer, a release is taken as done.
    pub fn sent(&mut self, command: &ClientMessage) {
        match command {
            ClientMessage::Claim(claim) => {
                self.claim = Claim::Asked;
                self.claimed_as = claim.name.as_deref().and_then(server_name);
            }
            ClientMessage::Release => self.release(),
            _ => {}
        }
    }

    fn release(&mut self) {
        if matches!(self.claim, Claim::Asked | Claim::Held) {
            self.claim = Claim::Released {
                frames_left: STALE_FRAMES,
            };
        }
    }

    /// The server accepted `command`.
    pub fn accepted(&mut self, command: CommandKind) {
        match command {
            CommandKind::Claim => self.claim = Claim::Held,
            CommandKind::Release => self.release(),
            _ => {}
        }
    }

    /// The server refused `command`.
    pub fn refused(&mut self, command: CommandKind) {
        if command == CommandKind::Claim && self.claim == Claim::Asked {
            self.claim = Claim::None;
        }
    }

    /// A state arrived. Someone else named as operator means the claim is gone (it cannot be
    /// while this connection holds control, but a server restart behind a proxy could).
    /// Nobody named is not taken as a loss: a frame made just before the claim may arrive after
    /// its acknowledgement.
    /// After a release, a frame naming someone else (or nobody) ends the wait for stale frames.
    pub fn follow(&mut self, state: &State) {
        let names_me = self.names_me(state.operator.as_deref());
        match &mut self.claim {
            Claim::Held => {
                if let (Some(operator), Some(mine)) = (&state.operator, &self.claimed_as)
                    && operator != mine
                {
                    self.claim = Claim::None;
                }
            }
            Claim::Released { frames_left } => {
                if *frames_left == 0 || !names_me {
                    self.claim = Claim::None;
                } else {
                    *frames_left -= 1;
                }
            }
            Claim::None | Claim::Asked => {}
        }
    }

    /// Whether `operator` may be this app: its claimed name, or any name when it claimed without
    /// one (the server then made one up).
    fn names_me(&self, operator: Option<&str>) -> bool {
        match (operator, &self.claimed_as) {
            (Some(operator), Some(mine)) => operator == mine,
            (Some(_), None) => true,
            (None, _) => false,
        }
    }

    /// The link dropped: the server has let go of whatever this connection held.
    pub fn disconnected(&mut self) {
        self.claim = Claim::None;
        self.claimed_as = None;
        self.dropped_frames = 0;
        self.lost_samples = 0;
    }

    /// The server dropped frames for this connection; `total` is its count for the connection.
    pub fn dropped(&mut self, frames: u64, total: u64) {
        self.dropped_frames = total.max(self.dropped_frames.saturating_add(frames));
    }

    /// Trace samples were lost.
    pub fn lost(&mut self, samples: u64) {
        self.lost_samples = self.lost_samples.saturating_add(samples);
    }

    /// State frames dropped on this connection, in all.
    pub fn dropped_frames(&self) -> u64 {
        self.dropped_frames
    }

    /// Trace samples lost on this connection, in all.
    pub fn lost_samples(&self) -> u64 {
        self.lost_samples
    }

    /// True while a claim is waiting for its answer.
    pub fn asking(&self) -> bool {
        self.claim == Claim::Asked
    }

    /// Who holds control, given the `state`'s operator.
    pub fn holder<'a>(&self, state: Option<&'a State>) -> Holder<'a> {
        let operator = state.and_then(|s| s.operator.as_deref());
        match operator {
            Some(_) if self.claim == Claim::Held => Holder::You,
            // Released: a frame from before the release.
            Some(_) if matches!(self.claim, Claim::Released { .. }) && self.names_me(operator) => {
                Holder::Nobody
            }
            Some(name) => Holder::Other(name),
            // Acknowledged, and the frames have not caught up yet.
            None if self.claim == Claim::Held => Holder::You,
            None => Holder::Nobody,
        }
    }

    /// What holds motion commands back now, if anything.
    pub fn lock(&self, state: Option<&State>) -> Option<Lock> {
        let replay = state.is_some_and(|s| s.replay.is_some());
        let held_by = match self.holder(state) {
            Holder::Other(name) => Some(name.to_owned()),
            Holder::Nobody | Holder::You => None,
        };
        (replay || held_by.is_some()).then_some(Lock { replay, held_by })
    }
}

/// `name` as the server keeps it: trimmed, at most [`MAX_NAME_CHARS`]; none when blank.
fn server_name(name: &str) -> Option<String> {
    let name = name.trim();
    (!name.is_empty()).then(|| name.chars().take(MAX_NAME_CHARS).collect())
}

#[cfg(test)]
mod tests {
    use delta_core::protocol::{JogVelocity, ReplayControl, ReplayStatus};

    use super::*;

    fn with_operator(name: Option<&str>) -> State {
        State {
            operator: name.map(str::to_owned),
            ..State::default()
        }
    }

    #[test]
    fn control_is_yours_from_the_ack_until_release_or_disconnect() {
        let mut s = Session::default();
        let claim = claim("  alice  ");
        assert_eq!(
            claim,
            ClientMessage::Claim(delta_core::protocol::Claim {
                name: Some("alice".into())
            })
        );
        s.sent(&claim);
        assert!(s.asking());
        let nobody = with_operator(None);
        assert_eq!(s.holder(Some(&nobody)), Holder::Nobody);
        s.accepted(CommandKind::Claim);
        assert_eq!(s.holder(Some(&nobody)), Holder::You, "frames lag the ack");
        let alice = with_operator(Some("alice"));
        s.follow(&alice);
        assert_eq!(s.holder(Some(&alice)), Holder::You);
        assert_eq!(s.lock(Some(&alice)), None);
        s.disconnected();
        assert_eq!(s.holder(Some(&alice)), Holder::Other("alice"));
        assert_eq!(
            s.lock(Some(&alice)).map(|l| l.reason()),
            Some("control is held by alice".into())
        );
    }

    #[test]
    fn frames_from_before_a_release_do_not_lock_the_panel() {
        let mut s = Session::default();
        s.sent(&claim("alice"));
        s.accepted(CommandKind::Claim);
        let alice = with_operator(Some("alice"));
        s.sent(&ClientMessage::Release);
        s.follow(&alice);
        assert_eq!(s.holder(Some(&alice)), Holder::Nobody, "a stale frame");
        assert_eq!(s.lock(Some(&alice)), None);
        s.accepted(CommandKind::Release);
        s.follow(&with_operator(None));
        // From now on "alice" is someone else who claimed with the same name.
        s.follow(&alice);
        assert_eq!(s.holder(Some(&alice)), Holder::Other("alice"));
        // And the wait for stale frames is bounded.
        let mut s = Session::default();
        s.sent(&claim("alice"));
        s.accepted(CommandKind::Claim);
        s.sent(&ClientMessage::Release);
        for _ in 0..=STALE_FRAMES {
            s.follow(&alice);
        }
        assert_eq!(s.holder(Some(&alice)), Holder::Other("alice"));
    }

    #[test]
    fn a_refused_claim_or_another_operator_is_not_yours() {
        let mut s = Session::default();
        s.sent(&claim(DEFAULT_NAME));
        s.refused(CommandKind::Claim);
        assert!(!s.asking());
        s.sent(&claim(DEFAULT_NAME));
        s.accepted(CommandKind::Claim);
        s.follow(&with_operator(Some("bob")));
        assert_eq!(
            s.holder(Some(&with_operator(Some("bob")))),
            Holder::Other("bob")
        );
        assert_eq!(
            claim(" "),
            ClientMessage::Claim(delta_core::protocol::Claim { name: None })
        );
        let long = "x".repeat(100);
        assert_eq!(server_name(&long).map(|n| n.len()), Some(MAX_NAME_CHARS));
    }

    #[test]
    fn locks_hold_back_motion_but_never_the_estop_or_a_stop() {
        let replay = Lock {
            replay: true,
            held_by: None,
        };
        let held = Lock {
            replay: false,
            held_by: Some("bob".into()),
        };
        let both = Lock {
            replay: true,
            held_by: Some("bob".into()),
        };
        let pause = ClientMessage::Replay(ReplayControl::Pause);
        for lock in [&replay, &held, &both] {
            assert!(lock.permits(&ClientMessage::Estop));
            assert!(lock.permits(&ClientMessage::Release));
            assert!(lock.permits(&ClientMessage::JogVelocity(JogVelocity::default())));
            assert!(lock.permits(&ClientMessage::Trajectory(TrajectoryRequest::Stop)));
            assert!(!lock.permits(&ClientMessage::Home));
            assert!(!lock.permits(&ClientMessage::JogVelocity(JogVelocity {
                vx: 0.01,
                ..JogVelocity::default()
            })));
        }
        assert!(replay.permits(&pause));
        assert!(!both.permits(&pause), "bob steers the replay");
        assert_eq!(both.reason(), "replay: read-only");
        assert_eq!(held.reason(), "control is held by bob");
        let mut state = State {
            replay: Some(ReplayStatus::default()),
            ..State::default()
        };
        assert_eq!(Session::default().lock(Some(&state)), Some(replay));
        state.operator = Some("bob".into());
        assert_eq!(Session::default().lock(Some(&state)), Some(both));
        assert_eq!(Session::default().lock(None), None);
    }

    #[test]
    fn dropped_frames_count_up_and_reset_with_the_link() {
        let mut s = Session::default();
        s.dropped(3, 3);
        s.dropped(2, 5);
        s.dropped(u64::MAX, 1);
        assert_eq!(s.dropped_frames(), u64::MAX);
        s.lost(7);
        s.disconnected();
        assert_eq!((s.dropped_frames(), s.lost_samples()), (0, 0));
    }
}

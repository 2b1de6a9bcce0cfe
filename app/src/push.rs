//! Pushing the platform, as protocol commands: the push panel's force, and a push "by hand" with
//! shift+drag on the 3D view. Newtons in the UI and on the wire alike; zeros release the push.
//!
//! Only the simulator can be pushed; any other driver refuses (409) and the panel's note says so.

use delta_core::protocol::{ClientMessage, Push};
use nalgebra::Vector3;

/// Pushes weaker than this count as none: no arrow on the platform, no push in the panel, N.
pub const MIN_FORCE_N: f64 = 0.01;
/// The push panel's range per axis, ±N (the server allows up to
/// [`MAX_PUSH_FORCE`](delta_core::limits::MAX_PUSH_FORCE) in all).
pub const PANEL_RANGE_N: f64 = 10.0;
/// The push panel's step, N.
pub const PANEL_STEP_N: f64 = 0.1;
/// Newtons per point of shift+drag: a 200-point drag pushes with 10 N.
pub const HAND_N_PER_POINT: f64 = 0.05;
/// The strongest push by hand, N: as strong as the panel goes, well under the server's limit.
pub const HAND_MAX_N: f64 = 10.0;
/// The least change of a push by hand worth a new command, N.
const HAND_RESOLUTION_N: f64 = 0.05;
/// The least time between commands of a push by hand, s: twenty a second follows the hand
/// smoothly without flooding the link with a command per frame.
const HAND_INTERVAL_S: f64 = 0.05;

/// The command that holds `force` (N, robot frame) on the platform.
pub fn push(force: [f64; 3]) -> ClientMessage {
    let [fx, fy, fz] = force;
    ClientMessage::Push(Push { fx, fy, fz })
}

/// The command that releases the platform.
pub fn release() -> ClientMessage {
    push([0.0; 3])
}

/// The push for a shift+drag of `(dx, dy)` points from where it started (screen y down), on a
/// view whose screen axes are `right` and `up` in the robot frame: the platform is pushed the way
/// the hand moves, in the plane of the screen, [`HAND_N_PER_POINT`] per point, at most
/// [`HAND_MAX_N`], rounded to 0.01 N. Nonsense input pushes with nothing.
pub fn hand_force(right: Vector3<f32>, up: Vector3<f32>, dx: f32, dy: f32) -> [f64; 3] {
    let along = (dx * right - dy * up).cast::<f64>() * HAND_N_PER_POINT;
    let magnitude = along.norm();
    if !magnitude.is_finite() {
        return [0.0; 3];
    }
    let force = if magnitude > HAND_MAX_N {
        along * (HAND_MAX_N / magnitude)
    } else {
        along
    };
    force.map(|f| (f * 100.0).round() / 100.0 + 0.0).into()
}

/// A push by hand in progress: what was last sent and when, so the drag sends a command only
/// when the force has changed enough and not more often than every [`HAND_INTERVAL_S`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HandPush {
    /// The force the hand asks for now, N.
    wanted: [f64; 3],
    /// The force last sent and when (app time, s); none yet at the start.
    sent: Option<([f64; 3], f64)>,
}

impl HandPush {
    /// The force the hand asks for now, N.
    pub fn force(&self) -> [f64; 3] {
        self.wanted
    }

    /// Takes the hand's force at time `now` (s) and returns the command to send, if one is due.
    pub fn update(&mut self, force: [f64; 3], now: f64) -> Option<ClientMessage> {
        self.wanted = force;
        if !self.changed() || self.due_in(now).is_some_and(|wait| wait > 0.0) {
            return None;
        }
        self.sent = Some((force, now));
        Some(push(force))
    }

    /// Seconds until a change held back by the rate limit may be sent (0 when it may be now),
    /// or none when nothing is waiting: the view asks for a repaint then, so the last position of
    /// a hand that stopped moving is still sent.
    pub fn due_in(&self, now: f64) -> Option<f64> {
        if !self.changed() {
            return None;
        }
        let wait = self.sent.map_or(0.0, |(_, at)| at + HAND_INTERVAL_S - now);
        Some(wait.clamp(0.0, HAND_INTERVAL_S))
    }

    fn changed(&self) -> bool {
        self.sent.is_none_or(|(sent, _)| {
            let delta = Vector3::from(sent) - Vector3::from(self.wanted);
            delta.norm() >= HAND_RESOLUTION_N
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_and_release_are_the_protocol_commands() {
        assert_eq!(
            serde_json::to_string(&push([3.0, 0.0, -2.0])).expect("json"),
            r#"{"type":"push","fx":3.0,"fy":0.0,"fz":-2.0}"#
        );
        assert_eq!(
            release(),
            ClientMessage::Push(Push {
                fx: 0.0,
                fy: 0.0,
                fz: 0.0
            })
        );
    }

    #[test]
    fn a_drag_pushes_the_way_the_hand_moves() {
        let (right, up) = (Vector3::x(), Vector3::z());
        assert_eq!(hand_force(right, up, 40.0, 0.0), [2.0, 0.0, 0.0]);
        // Screen y grows downwards: dragging up pushes up.
        assert_eq!(hand_force(right, up, 0.0, -20.0), [0.0, 0.0, 1.0]);
        let strong = hand_force(right, up, 1e6, 1e6);
        let magnitude = Vector3::from(strong).norm();
        assert!((magnitude - HAND_MAX_N).abs() < 0.02, "{magnitude}");
        assert_eq!(hand_force(right, up, f32::NAN, 0.0), [0.0; 3]);
        assert_eq!(hand_force(right, up, 0.0, 0.0), [0.0; 3]);
    }

    #[test]
    fn a_hand_push_is_rate_limited_but_never_loses_the_last_force() {
        let mut hand = HandPush::default();
        assert_eq!(
            hand.update([1.0, 0.0, 0.0], 0.0),
            Some(push([1.0, 0.0, 0.0]))
        );
        // Too little change: nothing to send, nothing waiting.
        assert_eq!(hand.update([1.01, 0.0, 0.0], 0.1), None);
        assert_eq!(hand.due_in(0.1), None);
        assert_eq!(
            hand.update([2.0, 0.0, 0.0], 0.2),
            Some(push([2.0, 0.0, 0.0]))
        );
        // Too soon: held back, and the view is told when to come back for it.
        assert_eq!(hand.update([3.0, 0.0, 0.0], 0.21), None);
        let wait = hand.due_in(0.21).expect("a change is waiting");
        assert!((wait - 0.04).abs() < 1e-9, "{wait}");
        assert_eq!(
            hand.update([3.0, 0.0, 0.0], 0.25),
            Some(push([3.0, 0.0, 0.0]))
        );
        assert_eq!(hand.force(), [3.0, 0.0, 0.0]);
    }
}

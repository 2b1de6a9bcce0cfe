//! Jogging: the six jog buttons, their keys and the step sizes, as protocol commands.
//!
//! Steps are chosen in millimetres (what people think in) and sent in metres (what the protocol
//! carries). Each button click or key press sends exactly one jog of one step.
//!
//! A continuous jog moves while held instead: a jog key with Shift, or a jog button while "hold
//! to move" is on. The server stops a continuous jog that is not refreshed within its deadman
//! time (200 ms), so [`ContinuousJog`] repeats the velocity every [`REFRESH_S`] while held and
//! sends zero once when let go. A lost window, a dropped link or a crashed app all stop the robot.

use delta_core::protocol::{ClientMessage, Jog, JogVelocity};
use egui::Key;

/// The step sizes offered, mm.
pub const STEPS_MM: [f64; 4] = [0.1, 0.5, 1.0, 2.0];
/// The step selected at start, mm.
pub const DEFAULT_STEP_MM: f64 = 1.0;

/// The continuous jog speed at start, mm/s.
pub const DEFAULT_SPEED_MM_S: f64 = 10.0;
/// The slowest continuous jog offered, mm/s.
pub const MIN_SPEED_MM_S: f64 = 1.0;
/// The fastest continuous jog offered when the robot's own limit is not known yet, mm/s.
pub const FALLBACK_MAX_SPEED_MM_S: f64 = 20.0;
/// How often a held continuous jog is repeated, s: half the server's 200 ms deadman time, so one
/// late frame does not stop the robot. A robot with a shorter deadman gets half of its own.
pub const REFRESH_S: f64 = 0.1;
/// The fastest refresh, s, whatever the deadman: more would only flood the link.
const MIN_REFRESH_S: f64 = 0.02;

/// One jog direction: its button label, its key and the unit vector it moves along.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direction {
    /// The button label, e.g. `+X`.
    pub label: &'static str,
    /// The key that does the same.
    pub key: Key,
    /// Unit direction in the robot frame.
    pub unit: [f64; 3],
}

/// All six directions in button order: +X -X, +Y -Y, +Z -Z.
pub const DIRECTIONS: [Direction; 6] = [
    Direction {
        label: "+X",
        key: Key::ArrowRight,
        unit: [1.0, 0.0, 0.0],
    },
    Direction {
        label: "-X",
        key: Key::ArrowLeft,
        unit: [-1.0, 0.0, 0.0],
    },
    Direction {
        label: "+Y",
        key: Key::ArrowUp,
        unit: [0.0, 1.0, 0.0],
    },
    Direction {
        label: "-Y",
        key: Key::ArrowDown,
        unit: [0.0, -1.0, 0.0],
    },
    Direction {
        label: "+Z",
        key: Key::PageUp,
        unit: [0.0, 0.0, 1.0],
    },
    Direction {
        label: "-Z",
        key: Key::PageDown,
        unit: [0.0, 0.0, -1.0],
    },
];

impl Direction {
    /// The jog command for one step of `step_mm` millimetres this way.
    pub fn jog(&self, step_mm: f64) -> ClientMessage {
        let [dx, dy, dz] = self.unit.map(|u| u * step_mm * 1e-3);
        ClientMessage::Jog(Jog { dx, dy, dz })
    }
}

/// The jogs for the jog keys pressed this frame without Shift (none while a text field has the
/// keyboard): with Shift a key jogs continuously instead, see [`held_keys`].
pub fn from_keys(ctx: &egui::Context, step_mm: f64) -> Vec<ClientMessage> {
    if ctx.text_edit_focused() {
        return Vec::new();
    }
    ctx.input(|input| {
        if input.modifiers.shift {
            return Vec::new();
        }
        DIRECTIONS
            .iter()
            .filter(|d| input.key_pressed(d.key))
            .map(|d| d.jog(step_mm))
            .collect()
    })
}

/// Which directions are held down with Shift now, in [`DIRECTIONS`] order (none while a text
/// field has the keyboard).
pub fn held_keys(ctx: &egui::Context) -> [bool; 6] {
    if ctx.text_edit_focused() {
        return [false; 6];
    }
    ctx.input(|input| DIRECTIONS.map(|d| input.modifiers.shift && input.key_down(d.key)))
}

/// The velocity for the directions `held` (in [`DIRECTIONS`] order) at `speed_mm_s`, m/s: along
/// the sum of their unit vectors, so two keys together move diagonally at the same speed, and
/// opposite keys cancel. Zero for nothing held or a speed that is not a positive number.
pub fn velocity(held: &[bool; 6], speed_mm_s: f64) -> [f64; 3] {
    let mut sum = [0.0f64; 3];
    for (direction, _) in DIRECTIONS.iter().zip(held).filter(|(_, h)| **h) {
        for (s, u) in sum.iter_mut().zip(direction.unit) {
            *s += u;
        }
    }
    let norm = sum.iter().map(|c| c * c).sum::<f64>().sqrt();
    if norm < 1e-9 || !(speed_mm_s.is_finite() && speed_mm_s > 0.0) {
        return [0.0; 3];
    }
    sum.map(|c| c / norm * speed_mm_s * 1e-3 + 0.0)
}

/// A continuous jog: what was last sent and when, so a held velocity is repeated every
/// [`REFRESH_S`] and a release sends zero exactly once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuousJog {
    /// The velocity last sent and when (app time, s), while it is not zero.
    moving: Option<([f64; 3], f64)>,
    /// Seconds between repeats.
    refresh_s: f64,
}

impl Default for ContinuousJog {
    fn default() -> Self {
        Self {
            moving: None,
            refresh_s: REFRESH_S,
        }
    }
}

impl ContinuousJog {
    /// Repeats at half the robot's deadman time `deadman_s` (at most [`REFRESH_S`]); a deadman
    /// that is not a positive number keeps [`REFRESH_S`].
    pub fn set_deadman(&mut self, deadman_s: f64) {
        self.refresh_s = if deadman_s.is_finite() && deadman_s > 0.0 {
            (0.5 * deadman_s).clamp(MIN_REFRESH_S, REFRESH_S)
        } else {
            REFRESH_S
        };
    }

    /// Takes the velocity wanted at time `now` (m/s; zero when nothing is held) and returns the
    /// command to send, if one is due: a new velocity at once, the same one every refresh
    /// ([`REFRESH_S`] unless [`Self::set_deadman`] says otherwise), zero once when the velocity
    /// drops to zero.
    pub fn update(&mut self, wanted: [f64; 3], now: f64) -> Option<ClientMessage> {
        let still = wanted.iter().all(|c| *c == 0.0) || !wanted.iter().all(|c| c.is_finite());
        match (self.moving, still) {
            (None, true) => None,
            (Some(_), true) => {
                self.moving = None;
                Some(command([0.0; 3]))
            }
            (Some((sent, at)), false)
                if sent == wanted && now - at < self.refresh_s && now >= at =>
            {
                None
            }
            (_, false) => {
                self.moving = Some((wanted, now));
                Some(command(wanted))
            }
        }
    }

    /// Seconds until the next refresh is due while moving (so the app wakes up for it even when
    /// no input arrives), none when still.
    pub fn due_in(&self, now: f64) -> Option<f64> {
        self.moving
            .map(|(_, at)| (at + self.refresh_s - now).clamp(0.0, self.refresh_s))
    }

    /// True while a non-zero velocity is being held.
    pub fn is_moving(&self) -> bool {
        self.moving.is_some()
    }
}

/// The continuous jog command for `velocity`, m/s.
pub fn command(velocity: [f64; 3]) -> ClientMessage {
    let [vx, vy, vz] = velocity;
    ClientMessage::JogVelocity(JogVelocity { vx, vy, vz })
}

/// "0.1 mm", "1 mm": a step for its selector button.
pub fn step_label(step_mm: f64) -> String {
    format!("{step_mm} mm")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_millimetre_is_a_thousandth_of_a_metre() {
        assert_eq!(
            DIRECTIONS[0].jog(1.0),
            ClientMessage::Jog(Jog {
                dx: 0.001,
                dy: 0.0,
                dz: 0.0
            })
        );
        let ClientMessage::Jog(jog) = DIRECTIONS[5].jog(0.5) else {
            panic!("not a jog")
        };
        assert!((jog.dz + 0.0005).abs() < 1e-15 && jog.dx == 0.0 && jog.dy == 0.0);
    }

    #[test]
    fn held_directions_make_one_velocity_of_the_chosen_speed() {
        let mut held = [false; 6];
        assert_eq!(velocity(&held, 10.0), [0.0; 3]);
        held[0] = true;
        assert_eq!(velocity(&held, 10.0), [0.01, 0.0, 0.0]);
        held[2] = true;
        let v = velocity(&held, 10.0);
        let speed = v.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!(
            (speed - 0.01).abs() < 1e-12 && v[0] > 0.0 && v[1] > 0.0,
            "{v:?}"
        );
        held[1] = true;
        assert_eq!(velocity(&held, 10.0), [0.0, 0.01, 0.0], "+X and -X cancel");
        assert_eq!(velocity(&held, f64::NAN), [0.0; 3]);
        assert_eq!(velocity(&held, -5.0), [0.0; 3]);
    }

    #[test]
    fn a_held_jog_repeats_and_a_release_sends_zero_once() {
        let v = [0.01, 0.0, 0.0];
        let mut jog = ContinuousJog::default();
        assert_eq!(jog.update([0.0; 3], 0.0), None);
        assert_eq!(jog.due_in(0.0), None);
        assert_eq!(jog.update(v, 1.0), Some(command(v)));
        assert_eq!(jog.update(v, 1.05), None);
        assert!((jog.due_in(1.05).expect("moving") - 0.05).abs() < 1e-9);
        assert_eq!(jog.update(v, 1.1), Some(command(v)));
        let turn = [0.0, 0.01, 0.0];
        assert_eq!(
            jog.update(turn, 1.12),
            Some(command(turn)),
            "a change goes at once"
        );
        assert_eq!(jog.update([0.0; 3], 1.15), Some(command([0.0; 3])));
        assert_eq!(jog.update([0.0; 3], 1.3), None);
        assert!(!jog.is_moving());
        assert_eq!(
            jog.update([f64::NAN, 0.0, 0.0], 1.4),
            None,
            "nonsense is still"
        );
    }

    #[test]
    fn a_short_deadman_refreshes_sooner() {
        let v = [0.0, 0.0, 0.01];
        let mut jog = ContinuousJog::default();
        jog.set_deadman(0.06);
        assert_eq!(jog.update(v, 0.0), Some(command(v)));
        assert_eq!(jog.update(v, 0.031), Some(command(v)));
        jog.set_deadman(f64::NAN);
        assert!((jog.due_in(0.031).expect("moving") - REFRESH_S).abs() < 1e-12);
        jog.set_deadman(10.0);
        assert!((jog.due_in(0.031).expect("moving") - REFRESH_S).abs() < 1e-12);
    }

    #[test]
    fn labels_are_exact() {
        let labels: Vec<_> = DIRECTIONS.iter().map(|d| d.label).collect();
        assert_eq!(labels, ["+X", "-X", "+Y", "-Y", "+Z", "-Z"]);
        assert_eq!(step_label(0.1), "0.1 mm");
        assert_eq!(step_label(2.0), "2 mm");
    }
}

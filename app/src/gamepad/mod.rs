//! Jogging with a gamepad: one pure mapping from what a pad reports to a continuous jog
//! velocity, fed by two backends that read the pad.
//!
//! - [`native`] (Linux): the kernel's joystick interface, `/dev/input/js0`..`js3`, read on a
//!   thread with plain file reads. `gilrs` was the first choice, but on Linux it links libudev
//!   (`libudev-sys`, needing `libudev-dev` and `pkg-config` at build time and libudev at run
//!   time), which this project keeps out of its builds (serialport is built without it for the
//!   same reason); the joystick interface needs neither and is what gilrs reads underneath.
//!   Other desktop systems get no gamepad.
//! - [`web`] (wasm32): the browser's Gamepad API, `navigator.getGamepads()` polled each frame.
//!
//! Both report a [`PadInput`] in the W3C "standard" layout; [`velocity`] turns it into m/s. The
//! deadman is the left shoulder button: nothing moves unless it is held, and letting it go (or
//! the pad going away) sends the zero velocity once, as releasing a Shift+arrow jog does. The
//! server's own 200 ms deadman stops the robot should the app itself stop sending.

#[cfg(all(not(target_arch = "wasm32"), target_os = "linux"))]
pub mod native;
#[cfg(target_arch = "wasm32")]
pub mod web;

/// Stick deflection below which an axis reads as zero (a released stick rarely rests at 0).
pub const DEAD_ZONE: f64 = 0.15;

/// What a pad reports, in the standard layout: sticks in -1..1 with +Y down, as the Gamepad API
/// and the kernel both report it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PadInput {
    /// Left stick X (right is +).
    pub left_x: f64,
    /// Left stick Y (down is +).
    pub left_y: f64,
    /// Right stick Y (down is +).
    pub right_y: f64,
    /// The deadman (left shoulder) button is held.
    pub deadman: bool,
}

/// One axis past the dead zone, rescaled so the speed rises from zero at its edge to full at
/// full deflection; anything not a number reads as zero.
fn shaped(axis: f64) -> f64 {
    if !axis.is_finite() {
        return 0.0;
    }
    let a = axis.clamp(-1.0, 1.0);
    if a.abs() <= DEAD_ZONE {
        0.0
    } else {
        a.signum() * (a.abs() - DEAD_ZONE) / (1.0 - DEAD_ZONE)
    }
}

/// The jog velocity for `pad` at `speed_mm_s` (full deflection), m/s, robot frame: left stick
/// right/up moves +X/+Y, right stick up moves +Z. Zero unless the deadman is held; each axis
/// with its own dead zone, the whole no faster than `speed_mm_s` (a diagonal is not faster).
pub fn velocity(pad: &PadInput, speed_mm_s: f64) -> [f64; 3] {
    if !(pad.deadman && speed_mm_s.is_finite() && speed_mm_s > 0.0) {
        return [0.0; 3];
    }
    let v = [
        shaped(pad.left_x),
        -shaped(pad.left_y),
        -shaped(pad.right_y),
    ];
    let norm = v.iter().map(|c| c * c).sum::<f64>().sqrt();
    let scale = if norm > 1.0 { 1.0 / norm } else { 1.0 };
    v.map(|c| c * scale * speed_mm_s * 1e-3 + 0.0)
}

/// The pads this app reads, whichever backend the platform has.
#[derive(Default)]
pub struct Gamepads {
    #[cfg(all(not(target_arch = "wasm32"), target_os = "linux"))]
    native: Option<native::Reader>,
}

impl Gamepads {
    /// Starts reading pads (natively, a thread watching `/dev/input/js*`).
    pub fn start() -> Self {
        Self {
            #[cfg(all(not(target_arch = "wasm32"), target_os = "linux"))]
            native: native::Reader::start(),
        }
    }
}

#[cfg(target_arch = "wasm32")]
impl Gamepads {
    /// The first pad's input now, if a pad is there.
    pub fn poll(&self) -> Option<PadInput> {
        web::poll()
    }
}

#[cfg(all(not(target_arch = "wasm32"), target_os = "linux"))]
impl Gamepads {
    /// The first pad's input now, if a pad is there.
    pub fn poll(&self) -> Option<PadInput> {
        self.native.as_ref().and_then(native::Reader::input)
    }
}

#[cfg(all(not(target_arch = "wasm32"), not(target_os = "linux")))]
impl Gamepads {
    /// No pad is read on this platform.
    pub fn poll(&self) -> Option<PadInput> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pad(left_x: f64, left_y: f64, right_y: f64, deadman: bool) -> PadInput {
        PadInput {
            left_x,
            left_y,
            right_y,
            deadman,
        }
    }

    #[test]
    fn nothing_moves_without_the_deadman() {
        assert_eq!(velocity(&pad(1.0, -1.0, 1.0, false), 10.0), [0.0; 3]);
        assert_eq!(velocity(&pad(0.0, 0.0, 0.0, true), 10.0), [0.0; 3]);
    }

    #[test]
    fn sticks_map_to_axes_past_the_dead_zone() {
        assert_eq!(velocity(&pad(1.0, 0.0, 0.0, true), 10.0), [0.01, 0.0, 0.0]);
        // Up on the left stick is -Y on the pad, +Y for the robot; up on the right is +Z.
        assert_eq!(velocity(&pad(0.0, -1.0, 0.0, true), 10.0), [0.0, 0.01, 0.0]);
        assert_eq!(velocity(&pad(0.0, 0.0, -1.0, true), 10.0), [0.0, 0.0, 0.01]);
        // A resting stick a little off centre is still.
        assert_eq!(velocity(&pad(DEAD_ZONE, -0.1, 0.05, true), 10.0), [0.0; 3]);
        // Half-way past the dead zone is half the speed.
        let half = DEAD_ZONE + (1.0 - DEAD_ZONE) / 2.0;
        let v = velocity(&pad(-half, 0.0, 0.0, true), 10.0);
        assert!((v[0] + 0.005).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn a_diagonal_is_no_faster_and_nonsense_is_still() {
        let v = velocity(&pad(1.0, -1.0, -1.0, true), 10.0);
        let speed = v.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!((speed - 0.01).abs() < 1e-12, "{v:?}");
        assert_eq!(velocity(&pad(f64::NAN, 0.0, 0.0, true), 10.0), [0.0; 3]);
        assert_eq!(velocity(&pad(1.0, 0.0, 0.0, true), f64::NAN), [0.0; 3]);
        assert_eq!(velocity(&pad(5.0, 0.0, 0.0, true), 10.0), [0.01, 0.0, 0.0]);
    }

    #[test]
    fn letting_go_of_the_deadman_sends_zero_once() {
        let mut jog = crate::jog::ContinuousJog::default();
        let held = velocity(&pad(1.0, 0.0, 0.0, true), 10.0);
        assert_eq!(jog.update(held, 0.0), Some(crate::jog::command(held)));
        let released = velocity(&pad(1.0, 0.0, 0.0, false), 10.0);
        assert_eq!(
            jog.update(released, 0.05),
            Some(crate::jog::command([0.0; 3]))
        );
        assert_eq!(jog.update(released, 0.1), None);
    }
}

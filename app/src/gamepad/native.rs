//! Pads on Linux through the kernel's joystick interface (`/dev/input/js*`, see the kernel's
//! `Documentation/input/joydev/joystick-api.rst`): each event is 8 bytes, a `u32` time in ms, an
//! `i16` value, a `u8` type (1 button, 2 axis, 0x80 for the initial state) and a `u8` number.
//! A thread reads the first pad that opens, blocking on the file, and keeps its latest input; it
//! looks again every second when there is none or it went away.
//!
//! The numbering is the kernel's for the common layouts (Xbox and PlayStation pads through
//! xpad/hid): axes 0, 1 the left stick, 4 the right stick's Y; button 4 the left shoulder.

use std::io::Read as _;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::PadInput;

const AXIS_LEFT_X: u8 = 0;
const AXIS_LEFT_Y: u8 = 1;
const AXIS_RIGHT_Y: u8 = 4;
const BUTTON_DEADMAN: u8 = 4;
const EVENT_BUTTON: u8 = 0x01;
const EVENT_AXIS: u8 = 0x02;
const EVENT_INIT: u8 = 0x80;

/// The latest input of the pad being read, none while there is no pad.
pub struct Reader {
    input: Arc<Mutex<Option<PadInput>>>,
}

impl Reader {
    /// Starts the reading thread; none if no thread could be started.
    pub fn start() -> Option<Self> {
        let input = Arc::new(Mutex::new(None));
        let shared = Arc::clone(&input);
        std::thread::Builder::new()
            .name("gamepad".into())
            .spawn(move || watch(&shared))
            .map_err(|e| log::warn!("no gamepad thread: {e}"))
            .ok()?;
        Some(Self { input })
    }

    /// The pad's input now, if there is a pad.
    pub fn input(&self) -> Option<PadInput> {
        self.input.lock().ok().and_then(|i| *i)
    }
}

fn watch(shared: &Mutex<Option<PadInput>>) {
    loop {
        for n in 0..4 {
            let path = format!("/dev/input/js{n}");
            if let Ok(file) = std::fs::File::open(&path) {
                log::info!("gamepad: reading {path}");
                read(file, shared);
                log::info!("gamepad: {path} went away");
            }
        }
        if let Ok(mut input) = shared.lock() {
            *input = None;
        }
        std::thread::sleep(Duration::from_secs(1));
    }
}

/// Reads events from `file` into `shared` until it fails (the pad was unplugged).
fn read(mut file: std::fs::File, shared: &Mutex<Option<PadInput>>) {
    let mut event = [0u8; 8];
    while file.read_exact(&mut event).is_ok() {
        let Ok(mut guard) = shared.lock() else {
            return;
        };
        let input = guard.get_or_insert_with(PadInput::default);
        apply(input, event);
    }
}

/// Takes one joystick event into `input`.
fn apply(input: &mut PadInput, event: [u8; 8]) {
    let value = i16::from_le_bytes([event[4], event[5]]);
    let kind = event[6] & !EVENT_INIT;
    let number = event[7];
    let axis = f64::from(value) / 32767.0;
    match (kind, number) {
        (EVENT_AXIS, AXIS_LEFT_X) => input.left_x = axis,
        (EVENT_AXIS, AXIS_LEFT_Y) => input.left_y = axis,
        (EVENT_AXIS, AXIS_RIGHT_Y) => input.right_y = axis,
        (EVENT_BUTTON, BUTTON_DEADMAN) => input.deadman = value != 0,
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn event(value: i16, kind: u8, number: u8) -> [u8; 8] {
        let [lo, hi] = value.to_le_bytes();
        [0, 0, 0, 0, lo, hi, kind, number]
    }

    #[test]
    fn events_fill_the_input() {
        let mut input = PadInput::default();
        apply(
            &mut input,
            event(32767, EVENT_AXIS | EVENT_INIT, AXIS_LEFT_X),
        );
        apply(&mut input, event(-32767, EVENT_AXIS, AXIS_RIGHT_Y));
        apply(&mut input, event(1, EVENT_BUTTON, BUTTON_DEADMAN));
        apply(&mut input, event(1, EVENT_BUTTON, 0));
        assert_eq!(
            input,
            PadInput {
                left_x: 1.0,
                left_y: 0.0,
                right_y: -1.0,
                deadman: true
            }
        );
        apply(&mut input, event(0, EVENT_BUTTON, BUTTON_DEADMAN));
        assert!(!input.deadman);
    }
}

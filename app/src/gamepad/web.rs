//! Pads in the browser through the Gamepad API: `navigator.getGamepads()`, polled each frame (the
//! API has no events for stick motion). The first connected pad in the "standard" mapping is
//! read: axes 0, 1 the left stick, 3 the right stick's Y; button 4 the left shoulder.

use wasm_bindgen::JsCast as _;

use super::PadInput;

const AXIS_LEFT_X: u32 = 0;
const AXIS_LEFT_Y: u32 = 1;
const AXIS_RIGHT_Y: u32 = 3;
const BUTTON_DEADMAN: u32 = 4;

/// The first connected pad's input, if there is one.
pub fn poll() -> Option<PadInput> {
    let navigator = web_sys::window()?.navigator();
    let pads = navigator.get_gamepads().ok()?;
    pads.iter()
        .filter_map(|pad| pad.dyn_into::<web_sys::Gamepad>().ok())
        .find(web_sys::Gamepad::connected)
        .map(|pad| read(&pad))
}

fn read(pad: &web_sys::Gamepad) -> PadInput {
    let axes = pad.axes();
    let axis = |i: u32| axes.get(i).as_f64().unwrap_or(0.0);
    let deadman = pad
        .buttons()
        .get(BUTTON_DEADMAN)
        .dyn_into::<web_sys::GamepadButton>()
        .is_ok_and(|b| b.pressed());
    PadInput {
        left_x: axis(AXIS_LEFT_X),
        left_y: axis(AXIS_LEFT_Y),
        right_y: axis(AXIS_RIGHT_Y),
        deadman,
    }
}

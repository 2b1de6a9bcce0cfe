//! `delta-app`: the native front end. Opens a window connected to the server, or with `--snapshot`
//! renders one frame of the UI for a given state to a PNG, with no window at all.
//!
//! The browser has no `main`: the page starts the app through `delta_app::start` (`web.rs`), so on
//! wasm32 this binary is empty and the whole crate checks for that target too.

#[cfg(not(target_arch = "wasm32"))]
#[path = "main/native.rs"]
mod native;

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    native::main()
}

#[cfg(target_arch = "wasm32")]
fn main() {}

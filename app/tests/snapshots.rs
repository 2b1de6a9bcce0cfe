//! Golden images of the whole UI for fixed states, rendered offscreen exactly as
//! `delta-app --snapshot` renders them (software Vulkan, lavapipe, here and in CI).
//!
//! Regenerate after an intended change with
//! `UPDATE_SNAPSHOTS=1 cargo test -p delta-app --test snapshots`, look at the PNGs (springs, push
//! arrow, panel), commit them.
//! A failing run leaves `<name>.new.png` and `<name>.diff.png` next to the golden image.

mod common;

use delta_app::snapshot;
use delta_core::protocol::State;
use egui_kittest::SnapshotOptions;

/// Per-pixel colour tolerance (dify's weighted YIQ distance, egui_kittest's default). It absorbs
/// last-bit rounding differences between Mesa releases in blending and MSAA resolve, which are
/// far below anything a person could see; any real change to a pixel is well above it.
const THRESHOLD: f32 = 0.6;

/// Pixels allowed over [`THRESHOLD`]: a few antialiased edge pixels whose MSAA coverage can
/// resolve differently on another rasteriser build. Real changes are far above it (measured on
/// lavapipe): one panel digit changed (a current of 0.00 → 0.01 A) fails 32 pixels, one joint
/// moved by 0.1° fails 4170, a push 0.05 N stronger (its arrow) fails 505; the same state
/// rendered again fails none.
const MAX_FAILED_PIXELS: usize = 16;

/// Renders `state` at the default size and compares it with `tests/snapshots/<name>.png`.
fn check(name: &str, state: &State) {
    let image = snapshot::render(&common::robot(), state, snapshot::DEFAULT_SIZE).expect("render");
    let options = SnapshotOptions::new()
        .threshold(THRESHOLD)
        .max_failed_pixels(MAX_FAILED_PIXELS)
        .output_path(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/snapshots"));
    if let Err(e) = egui_kittest::try_image_snapshot_options(&image, name, &options) {
        panic!("{e}");
    }
}

#[test]
fn home() {
    check("home", &common::home());
}

#[test]
fn jogged() {
    check("jogged", &common::jogged());
}

/// Springs stretched differently per leg, the push arrow at the platform, the push readouts.
#[test]
fn pushed() {
    check("pushed", &common::pushed());
}

#[test]
fn estop() {
    check("estop", &common::estopped());
}

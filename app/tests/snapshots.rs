//! Golden images of the whole UI for fixed states, rendered offscreen exactly as
//! `delta-app --snapshot` renders them (software Vulkan, lavapipe, here and in CI).
//!
//! Regenerate after an intended change with
//! `UPDATE_SNAPSHOTS=1 cargo test -p delta-app --test app snapshots::`, look at the PNGs (springs, push
//! arrow, wall, panel, current plots), commit them.
//! A failing run leaves `<name>.new.png` and `<name>.diff.png` next to the golden image.

use crate::common;

use delta_app::snapshot;
use delta_core::protocol::State;
use egui::accesskit::Role;
use egui_kittest::SnapshotOptions;
use egui_kittest::kittest::Queryable as _;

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
    compare(name, &image);
}

/// Compares `image` with `tests/snapshots/<name>.png`.
pub fn compare(name: &str, image: &image::RgbaImage) {
    let options = SnapshotOptions::new()
        .threshold(THRESHOLD)
        .max_failed_pixels(MAX_FAILED_PIXELS)
        .output_path(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/snapshots"));
    if let Err(e) = egui_kittest::try_image_snapshot_options(image, name, &options) {
        panic!("{e}");
    }
}

/// Every named state of the UI has its golden image (issue 13): idle, jogging with its trail,
/// limiting under a push, e-stop, wall contact, disconnected. (`pushed`, `controls` and `replay`
/// are further states.)
#[test]
fn idle() {
    check("idle", &common::home());
}

/// Three seconds of a jog from home, +X then +Y: the platform off centre, its trail an L, seen
/// from above the platform; the plots showing the move.
#[test]
fn jogging_with_trail() {
    let history = common::jogging_history();
    let mut h =
        snapshot::harness(&common::robot(), &history, snapshot::DEFAULT_SIZE).expect("harness");
    // A jog of a few millimetres on a robot a third of a metre tall: framed on the platform, as
    // a person zooms in to read the path (a snapshot's camera takes no input, so it is set).
    let [first, last] = [history.first(), history.last()].map(|s| s.expect("a history").ee);
    let camera = h.state_mut().camera_mut();
    camera.target = std::array::from_fn(|i| (0.5 * (first[i] + last[i])) as f32);
    camera.distance = 0.09;
    camera.pitch = 65f32.to_radians();
    let image = snapshot::finish(&mut h, snapshot::DEFAULT_SIZE).expect("render");
    compare("jogging_with_trail", &image);
}

/// The platform pressed into the virtual wall: the wall's surface at the platform in the 3D view.
#[test]
fn wall_contact() {
    check("wall_contact", &common::wall_contact());
}

/// The link dropped: no state, "disconnected" in the top bar, the reason in the panel.
#[test]
fn disconnected() {
    let mut h = snapshot::harness_disconnected(
        &common::robot(),
        "Connection refused (os error 111)",
        snapshot::DEFAULT_SIZE,
    )
    .expect("harness");
    let image = snapshot::finish(&mut h, snapshot::DEFAULT_SIZE).expect("render");
    compare("disconnected", &image);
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

/// Ten seconds of joint 2 yielding to a push: its measured current climbs to the band edge and
/// the line turns amber where the limit takes hold; its badge and actuator are amber, the top
/// bar says LIMITING and the tally counts the event.
#[test]
fn limiting_under_push() {
    let history = common::limiting_history();
    let image = snapshot::render_history(&common::robot(), &history, snapshot::DEFAULT_SIZE)
        .expect("render");
    compare("limiting_under_push", &image);
}

/// The Control, Wall and Trajectory sections open (Jog closed) while following the circle with
/// the wall on: the wall's surface and the setpoint marker in the 3D view. Taller than the
/// default, so the whole panel shows.
#[test]
fn controls() {
    let size = [1280, 1100];
    let mut h = snapshot::harness(&common::robot(), &[common::circling_with_wall()], size)
        .expect("harness");
    for title in ["Jog", "Control", "Wall", "Trajectory"] {
        h.get_by_role_and_label(Role::DisclosureTriangle, title)
            .click();
        h.run();
    }
    h.remove_cursor();
    let image = snapshot::finish(&mut h, size).expect("render");
    compare("controls", &image);
}

/// The offline demo after 2 s of its simulation: the banner across the top, the link "offline
/// demo", the simulated robot risen from its end stops to home, the plots of its rise.
#[test]
fn offline_demo() {
    let size = snapshot::DEFAULT_SIZE;
    let mut h = snapshot::demo_harness(size, 2.0).expect("harness");
    h.get_by_label(delta_app::offline_demo::BANNER);
    let image = h.render().expect("render");
    assert_eq!(image.dimensions(), (size[0], size[1]));
    compare("offline_demo", &image);
}

/// A recording replayed 1:23.4 into 5:00, playing at 1×: the timeline strip above the plots, the
/// motion controls greyed out under "replay: read-only", the e-stop still red.
#[test]
fn replay() {
    check("replay", &common::replaying());
}

/// The 3D scene on its own terms: grid, axes, the ghost target, the trail of a circle and the
/// workspace envelope.
#[test]
fn scene() {
    let history = crate::scene::circling_history();
    assert!(
        history.len() > 80,
        "the circle is reachable: {}",
        history.len()
    );
    let image = snapshot::render_history(&common::robot(), &history, snapshot::DEFAULT_SIZE)
        .expect("render");
    compare("scene", &image);
}

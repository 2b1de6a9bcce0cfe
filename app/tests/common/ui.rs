//! Clicking and typing in a Harness by label, the one way every UI test does it: each action
//! runs the frame after it, so the next query sees what it did.

use delta_app::DeltaApp;
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;

/// Opens (or closes) the panel section titled `title`.
pub fn section(h: &mut Harness<'_, DeltaApp>, title: &str) {
    h.get_by_role_and_label(Role::DisclosureTriangle, title)
        .click();
    h.run();
}

/// Clicks the button labelled `label`.
pub fn click(h: &mut Harness<'_, DeltaApp>, label: &str) {
    h.get_by_role_and_label(Role::Button, label).click();
    h.run();
}

/// Sets the value of the field labelled `label`, as typed in.
pub fn set(h: &mut Harness<'_, DeltaApp>, label: &str, value: f64) {
    h.get_by_label(label).set_value_accesskit(value);
    h.run();
}

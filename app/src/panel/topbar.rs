//! The bar across the top of the window, which never scrolls away: a big red E-STOP with Reset
//! beside it, the link, the latency indicator, and a word each for what needs eyes at once (the
//! e-stop latched, a joint limiting, a degraded board link).
//!
//! Space and Escape latch the e-stop too ([`estop_keys`]). egui treats Space as a click on the
//! focused widget, so a Space press meant as an e-stop could also toggle whatever button last had
//! the keyboard (Reset, say). The app therefore takes every Space key event out of the frame's
//! input before any widget is drawn: no focused widget ever sees it. Only while a text field is
//! being typed in is Space left alone (it is a space there; the field's own Escape, or a click
//! elsewhere, ends the typing). Escape is read but not taken, so it still ends a text edit, and it
//! latches the e-stop whatever has the keyboard.

use delta_core::protocol::{ClientMessage, State};
use egui::{Button, Color32, Event, Key, RichText, Ui};

use crate::connection::LinkStatus;
use crate::latency::Latency;
use crate::status::{AMBER, GREEN, RED, joint_look};

/// The bar's height, points.
pub const HEIGHT: f32 = 44.0;

/// What the bar shows.
pub struct TopBar<'a> {
    /// The link's status.
    pub status: LinkStatus,
    /// A rendered snapshot: no link at all.
    pub snapshot: bool,
    /// Reset may be sent (connected, and nothing holds the motion controls back).
    pub can_reset: bool,
    /// The latest state, once known.
    pub state: Option<&'a State>,
    /// The latency indicator's numbers.
    pub latency: &'a Latency,
}

/// True when Space or Escape was pressed this frame: latch the e-stop. Takes Space out of the
/// input (see the module doc), unless a text field has the keyboard.
pub fn estop_keys(ctx: &egui::Context) -> bool {
    let typing = ctx.text_edit_focused();
    ctx.input_mut(|input| {
        let mut space = false;
        if !typing {
            input.events.retain(|event| match event {
                Event::Key {
                    key: Key::Space,
                    pressed,
                    ..
                } => {
                    space |= *pressed;
                    false
                }
                _ => true,
            });
        }
        space || input.key_pressed(Key::Escape)
    })
}

/// Draws the bar; returns through `commands` what was clicked.
pub fn show(ui: &mut Ui, bar: &TopBar<'_>, commands: &mut Vec<ClientMessage>) {
    ui.horizontal_centered(|ui| {
        // Always clickable: if it cannot be sent the note says so, rather than a greyed button.
        let estop = Button::new(
            RichText::new("E-STOP")
                .size(18.0)
                .strong()
                .color(Color32::WHITE),
        )
        .fill(Color32::from_rgb(196, 24, 24))
        .min_size(egui::vec2(120.0, 34.0));
        if ui
            .add(estop)
            .on_hover_text("Latch the e-stop: coils unpowered (also Space or Escape)")
            .clicked()
        {
            commands.push(ClientMessage::Estop);
        }
        let reset = Button::new("Reset").min_size(egui::vec2(72.0, 34.0));
        if ui
            .add_enabled(bar.can_reset, reset)
            .on_hover_text("Clear a latched e-stop or fault")
            .clicked()
        {
            commands.push(ClientMessage::Reset);
        }
        ui.separator();
        let (word, colour) = link_word(bar.snapshot, bar.status);
        ui.label(RichText::new(word).color(colour).strong());
        if bar.status == LinkStatus::Connected {
            ui.label(RichText::new(bar.latency.summary()).monospace())
                .on_hover_text(
                    "State: how old the latest state is (the server's sample time to now, \
                     smoothed). Jog: from sending a step jog to the first state showing it",
                );
        }
        if let Some(state) = bar.state {
            alerts(ui, state);
        }
    });
}

/// The link in a word and its colour.
fn link_word(snapshot: bool, status: LinkStatus) -> (&'static str, Color32) {
    match (snapshot, status) {
        (true, _) => ("snapshot", Color32::GRAY),
        (false, LinkStatus::Connected) => ("connected", GREEN),
        (false, LinkStatus::Connecting) => ("connecting", AMBER),
        (false, LinkStatus::Disconnected) => ("disconnected", RED),
        (false, LinkStatus::Offline) => ("offline", Color32::GRAY),
        (false, LinkStatus::Demo) => ("offline demo", GREEN),
    }
}

/// A word each for what needs eyes now.
fn alerts(ui: &mut Ui, state: &State) {
    if state.estop {
        ui.separator();
        ui.label(RichText::new("e-stop latched").color(RED).strong());
    }
    if state.fault.is_some() {
        ui.separator();
        ui.label(RichText::new("FAULT").color(RED).strong());
    }
    if state.joints.iter().any(|j| joint_look(j).limiting) {
        ui.separator();
        ui.label(RichText::new("LIMITING").color(AMBER).strong())
            .on_hover_text("The current limit holds a joint back: it yields to the load");
    }
    if let Some(link) = &state.link {
        ui.separator();
        let colour = if link.degraded { AMBER } else { GREEN };
        ui.label(RichText::new(format!("board {:.0} Hz", link.telemetry_hz)).color(colour))
            .on_hover_text(format!(
                "Serial link: {} CRC errors, {} dropped, {} reconnects",
                link.crc_errors, link.dropped, link.reconnects
            ));
    }
}

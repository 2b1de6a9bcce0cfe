//! The control row: who holds control ("control: nobody", "you", or their name, amber), the name
//! to claim with, and `Take control` / `Release control`. While someone else holds control the
//! server refuses this app's motion commands, so the panel greys them out (see
//! [`crate::session::Lock`]) and says who to ask; the e-stop stays live.

use delta_core::protocol::ClientMessage;
use egui::{Button, Color32, RichText, TextEdit, Ui};

use super::{Controls, PanelModel, hint};
use crate::session::{self, Holder, MAX_NAME_CHARS};
use crate::status::{AMBER, GREEN};

/// The row, and the commands its buttons ask for.
pub fn show(
    ui: &mut Ui,
    can_send: bool,
    model: &PanelModel<'_>,
    controls: &mut Controls,
    commands: &mut Vec<ClientMessage>,
) {
    let colour = match model.holder {
        Holder::Nobody => Color32::GRAY,
        Holder::You => GREEN,
        Holder::Other(_) => AMBER,
    };
    ui.horizontal(|ui| {
        ui.label(RichText::new(model.holder.summary()).color(colour).strong());
        if model.holder == Holder::You {
            let release = Button::new("Release control");
            if ui
                .add_enabled(can_send, release)
                .on_hover_text("Let others command the robot")
                .clicked()
            {
                commands.push(ClientMessage::Release);
            }
            return;
        }
        let label = ui.label("as");
        let name = TextEdit::singleline(&mut controls.operator_name)
            .char_limit(MAX_NAME_CHARS)
            .desired_width(96.0)
            .hint_text("your name");
        ui.add(name).labelled_by(label.id);
        let take = Button::new("Take control");
        let hover = match model.holder {
            Holder::Other(_) => "They must release it first",
            _ => "Only you may then command the robot, until you release it or disconnect",
        };
        // Not greyed out while a claim waits for its answer: claiming twice is harmless, and a
        // server that never answers must not leave the button dead.
        if ui
            .add_enabled(can_send, take)
            .on_hover_text(hover)
            .clicked()
        {
            commands.push(session::claim(&controls.operator_name));
        }
    });
    if let Holder::Other(name) = model.holder {
        hint(ui, &format!("{name} holds control: ask them to release it"));
    }
}

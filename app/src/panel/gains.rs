//! The joint PIDs' gains, editable: one text field per joint and gain and one for the dead band,
//! `Apply` to send them. Typed text is checked before anything is sent, by the same check the
//! server runs on every command ([`ClientMessage::check_numbers`], delta-core's ranges), so the
//! panel and the server never disagree on what is valid; what fails shows inline and nothing is
//! sent. What the server still refuses (a driver that cannot take the gains, say) shows under
//! the fields too, where it was asked for.
//!
//! The fields follow the server's gains until edited, and show them again when the server's
//! change (whoever made it) or refuses the panel's.

use delta_core::protocol::{ClientMessage, Gains, GainsRequest};
use egui::{Button, Grid, RichText, TextEdit, Ui};

use super::hint;
use crate::status::RED;

/// The gains' columns: name, hover text.
const COLUMNS: [(&str, &str); 3] = [
    ("Kp", "PWM per encoder count"),
    ("Ki", "PWM per count·second"),
    ("Kd", "PWM·s per count"),
];

/// What the gains fields hold.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GainsFields {
    /// Per joint, Kp, Ki and Kd as typed.
    pub text: [[String; 3]; 3],
    /// The dead band, counts, as typed.
    pub dead_band: String,
    /// The server's gains when last taken in.
    seen: Option<Gains>,
    /// Why the typed gains were not sent.
    pub invalid: Option<String>,
}

impl GainsFields {
    /// Takes the server's gains in: the fields show them when they changed.
    pub fn follow(&mut self, gains: &Gains) {
        if self.seen.as_ref() == Some(gains) {
            return;
        }
        for j in 0..3 {
            self.text[j] = [
                format!("{}", gains.kp[j]),
                format!("{}", gains.ki[j]),
                format!("{}", gains.kd[j]),
            ];
        }
        self.dead_band = gains.dead_band.to_string();
        self.seen = Some(*gains);
        self.invalid = None;
    }

    /// The server refused the gains: show its values again at the next state.
    pub fn forget(&mut self) {
        self.seen = None;
    }

    /// The commands that set what is typed: one per joint whose gains differ from the server's
    /// (the dead band, one for all joints, rides on the first), each checked as the server
    /// checks it. An error names the field and its range; nothing changed is no command.
    pub fn commands(&self) -> Result<Vec<ClientMessage>, String> {
        let number = |text: &str, name: &str, joint: usize| {
            text.trim()
                .parse::<f64>()
                .map_err(|_| format!("joint {}: {name} {text:?} is not a number", joint + 1))
        };
        let dead_band: u32 = self
            .dead_band
            .trim()
            .parse()
            .map_err(|_| format!("dead band {:?} is not a whole number", self.dead_band))?;
        let mut band = (self.seen.map(|g| g.dead_band) != Some(dead_band)).then_some(dead_band);
        let mut commands = Vec::new();
        for j in 0..3 {
            let [kp, ki, kd] = &self.text[j];
            let values = [
                number(kp, "kp", j)?,
                number(ki, "ki", j)?,
                number(kd, "kd", j)?,
            ];
            let server = self.seen.map(|g| [g.kp[j], g.ki[j], g.kd[j]]);
            if server == Some(values) && band.is_none() {
                continue;
            }
            let command = ClientMessage::Gains(GainsRequest {
                joint: Some(j),
                kp: Some(values[0]),
                ki: Some(values[1]),
                kd: Some(values[2]),
                dead_band: band.take(),
                ..GainsRequest::default()
            });
            command
                .check_numbers()
                .map_err(|e| format!("joint {}: {e}", j + 1))?;
            commands.push(command);
        }
        Ok(commands)
    }
}

/// The gains grid, the dead band, `Apply`, and why the last apply did not take (typed text that
/// fails the check, or the server's refusal, `refusal`).
pub fn show(
    ui: &mut Ui,
    enabled: bool,
    gains: &Gains,
    fields: &mut GainsFields,
    refusal: Option<&str>,
    commands: &mut Vec<ClientMessage>,
) {
    fields.follow(gains);
    Grid::new("gains")
        .num_columns(4)
        .striped(true)
        .show(ui, |ui| {
            ui.label(RichText::new("Joint").strong());
            for (title, hover) in COLUMNS {
                ui.label(RichText::new(title).strong()).on_hover_text(hover);
            }
            ui.end_row();
            for (j, row) in fields.text.iter_mut().enumerate() {
                ui.label(format!("{}", j + 1));
                for (text, (title, _)) in row.iter_mut().zip(COLUMNS) {
                    let edit = TextEdit::singleline(text)
                        .desired_width(64.0)
                        .font(egui::TextStyle::Monospace);
                    ui.add_enabled(enabled, edit)
                        .accessible_name(format!("joint {} {title}", j + 1));
                }
                ui.end_row();
            }
        });
    ui.horizontal(|ui| {
        let label = ui.label("dead band");
        let edit = TextEdit::singleline(&mut fields.dead_band).desired_width(40.0);
        ui.add_enabled(enabled, edit).labelled_by(label.id);
        ui.label("counts");
        if ui
            .add_enabled(enabled, Button::new("Apply gains"))
            .on_hover_text("Send the gains typed above; nothing is sent if any is out of range")
            .clicked()
        {
            match fields.commands() {
                Ok(sent) => {
                    fields.invalid = None;
                    commands.extend(sent);
                }
                Err(e) => fields.invalid = Some(e),
            }
        }
    });
    if let Some(why) = &fields.invalid {
        ui.label(RichText::new(why).color(RED));
    }
    if let Some(why) = refusal {
        ui.label(RichText::new(format!("server refused: {why}")).color(RED));
    }
    let feedforward = if gains.feedforward { "on" } else { "off" };
    hint(ui, &format!("feedforward {feedforward}"));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains() -> Gains {
        Gains {
            kp: [1.0, 1.0, 1.0],
            ki: [2.0, 2.0, 2.0],
            kd: [0.01, 0.01, 0.01],
            dead_band: 2,
            ..Gains::default()
        }
    }

    #[test]
    fn only_changed_joints_are_sent_and_checked_as_the_server_checks() {
        let mut fields = GainsFields::default();
        fields.follow(&gains());
        assert_eq!(fields.commands(), Ok(Vec::new()));
        fields.text[1][0] = "1.5".into();
        let sent = fields.commands().expect("valid");
        assert_eq!(
            sent,
            [ClientMessage::Gains(GainsRequest {
                joint: Some(1),
                kp: Some(1.5),
                ki: Some(2.0),
                kd: Some(0.01),
                ..GainsRequest::default()
            })]
        );
        fields.text[1][0] = "1e9".into();
        let error = fields.commands().expect_err("out of range");
        assert!(error.starts_with("joint 2: kp"), "{error}");
        fields.text[1][0] = "fast".into();
        assert!(fields.commands().is_err());
        fields.text[1][0] = "1".into();
        fields.dead_band = "3".into();
        let sent = fields.commands().expect("valid");
        assert_eq!(
            sent.len(),
            1,
            "the dead band rides on the first joint: {sent:?}"
        );
        fields.dead_band = "-1".into();
        assert!(fields.commands().is_err());
    }

    #[test]
    fn a_refusal_shows_the_servers_gains_again() {
        let mut fields = GainsFields::default();
        fields.follow(&gains());
        fields.text[0][2] = "0.2".into();
        fields.follow(&gains());
        assert_eq!(fields.text[0][2], "0.2", "the same gains keep the edit");
        fields.forget();
        fields.follow(&gains());
        assert_eq!(fields.text[0][2], "0.01");
    }
}

//! What the app does with each server message: the hello sets the robot (and, live, asks for the
//! full-rate traces), states and traces feed the panel and the plots, acks and errors become the
//! panel's note and settle a claim, dropped-frame notices count up in the panel.

use delta_core::protocol::{
    self, Ack, ClientMessage, CommandKind, Hello, ServerMessage, TracesRequest,
};

use super::DeltaApp;
use crate::panel::{self, Note};

/// The driver a `delta-server replay` hello names.
const REPLAY_DRIVER: &str = "replay";

impl DeltaApp {
    /// Takes in one server message, as if it had just arrived.
    pub fn receive(&mut self, message: ServerMessage) {
        match message {
            ServerMessage::Hello(hello) => self.hello(&hello),
            ServerMessage::State(state) => self.take_state(state),
            ServerMessage::Ack(ack) => self.ack(&ack),
            ServerMessage::Dropped(dropped) => {
                log::debug!("the server dropped {} state frames", dropped.frames);
                self.session.dropped(dropped.frames, dropped.total);
            }
            ServerMessage::Trace(batch) => {
                if batch.lost > 0 {
                    log::debug!("{} trace samples lost", batch.lost);
                }
                self.session.lost(batch.lost);
                self.history.push_traces(&batch);
            }
            ServerMessage::Error(error) => {
                if let Some(command) = error.command {
                    self.controls.refused(command, &error.message);
                    self.session.refused(command);
                }
                let command = error.command.map(|c| format!("{c} ")).unwrap_or_default();
                self.note = Some(Note {
                    text: format!("{command}refused: {}", error.message),
                    is_error: true,
                });
            }
        }
    }

    fn hello(&mut self, hello: &Hello) {
        if hello.protocol != protocol::PROTOCOL_VERSION {
            log::warn!(
                "server speaks protocol {}, this app {}",
                hello.protocol,
                protocol::PROTOCOL_VERSION
            );
        }
        log::info!(
            "server {} drives {} with the {} driver",
            hello.server,
            hello.robot.name,
            hello.driver
        );
        match hello.robot.validate() {
            Ok(()) => self.set_robot(&hello.robot, &hello.driver),
            Err(e) => {
                self.note = Some(Note {
                    text: format!("the server's robot description is unusable: {e}"),
                    is_error: true,
                });
            }
        }
        // Every loop sample for the plots, from a live robot only: a replay played fast would
        // stream many times the loop rate, and the state frames show a recording well enough.
        if self.connection.is_live() && hello.driver != REPLAY_DRIVER {
            self.send(ClientMessage::Traces(TracesRequest { enabled: true }));
            self.lag.traces_asked();
        }
    }

    fn ack(&mut self, ack: &Ack) {
        self.session.accepted(ack.command);
        self.controls.accepted(ack.command);
        let text = match ack.command {
            // Ten a second while a continuous jog is held, or asked for by the app itself, or
            // shown by the timeline at once: a note would only flicker or say nothing new.
            CommandKind::JogVelocity | CommandKind::Traces | CommandKind::Replay => return,
            CommandKind::Claim => "you hold control: only you may command the robot".to_owned(),
            CommandKind::Release => "control released".to_owned(),
            // Only the commands that set the target say where it went; the rest say they were
            // taken, and the panel shows what changed.
            CommandKind::Jog | CommandKind::Target | CommandKind::Home | CommandKind::Reset => {
                let [x, y, z] = ack.target.map(|c| panel::fixed(c * 1e3, 2));
                let clamped = if ack.clamped {
                    ", clamped at the workspace edge"
                } else {
                    ""
                };
                format!(
                    "{} accepted: target ({x}, {y}, {z}) mm{clamped}",
                    ack.command
                )
            }
            other => format!("{other} accepted"),
        };
        self.note = Some(Note {
            text,
            is_error: false,
        });
    }
}

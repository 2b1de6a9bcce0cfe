//! What the app shows of itself to its tests, the bench and the binary: the commands it would
//! have sent, the state and history it holds, the panel's settings, the camera, the link.

use delta_core::protocol::{ClientMessage, State};

use super::DeltaApp;
use crate::connection::LinkStatus;
use crate::history::History;
use crate::panel::Controls;
use crate::plot;
use crate::session::Session;
use crate::view3d::View3d;

impl DeltaApp {
    /// Commands sent so far, oldest first, when there is no server; empty when live.
    pub fn sent(&self) -> &[ClientMessage] {
        self.connection.outbox()
    }

    /// The latest state.
    pub fn state(&self) -> Option<&State> {
        self.state.as_ref()
    }

    /// The recent samples the plots show (live; see [`Self::plots`] for what is shown).
    pub fn history(&self) -> &History {
        &self.history
    }

    /// What the plot bar is set to.
    pub fn plots(&self) -> &plot::PlotView {
        &self.plots
    }

    /// The plot bar, to set as if chosen there (a bench's window, a test's export folder).
    pub fn plots_mut(&mut self) -> &mut plot::PlotView {
        &mut self.plots
    }

    /// What the person has set in the panel.
    pub fn controls(&self) -> &Controls {
        &self.controls
    }

    /// The selected jog step, mm.
    pub fn step_mm(&self) -> f64 {
        self.controls.step_mm
    }

    /// The force the push panel's `Push` button sends, N.
    pub fn push_force(&self) -> [f64; 3] {
        self.controls.push_n
    }

    /// Sets the push panel's force, N, as if typed in (each axis clamped to the panel's range;
    /// anything not finite reads as 0).
    pub fn set_push_force(&mut self, force: [f64; 3]) {
        let range = crate::push::PANEL_RANGE_N;
        self.controls.push_n = force.map(|f| {
            if f.is_finite() {
                f.clamp(-range, range)
            } else {
                0.0
            }
        });
    }

    /// Draws the 3D view, or leaves its place empty: the frame-time bench times the UI both
    /// ways, to report the 3D pass on its own.
    pub fn set_3d(&mut self, draw: bool) {
        self.draw_3d = draw;
    }

    /// Who colours the background: a window clears to it, an offscreen render has the app paint
    /// it (see [`crate::backdrop`]).
    pub fn set_backdrop(&mut self, backdrop: crate::backdrop::Backdrop) {
        self.backdrop = backdrop;
    }

    /// The 3D view's camera, as the next frame will use it.
    pub fn camera(&self) -> &crate::view3d::camera::OrbitCamera {
        self.view.camera()
    }

    /// The 3D view's camera, to frame a still image closer than the default.
    pub fn camera_mut(&mut self) -> &mut crate::view3d::camera::OrbitCamera {
        self.view.camera_mut()
    }

    /// The 3D view: its camera, trail, envelope switch and any drag in progress.
    pub fn view3d(&self) -> &View3d {
        &self.view
    }

    /// The push by hand (shift+drag on the 3D view) in progress, N, if any.
    pub fn hand_push(&self) -> Option<[f64; 3]> {
        self.view.hand_force()
    }

    /// The link's status.
    pub fn status(&self) -> LinkStatus {
        self.connection.status()
    }

    /// The claim on control and the server's notices.
    pub fn session(&self) -> &Session {
        &self.session
    }
}

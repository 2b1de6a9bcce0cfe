//! The 3D view of the robot: an orbit camera, meshes built from the state, drawn by wgpu through
//! an egui paint callback.
//!
//! - [`camera`]: the orbit camera (orbit, pan, zoom) and its projection;
//! - [`input`]: what a drag on the view does (orbit, pan, push, move the ghost target);
//! - [`mesh`]: cylinders, cones, spheres, boxes, slabs and tubes as one vertex buffer;
//! - [`model`]: what the view keeps of a robot description (kinematics, springs);
//! - [`scene`]: which parts of the robot go where, from delta-core's kinematics;
//! - [`forces`]: the leg springs and the arrow of the push on the platform;
//! - [`overlay`]: the setpoint and the virtual wall;
//! - [`ghost`]: the target as a ghost platform, dragged to jog;
//! - [`trail`]: the end-effector's recent path;
//! - [`floor`], [`envelope`], [`statics`]: the floor grid, the axes and the reachable workspace,
//!   built once per robot;
//! - [`renderer`]: the paint callback and its GPU resources (pipelines in `pipelines.rs`).

pub mod camera;
pub mod envelope;
pub mod floor;
pub mod forces;
pub mod ghost;
mod input;
pub mod mesh;
pub mod model;
pub mod overlay;
mod pipelines;
pub mod renderer;
pub mod scene;
pub mod statics;
pub mod trail;

use std::sync::Arc;

use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::{ClientMessage, State};
use egui::{Align2, Color32, FontId, Rect, Sense, Ui};

use crate::panel::fixed;
use camera::OrbitCamera;
use input::Gesture;
use model::RobotModel;
use renderer::SceneCallback;
use statics::StaticScene;
use trail::Trail;

/// The label of the button that puts the camera back where it framed the robot.
pub const RESET_VIEW: &str = "Reset view";
/// The label of the checkbox that shows the reachable workspace.
pub const WORKSPACE: &str = "Workspace";

/// The view's state between frames: the camera, a drag in progress, the recent path, the static
/// parts for the robot, and whether drawing is possible at all.
pub struct View3d {
    camera: OrbitCamera,
    /// Where [`Self::frame`] put the camera: what "Reset view" goes back to.
    framed: OrbitCamera,
    gesture: Option<Gesture>,
    gpu: bool,
    interactive: bool,
    /// Shift+drag pushes and the ghost can be dragged (off while motion commands are locked: a
    /// replay, another operator).
    pushable: bool,
    trail: Trail,
    statics: Option<Arc<StaticScene>>,
    show_envelope: bool,
    /// Where the view was last drawn, points.
    rect: Option<Rect>,
}

impl View3d {
    /// A view drawn on the GPU when `gpu` (the renderer's resources are installed), otherwise a
    /// placeholder. `interactive` lets the mouse move the camera; snapshots keep it fixed.
    pub fn new(gpu: bool, interactive: bool) -> Self {
        let camera = OrbitCamera::framing(0.16, 0.2);
        Self {
            camera,
            framed: camera,
            gesture: None,
            gpu,
            interactive,
            pushable: true,
            trail: Trail::default(),
            statics: None,
            show_envelope: true,
            rect: None,
        }
    }

    /// Lets shift+drag push the platform and the ghost be dragged, or not; a push by hand in
    /// progress is let go.
    pub fn set_pushable(&mut self, pushable: bool) {
        self.pushable = pushable;
    }

    /// Frames the camera on the robot of `kin`, as when its description arrives.
    pub fn frame(&mut self, kin: &DeltaKinematics) {
        let (reach, height) = scene::extent(kin);
        self.camera = OrbitCamera::framing(reach, height);
        self.framed = self.camera;
        self.trail.clear();
    }

    /// Puts the camera back where [`Self::frame`] put it.
    pub fn reset_view(&mut self) {
        self.camera = self.framed;
    }

    /// The camera, as the next frame will use it.
    pub fn camera(&self) -> &OrbitCamera {
        &self.camera
    }

    /// The camera, to set a view: a still frame framed closer than the default (a snapshot's
    /// camera takes no input).
    pub fn camera_mut(&mut self) -> &mut OrbitCamera {
        &mut self.camera
    }

    /// The push by hand in progress, N, if any.
    pub fn hand_force(&self) -> Option<[f64; 3]> {
        match &self.gesture {
            Some(Gesture::Push(hand)) => Some(hand.force()),
            _ => None,
        }
    }

    /// Where a drag of the ghost has the target now, m, if one is going on.
    pub fn ghost_goal(&self) -> Option<[f64; 3]> {
        match &self.gesture {
            Some(Gesture::Ghost(drag)) => Some(drag.goal().into()),
            _ => None,
        }
    }

    /// Takes a state into the trail.
    pub fn observe(&mut self, state: &State) {
        self.trail.observe(state.t, state.ee);
    }

    /// Forgets the trail (the link was lost: what comes next may be another robot's).
    pub fn clear_trail(&mut self) {
        self.trail.clear();
    }

    /// The recent path.
    pub fn trail(&self) -> &Trail {
        &self.trail
    }

    /// Where the view was last drawn, points (None before the first frame): where to point to
    /// press on something in it.
    pub fn rect(&self) -> Option<Rect> {
        self.rect
    }

    /// Whether the workspace envelope is shown.
    pub fn shows_envelope(&self) -> bool {
        self.show_envelope
    }

    /// Fills the rest of `ui` with the view of `state` on `model` (either may be missing).
    /// Returns the commands of a drag: pushes (shift+drag) and targets (the ghost).
    pub fn show(
        &mut self,
        ui: &mut Ui,
        model: Option<&RobotModel>,
        state: Option<&State>,
    ) -> Vec<ClientMessage> {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, Sense::drag());
        self.rect = Some(rect);
        let mut commands = Vec::new();
        if self.interactive {
            self.handle_pointer(ui, &response, rect, model, state, &mut commands);
        }
        if let Some(model) = model
            && self.statics.as_ref().is_none_or(|s| &s.model != model)
        {
            self.statics = Some(StaticScene::new(model));
        }

        let scene = match (model, state) {
            (Some(model), Some(state)) => {
                let ghost_at = ghost::shown_at(self.ghost_drag(), state.target);
                Some(scene::build(model, state, ghost_at))
            }
            _ => None,
        };
        let note = match (&scene, model) {
            (Some(scene), _) => scene.problem.clone(),
            (None, None) => Some("waiting for the robot description".to_owned()),
            (None, Some(_)) => Some("waiting for the robot state".to_owned()),
        };

        let painter = ui.painter_at(rect);
        if self.gpu {
            let (mesh, translucent_from) = scene.map_or_else(Default::default, |s| {
                let mut mesh = s.mesh;
                let from = mesh.indices.len();
                mesh.append(&s.translucent);
                (mesh, from)
            });
            let callback = SceneCallback {
                rect,
                camera: self.camera,
                mesh,
                translucent_from,
                statics: model.and(self.statics.clone()),
                show_envelope: self.show_envelope,
            };
            painter.add(egui_wgpu::Callback::new_paint_callback(rect, callback));
            self.trail.paint(&painter, &self.camera, rect);
            if let Some(state) = state {
                self.label_push(&painter, rect, state);
            }
        } else {
            painter.rect_filled(rect, 0.0, renderer::BACKGROUND);
            let text = "3D view unavailable: no wgpu renderer";
            painter.text(
                rect.center(),
                Align2::CENTER_CENTER,
                text,
                FontId::proportional(16.0),
                Color32::GRAY,
            );
        }

        let margin = egui::vec2(10.0, 8.0);
        if let Some(note) = note {
            let colour = Color32::from_rgb(255, 176, 0);
            painter.text(
                rect.left_top() + margin,
                Align2::LEFT_TOP,
                note,
                FontId::proportional(15.0),
                colour,
            );
        }
        if self.interactive {
            let (hint, colour) = self.hint();
            painter.text(
                rect.left_bottom() + egui::vec2(margin.x, -margin.y),
                Align2::LEFT_BOTTOM,
                hint,
                FontId::proportional(13.0),
                colour,
            );
            self.corner_controls(ui, rect, margin);
        }
        commands
    }

    /// "Reset view" and the "Workspace" checkbox in the view's top right corner.
    fn corner_controls(&mut self, ui: &mut Ui, rect: Rect, margin: egui::Vec2) {
        let corner = Rect::from_min_max(
            egui::pos2(rect.center().x, rect.top() + margin.y),
            egui::pos2(rect.right() - margin.x, rect.top() + margin.y + 24.0),
        );
        let mut strip = ui.new_child(
            egui::UiBuilder::new()
                .max_rect(corner)
                .layout(egui::Layout::right_to_left(egui::Align::Center)),
        );
        if strip.button(RESET_VIEW).clicked() {
            self.reset_view();
        }
        strip.checkbox(&mut self.show_envelope, WORKSPACE);
    }

    /// The line at the bottom of the view: what a drag does, or what the one going on is doing.
    fn hint(&self) -> (String, Color32) {
        let active = Color32::from_rgb(255, 214, 60);
        match &self.gesture {
            Some(Gesture::Push(hand)) => {
                let f = hand.force();
                let text = format!(
                    "pushing by hand: ({}, {}, {}) N, release to let go",
                    fixed(f[0], 2),
                    fixed(f[1], 2),
                    fixed(f[2], 2)
                );
                (text, active)
            }
            Some(Gesture::Ghost(drag)) => {
                let p = drag.goal() * 1e3;
                let text = format!(
                    "moving the target to ({}, {}, {}) mm, release to stay there",
                    fixed(p.x, 1),
                    fixed(p.y, 1),
                    fixed(p.z, 1)
                );
                (text, active)
            }
            _ if self.pushable => (
                "drag: orbit · right/ctrl+drag: pan · scroll: zoom · drag the ghost: move the \
                 target (Alt: height) · shift+drag: push"
                    .to_owned(),
                Color32::GRAY,
            ),
            _ => (
                "drag: orbit · right/ctrl+drag: pan · scroll: zoom".to_owned(),
                Color32::GRAY,
            ),
        }
    }

    /// The push's magnitude beside the tail of its arrow, in newtons.
    fn label_push(&self, painter: &egui::Painter, rect: Rect, state: &State) {
        let Some(arrow) = forces::Arrow::of(state) else {
            return;
        };
        let Some(at) = self.camera.project(rect, arrow.tail()) else {
            return;
        };
        painter.text(
            at + egui::vec2(0.0, -6.0),
            Align2::CENTER_BOTTOM,
            format!("{} N", fixed(arrow.newtons, 2)),
            FontId::proportional(14.0),
            Color32::from_rgb(255, 214, 60),
        );
    }

    fn ghost_drag(&self) -> Option<&ghost::GhostDrag> {
        match &self.gesture {
            Some(Gesture::Ghost(drag)) => Some(drag),
            _ => None,
        }
    }
}

//! The 3D view of the robot: an orbit camera, meshes built from the state, drawn by wgpu through
//! an egui paint callback.
//!
//! - [`camera`]: the orbit camera and its projection;
//! - [`mesh`]: cylinders, cones, spheres, boxes, slabs and tubes as one vertex buffer;
//! - [`model`]: what the view keeps of a robot description (kinematics, springs);
//! - [`scene`]: which parts of the robot go where, from delta-core's kinematics;
//! - [`forces`]: the leg springs and the arrow of the push on the platform;
//! - [`overlay`]: the setpoint and the virtual wall;
//! - [`renderer`]: the paint callback and its GPU resources (pipelines in `pipelines.rs`).

pub mod camera;
pub mod forces;
pub mod mesh;
pub mod model;
pub mod overlay;
mod pipelines;
pub mod renderer;
pub mod scene;

use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::{ClientMessage, State};
use egui::{Align2, Color32, FontId, Response, Sense, Ui};

use crate::panel::fixed;
use crate::push::{self, HandPush};
use camera::OrbitCamera;
use model::RobotModel;
use renderer::SceneCallback;

/// The view's state between frames: the camera, a push by hand in progress, and whether
/// drawing is possible at all.
pub struct View3d {
    camera: OrbitCamera,
    hand: Option<HandPush>,
    gpu: bool,
    interactive: bool,
    /// Shift+drag pushes (off while motion commands are locked: a replay, another operator).
    pushable: bool,
}

impl View3d {
    /// A view drawn on the GPU when `gpu` (the renderer's resources are installed), otherwise a
    /// placeholder. `interactive` lets the mouse move the camera; snapshots keep it fixed.
    pub fn new(gpu: bool, interactive: bool) -> Self {
        Self {
            camera: OrbitCamera::framing(0.16, 0.2),
            hand: None,
            gpu,
            interactive,
            pushable: true,
        }
    }

    /// Lets shift+drag push the platform, or not; a push by hand in progress is let go.
    pub fn set_pushable(&mut self, pushable: bool) {
        self.pushable = pushable;
    }

    /// Frames the camera on the robot of `kin`, as when its description arrives.
    pub fn frame(&mut self, kin: &DeltaKinematics) {
        let (reach, height) = scene::extent(kin);
        self.camera = OrbitCamera::framing(reach, height);
    }

    /// The camera, as the next frame will use it.
    pub fn camera(&self) -> &OrbitCamera {
        &self.camera
    }

    /// The push by hand in progress, N, if any.
    pub fn hand_force(&self) -> Option<[f64; 3]> {
        self.hand.map(|h| h.force())
    }

    /// Fills the rest of `ui` with the view of `state` on `model` (either may be missing).
    /// Returns the push commands of a shift+drag.
    pub fn show(
        &mut self,
        ui: &mut Ui,
        model: Option<&RobotModel>,
        state: Option<&State>,
    ) -> Vec<ClientMessage> {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, Sense::drag());
        let mut commands = Vec::new();
        if self.interactive {
            self.handle_pointer(ui, &response, &mut commands);
        }

        let scene = match (model, state) {
            (Some(model), Some(state)) => Some(scene::build(model, state)),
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
            };
            painter.add(egui_wgpu::Callback::new_paint_callback(rect, callback));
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
            let (hint, colour) = match self.hand_force() {
                Some(f) => (
                    format!(
                        "pushing by hand: ({}, {}, {}) N, release to let go",
                        fixed(f[0], 2),
                        fixed(f[1], 2),
                        fixed(f[2], 2)
                    ),
                    Color32::from_rgb(255, 214, 60),
                ),
                None if self.pushable => (
                    "drag to orbit, scroll to zoom, shift+drag to push the platform".to_owned(),
                    Color32::GRAY,
                ),
                None => ("drag to orbit, scroll to zoom".to_owned(), Color32::GRAY),
            };
            painter.text(
                rect.left_bottom() + egui::vec2(margin.x, -margin.y),
                Align2::LEFT_BOTTOM,
                hint,
                FontId::proportional(13.0),
                colour,
            );
        }
        commands
    }

    /// Drag orbits the camera, scroll zooms; a drag begun with shift held pushes the platform
    /// instead, in the plane of the screen, until the button is let go (whatever shift does in
    /// between). Any frame in which that drag is no longer going on (button up, pointer gone,
    /// the window lost the pointer) releases the push, so a push by hand never outlives the hand.
    fn handle_pointer(&mut self, ui: &Ui, response: &Response, commands: &mut Vec<ClientMessage>) {
        let (now, shift, origin) =
            ui.input(|i| (i.time, i.modifiers.shift, i.pointer.press_origin()));
        if response.drag_started() && shift && self.pushable {
            self.hand = Some(HandPush::default());
        }
        match (&mut self.hand, response.dragged() && self.pushable) {
            (Some(hand), true) => {
                if let (Some(origin), Some(pos)) = (origin, response.interact_pointer_pos()) {
                    let drag = pos - origin;
                    let (right, up) = self.camera.screen_axes();
                    let force = push::hand_force(right, up, drag.x, drag.y);
                    commands.extend(hand.update(force, now));
                    if let Some(wait) = hand.due_in(now) {
                        ui.ctx().request_repaint_after_secs(wait as f32);
                    }
                }
            }
            (Some(_), false) => {
                self.hand = None;
                commands.push(push::release());
            }
            (None, _) if response.dragged() => {
                let delta = response.drag_delta();
                self.camera.drag(delta.x, delta.y);
            }
            (None, _) => {}
        }
        if response.hovered() {
            let (scroll, pinch) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
            self.camera.zoom(scroll, pinch);
        }
    }
}

//! The 3D view of the robot: an orbit camera, meshes built from the state, drawn by wgpu through
//! an egui paint callback.
//!
//! - [`camera`]: the orbit camera and its projection;
//! - [`mesh`]: cylinders, spheres, boxes and slabs as one vertex buffer;
//! - [`scene`]: which parts of the robot go where, from delta-core's kinematics;
//! - [`renderer`]: the paint callback and its GPU resources (pipelines in `pipelines.rs`).

pub mod camera;
pub mod mesh;
mod pipelines;
pub mod renderer;
pub mod scene;

use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::State;
use egui::{Align2, Color32, FontId, Sense, Ui};

use camera::OrbitCamera;
use renderer::SceneCallback;

/// The view's state between frames: the camera, and whether drawing is possible at all.
pub struct View3d {
    camera: OrbitCamera,
    gpu: bool,
    interactive: bool,
}

impl View3d {
    /// A view drawn on the GPU when `gpu` (the renderer's resources are installed), otherwise a
    /// placeholder. `interactive` lets the mouse move the camera; snapshots keep it fixed.
    pub fn new(gpu: bool, interactive: bool) -> Self {
        Self {
            camera: OrbitCamera::framing(0.16, 0.2),
            gpu,
            interactive,
        }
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

    /// Fills the rest of `ui` with the view of `state` on `kin` (either may be missing).
    pub fn show(&mut self, ui: &mut Ui, kin: Option<&DeltaKinematics>, state: Option<&State>) {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, Sense::drag());
        if self.interactive {
            if response.dragged() {
                let delta = response.drag_delta();
                self.camera.drag(delta.x, delta.y);
            }
            if response.hovered() {
                let (scroll, pinch) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
                self.camera.zoom(scroll, pinch);
            }
        }

        let scene = match (kin, state) {
            (Some(kin), Some(state)) => Some(scene::build(kin, state)),
            _ => None,
        };
        let note = match (&scene, kin) {
            (Some(scene), _) => scene.problem.clone(),
            (None, None) => Some("waiting for the robot description".to_owned()),
            (None, Some(_)) => Some("waiting for the robot state".to_owned()),
        };

        let painter = ui.painter_at(rect);
        if self.gpu {
            let mesh = scene.map(|s| s.mesh).unwrap_or_default();
            let callback = SceneCallback {
                rect,
                camera: self.camera,
                mesh,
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
            let hint = "drag to orbit, scroll to zoom";
            painter.text(
                rect.left_bottom() + egui::vec2(margin.x, -margin.y),
                Align2::LEFT_BOTTOM,
                hint,
                FontId::proportional(13.0),
                Color32::GRAY,
            );
        }
    }
}

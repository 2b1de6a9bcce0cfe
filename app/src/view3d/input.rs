//! What a drag on the 3D view does, decided when it begins and kept until the button is let go:
//!
//! - shift+drag pushes the platform, in the plane of the screen ([`crate::push`]);
//! - right-, middle- or ctrl/cmd+drag pans: the orbit centre moves in the view plane;
//! - a drag begun on the ghost target moves the target ([`super::ghost`]; Alt: up and down);
//! - any other drag orbits; scroll and pinch zoom.
//!
//! Any frame in which the drag is no longer going on (button up, pointer gone, the window lost
//! the pointer) ends it: a push is released, a ghost sends where it was let go. So a push by hand
//! never outlives the hand. While motion commands are locked neither a push nor a ghost drag
//! starts, and one under way is dropped (a push released).

use delta_core::protocol::{ClientMessage, State};
use egui::{PointerButton, Rect, Response, Ui};
use nalgebra::Vector3;

use super::View3d;
use super::ghost::{self, GhostDrag};
use super::model::RobotModel;
use crate::push::{self, HandPush};

/// A drag in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gesture {
    /// Turning the camera.
    Orbit,
    /// Moving the orbit centre.
    Pan,
    /// Pushing the platform by hand.
    Push(HandPush),
    /// Moving the ghost target.
    Ghost(GhostDrag),
}

impl View3d {
    /// Follows the pointer on the view `rect` for one frame; pushes the commands it sends.
    pub(super) fn handle_pointer(
        &mut self,
        ui: &Ui,
        response: &Response,
        rect: Rect,
        model: Option<&RobotModel>,
        state: Option<&State>,
        commands: &mut Vec<ClientMessage>,
    ) {
        let (now, modifiers, origin) =
            ui.input(|i| (i.time, i.modifiers, i.pointer.press_origin()));
        if response.drag_started() {
            let panning = response.dragged_by(PointerButton::Secondary)
                || response.dragged_by(PointerButton::Middle)
                || modifiers.command
                || modifiers.ctrl;
            let ghost = match (origin, state) {
                (Some(origin), Some(state)) if self.pushable && model.is_some() => {
                    let target = Vector3::from(state.target);
                    ghost::picks(&self.camera, rect, origin, target)
                        .then(|| {
                            GhostDrag::begin(&self.camera, rect, origin, target, modifiers.alt)
                        })
                        .flatten()
                }
                _ => None,
            };
            self.gesture = Some(if modifiers.shift && self.pushable {
                Gesture::Push(HandPush::default())
            } else if panning {
                Gesture::Pan
            } else if let Some(drag) = ghost {
                Gesture::Ghost(drag)
            } else {
                Gesture::Orbit
            });
        }
        let dragging = response.dragged();
        let pointer = response.interact_pointer_pos();
        self.gesture = match self.gesture.take() {
            Some(Gesture::Push(mut hand)) if dragging && self.pushable => {
                if let (Some(origin), Some(pos)) = (origin, pointer) {
                    let drag = pos - origin;
                    let (right, up) = self.camera.screen_axes();
                    let force = push::hand_force(right, up, drag.x, drag.y);
                    commands.extend(hand.update(force, now));
                    if let Some(wait) = hand.due_in(now) {
                        ui.ctx().request_repaint_after_secs(wait as f32);
                    }
                }
                Some(Gesture::Push(hand))
            }
            Some(Gesture::Push(_)) => {
                commands.push(push::release());
                None
            }
            Some(Gesture::Ghost(mut drag)) if dragging && self.pushable => {
                if let (Some(pos), Some(model)) = (pointer, model) {
                    commands.extend(drag.update(&self.camera, rect, pos, &model.kin, now));
                    if let Some(wait) = drag.due_in(now) {
                        ui.ctx().request_repaint_after_secs(wait as f32);
                    }
                }
                Some(Gesture::Ghost(drag))
            }
            Some(Gesture::Ghost(drag)) => {
                if self.pushable {
                    commands.extend(drag.finish(now));
                }
                None
            }
            Some(Gesture::Orbit) if dragging => {
                let delta = response.drag_delta();
                self.camera.drag(delta.x, delta.y);
                Some(Gesture::Orbit)
            }
            Some(Gesture::Pan) if dragging => {
                let delta = response.drag_delta();
                self.camera.pan(delta.x, delta.y, rect.height());
                Some(Gesture::Pan)
            }
            Some(Gesture::Orbit | Gesture::Pan) | None => None,
        };
        if response.hovered() {
            let (scroll, pinch) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
            self.camera.zoom(scroll, pinch);
        }
    }
}

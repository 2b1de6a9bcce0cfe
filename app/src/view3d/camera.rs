//! An orbit camera around the robot: drag to turn, pan to move the centre, scroll to zoom. Z is
//! up, as in the robot frame. It also maps between the view's screen points and the robot frame
//! (projecting a point, casting a ray through a pixel), for labels and for dragging the target.

use egui::{Pos2, Rect};
use nalgebra::{Matrix4, Point3, Vector3};

/// Where the eye is, as angles and a distance about a fixed point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    /// Azimuth of the eye about +Z, from +X, rad.
    pub yaw: f32,
    /// Elevation of the eye above the XY plane, rad.
    pub pitch: f32,
    /// Eye to `target`, m.
    pub distance: f32,
    /// The point the eye looks at and orbits, robot frame, m.
    pub target: [f32; 3],
    /// Vertical field of view, rad.
    pub fov_y: f32,
}

/// Keeps the eye off the poles, where "up" is undefined.
const PITCH_LIMIT: f32 = 1.45;
/// Radians per point of drag.
const DRAG_SPEED: f32 = 0.008;
/// The zoom range, eye to centre, m.
const MIN_DISTANCE: f32 = 0.05;
const MAX_DISTANCE: f32 = 10.0;
/// Scale of the distance per point of scroll (exponential, so zoom feels even at any distance).
const SCROLL_SPEED: f32 = 0.0015;

impl OrbitCamera {
    /// A three-quarter view that fits a robot whose links reach about `reach` metres from the
    /// base centre and whose platform sits about `height` metres above the base.
    pub fn framing(reach: f32, height: f32) -> Self {
        let fov_y = 30f32.to_radians();
        let extent = (2.0 * reach).max(height) * 1.25;
        Self {
            // Off every leg's plane, so no leg hides behind another.
            yaw: (-35f32).to_radians(),
            pitch: 24f32.to_radians(),
            distance: (0.5 * extent / (0.5 * fov_y).tan()).max(0.05),
            target: [0.0, 0.0, 0.5 * height],
            fov_y,
        }
    }

    /// Applies a mouse drag of `(dx, dy)` points: right turns the view, down raises the eye.
    pub fn drag(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * DRAG_SPEED;
        self.pitch = (self.pitch + dy * DRAG_SPEED).clamp(-PITCH_LIMIT, PITCH_LIMIT);
    }

    /// Moves the orbit centre in the view plane by a drag of `(dx, dy)` points on a view
    /// `view_height` points tall: the point under the cursor stays under it (at the centre's
    /// depth), as a grab-and-move pan feels. Nonsense input moves nothing.
    pub fn pan(&mut self, dx: f32, dy: f32, view_height: f32) {
        if !(dx.is_finite() && dy.is_finite() && view_height.is_finite() && view_height > 1.0) {
            return;
        }
        let metres_per_point = 2.0 * self.distance * (0.5 * self.fov_y).tan() / view_height;
        let (right, up) = self.screen_axes();
        let shift = metres_per_point * (-dx * right + dy * up);
        let moved = Vector3::from(self.target) + shift;
        // Never further than the zoom range from the robot, so the view cannot get lost.
        if moved.iter().all(|c| c.is_finite()) && moved.norm() <= MAX_DISTANCE {
            self.target = moved.into();
        }
    }

    /// Zooms by `scroll` points of wheel (positive: closer) and a pinch `factor` (>1: closer).
    pub fn zoom(&mut self, scroll: f32, factor: f32) {
        let factor = if factor.is_finite() && factor > 0.0 {
            factor
        } else {
            1.0
        };
        self.distance = (self.distance * (-scroll * SCROLL_SPEED).exp() / factor)
            .clamp(MIN_DISTANCE, MAX_DISTANCE);
    }

    /// The eye position, robot frame.
    pub fn eye(&self) -> Point3<f32> {
        let [x, y, z] = self.target;
        let (sp, cp) = self.pitch.sin_cos();
        let (sy, cy) = self.yaw.sin_cos();
        Point3::new(x, y, z) + self.distance * Vector3::new(cp * cy, cp * sy, sp)
    }

    /// The screen's right and up directions in the world, unit vectors: what a drag across the
    /// view means in the robot frame.
    pub fn screen_axes(&self) -> (Vector3<f32>, Vector3<f32>) {
        let [x, y, z] = self.target;
        let forward = (Point3::new(x, y, z) - self.eye())
            .try_normalize(1e-9)
            .unwrap_or_else(|| -Vector3::z());
        let right = forward
            .cross(&Vector3::z())
            .try_normalize(1e-6)
            .unwrap_or_else(Vector3::x);
        (right, right.cross(&forward))
    }

    /// Clip-from-world for a viewport of aspect `width / height` (wgpu depth range 0..1).
    pub fn view_proj(&self, aspect: f32) -> Matrix4<f32> {
        let [x, y, z] = self.target;
        let view = Matrix4::look_at_rh(&self.eye(), &Point3::new(x, y, z), &Vector3::z());
        let near = (self.distance * 0.02).max(1e-3);
        let far = self.distance * 10.0 + 1.0;
        perspective_zo(self.fov_y, aspect.max(1e-3), near, far) * view
    }

    /// Where the robot-frame point `p` appears in the view `rect` (points), or `None` when it is
    /// behind the eye or not finite.
    pub fn project(&self, rect: Rect, p: Vector3<f32>) -> Option<Pos2> {
        let clip = self.view_proj(rect.aspect_ratio()) * p.push(1.0);
        if !(clip.w > 1e-6 && clip.iter().all(|c| c.is_finite())) {
            return None;
        }
        let ndc = clip.xy() / clip.w;
        Some(Pos2::new(
            rect.center().x + 0.5 * ndc.x * rect.width(),
            rect.center().y - 0.5 * ndc.y * rect.height(),
        ))
    }

    /// The ray from the eye through `pos` in the view `rect`: its origin and unit direction,
    /// robot frame. The inverse of [`Self::project`].
    pub fn ray(&self, rect: Rect, pos: Pos2) -> (Vector3<f32>, Vector3<f32>) {
        let eye = self.eye().coords;
        let forward = (Vector3::from(self.target) - eye)
            .try_normalize(1e-9)
            .unwrap_or_else(|| -Vector3::z());
        let (right, up) = self.screen_axes();
        let half_h = (0.5 * self.fov_y).tan();
        let half_w = half_h * rect.aspect_ratio().max(1e-3);
        let nx = (pos.x - rect.center().x) / (0.5 * rect.width().max(1.0));
        let ny = (rect.center().y - pos.y) / (0.5 * rect.height().max(1.0));
        let dir = (forward + nx * half_w * right + ny * half_h * up)
            .try_normalize(1e-9)
            .unwrap_or(forward);
        (eye, dir)
    }

    /// Direction towards the key light, world frame: above and to the left of the eye, so the
    /// faces turned to the viewer are lit however the view is turned.
    pub fn light_direction(&self) -> Vector3<f32> {
        let [x, y, z] = self.target;
        let to_eye = (self.eye() - Point3::new(x, y, z)).normalize();
        let right = to_eye
            .cross(&Vector3::z())
            .try_normalize(1e-6)
            .unwrap_or_else(Vector3::x);
        (to_eye + 0.6 * Vector3::<f32>::z() + 0.5 * right).normalize()
    }
}

/// Right-handed perspective projection onto wgpu's clip space (depth 0 at `near`, 1 at `far`).
fn perspective_zo(fov_y: f32, aspect: f32, near: f32, far: f32) -> Matrix4<f32> {
    let f = 1.0 / (0.5 * fov_y).tan();
    let depth = far / (near - far);
    #[rustfmt::skip]
    let m = Matrix4::new(
        f / aspect, 0.0, 0.0, 0.0,
        0.0, f, 0.0, 0.0,
        0.0, 0.0, depth, near * depth,
        0.0, 0.0, -1.0, 0.0,
    );
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_projects_to_the_centre_and_inside_the_depth_range() {
        let camera = OrbitCamera::framing(0.16, 0.2);
        let [x, y, z] = camera.target;
        let clip = camera.view_proj(1.6) * nalgebra::Vector4::new(x, y, z, 1.0);
        let ndc = clip.xyz() / clip.w;
        assert!(ndc.x.abs() < 1e-5 && ndc.y.abs() < 1e-5, "{ndc:?}");
        assert!((0.0..1.0).contains(&ndc.z), "{ndc:?}");
    }

    #[test]
    fn up_is_up_on_screen() {
        let camera = OrbitCamera::framing(0.16, 0.2);
        let [x, y, z] = camera.target;
        let clip = camera.view_proj(1.0) * nalgebra::Vector4::new(x, y, z + 0.05, 1.0);
        assert!(clip.y / clip.w > 0.0);
    }

    #[test]
    fn screen_axes_match_the_projection() {
        let camera = OrbitCamera::framing(0.16, 0.2);
        let [x, y, z] = camera.target;
        let (right, up) = camera.screen_axes();
        assert!((right.norm() - 1.0).abs() < 1e-5 && right.dot(&up).abs() < 1e-5);
        let project = |d: Vector3<f32>| {
            let p = Vector3::new(x, y, z) + 0.01 * d;
            let clip = camera.view_proj(1.0) * p.push(1.0);
            clip.xy() / clip.w
        };
        let (r, u) = (project(right), project(up));
        assert!(r.x > 0.0 && r.y.abs() < 1e-5, "{r:?}");
        assert!(u.y > 0.0 && u.x.abs() < 1e-5, "{u:?}");
    }

    #[test]
    fn pan_moves_the_centre_in_the_view_plane_and_keeps_the_view() {
        let mut camera = OrbitCamera::framing(0.16, 0.2);
        let before = camera;
        let (right, up) = camera.screen_axes();
        camera.pan(100.0, 0.0, 500.0);
        let shift = Vector3::from(camera.target) - Vector3::from(before.target);
        // Dragging right moves the scene right: the centre goes left, in the view plane.
        assert!(shift.dot(&right) < -1e-4, "{shift:?}");
        assert!(shift.dot(&up).abs() < 1e-6, "{shift:?}");
        assert_eq!(
            (camera.yaw, camera.pitch, camera.distance),
            (before.yaw, before.pitch, before.distance)
        );
        camera.pan(f32::NAN, 0.0, 500.0);
        camera.pan(1e30, 0.0, 500.0);
        assert!(Vector3::from(camera.target).norm() <= MAX_DISTANCE);
    }

    #[test]
    fn a_ray_through_a_projected_point_passes_through_it() {
        let camera = OrbitCamera::framing(0.16, 0.2);
        let rect = Rect::from_min_size(Pos2::new(360.0, 0.0), egui::vec2(920.0, 580.0));
        let p = Vector3::new(0.03, -0.02, 0.15);
        let pos = camera.project(rect, p).expect("in front of the eye");
        assert!(rect.contains(pos), "{pos:?}");
        let (origin, dir) = camera.ray(rect, pos);
        let to_p = p - origin;
        let miss = (to_p - to_p.dot(&dir) * dir).norm();
        assert!(miss < 1e-5, "{miss}");
        let behind = 2.0 * camera.eye().coords - Vector3::from(camera.target);
        assert_eq!(camera.project(rect, behind), None);
    }

    #[test]
    fn controls_stay_in_range() {
        let mut camera = OrbitCamera::framing(0.16, 0.2);
        camera.drag(0.0, 1e6);
        assert!(camera.pitch <= PITCH_LIMIT);
        camera.zoom(1e9, f32::NAN);
        assert!(camera.distance >= 0.05 && camera.distance.is_finite());
    }
}

//! The target as a ghost platform, and jogging by dragging it.
//!
//! The ghost is the platform triangle where the target would put it (the platform only
//! translates, so its joints are the target plus each leg's fixed offset), see-through and a
//! little larger than the platform, so where target and platform agree it wraps the platform.
//!
//! Press on the ghost (within [`PICK_RADIUS`] points of its centre on screen) and drag: the ghost
//! follows the pointer in the horizontal plane through the target, or with Alt held, up and
//! down (in the vertical plane facing the eye). The goal is clamped to the reachable workspace
//! along the move, as the server clamps a jog, and sent as an absolute `target` command at most
//! every [`SEND_INTERVAL_S`] while dragging and once more on release, so the robot follows the
//! hand and ends exactly where the ghost was let go.

use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::{ClientMessage, Target};
use egui::{Color32, Pos2, Rect};
use nalgebra::Vector3;

use super::camera::OrbitCamera;
use super::mesh::{Mesh, lin, v};

/// How near its centre a press picks the ghost, points.
pub const PICK_RADIUS: f32 = 24.0;
/// The least time between target commands while dragging, s.
const SEND_INTERVAL_S: f64 = 0.1;
/// The least move worth a new target command, m.
const SEND_RESOLUTION_M: f64 = 0.0002;
/// The ghost's colour and opacity (linear alpha): the target's magenta.
const GHOST: Color32 = Color32::from_rgb(236, 64, 208);
const GHOST_ALPHA: f32 = 0.35;
/// The ghost's size against the platform's, and its thickness, m.
const GHOST_SCALE: f64 = 1.12;
const GHOST_THICKNESS: f32 = 0.007;

/// The ghost platform at `target` (m) into `translucent`; nothing for a target not finite.
pub fn ghost(translucent: &mut Mesh, kin: &DeltaKinematics, target: Vector3<f64>) {
    if !target.iter().all(|c| c.is_finite()) {
        return;
    }
    let corners = [0, 1, 2]
        .map(|leg| v(&(target + GHOST_SCALE * (kin.platform_joint(leg, &target) - target))));
    let mut colour = lin(GHOST);
    colour[3] = GHOST_ALPHA;
    translucent.slab(corners, GHOST_THICKNESS, colour);
}

/// True when a press at `pos` in the view `rect` picks the ghost at `target`.
pub fn picks(camera: &OrbitCamera, rect: Rect, pos: Pos2, target: Vector3<f64>) -> bool {
    camera
        .project(rect, v(&target))
        .is_some_and(|centre| centre.distance(pos) <= PICK_RADIUS)
}

/// A drag of the ghost in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GhostDrag {
    /// The target when the drag began, m.
    start: Vector3<f64>,
    /// Where the press hit the drag plane, less the start: the ghost keeps this offset from the
    /// pointer, so it does not jump to the pointer on the first move.
    grab: Vector3<f64>,
    /// Up and down (Alt) rather than across.
    vertical: bool,
    /// Where the ghost is now, m.
    goal: Vector3<f64>,
    /// The goal last sent and when (app time, s).
    sent: Option<(Vector3<f64>, f64)>,
}

impl GhostDrag {
    /// A drag of the ghost at `target` from a press at `pos`; `vertical` moves it up and down.
    /// None when the press does not meet the drag plane (the eye level with it).
    pub fn begin(
        camera: &OrbitCamera,
        rect: Rect,
        pos: Pos2,
        target: Vector3<f64>,
        vertical: bool,
    ) -> Option<Self> {
        let hit = hit(camera, rect, pos, target, vertical)?;
        Some(Self {
            start: target,
            grab: hit - target,
            vertical,
            goal: target,
            sent: None,
        })
    }

    /// Where the ghost is now, m.
    pub fn goal(&self) -> Vector3<f64> {
        self.goal
    }

    /// Follows the pointer at `pos` at app time `now` (s); returns the target command, if one
    /// is due. The goal stays inside the workspace of `kin`.
    pub fn update(
        &mut self,
        camera: &OrbitCamera,
        rect: Rect,
        pos: Pos2,
        kin: &DeltaKinematics,
        now: f64,
    ) -> Option<ClientMessage> {
        if let Some(hit) = hit(camera, rect, pos, self.start, self.vertical) {
            let mut wanted = hit - self.grab;
            if self.vertical {
                wanted.x = self.start.x;
                wanted.y = self.start.y;
            } else {
                wanted.z = self.start.z;
            }
            if let Ok(clamped) = kin.clamp_towards(&self.start, &wanted) {
                self.goal = clamped.p;
            }
        }
        let due = self.sent.is_none_or(|(_, at)| now - at >= SEND_INTERVAL_S);
        (due && self.pending()).then(|| self.send(now))
    }

    /// The command that ends the drag: the goal, unless it was sent already or never moved.
    pub fn finish(mut self, now: f64) -> Option<ClientMessage> {
        let unsent = self.sent.is_none_or(|(last, _)| last != self.goal);
        (unsent && self.moved()).then(|| self.send(now))
    }

    /// Seconds until a command is due, while one is held back by the interval.
    pub fn due_in(&self, now: f64) -> Option<f64> {
        let (_, at) = self.sent?;
        self.pending()
            .then(|| (at + SEND_INTERVAL_S - now).max(0.0))
    }

    /// True when the ghost has moved far enough from what was last sent to be worth a command.
    fn pending(&self) -> bool {
        let from = self.sent.map_or(self.start, |(last, _)| last);
        (self.goal - from).norm() >= SEND_RESOLUTION_M
    }

    /// True once the ghost has been sent somewhere, or has moved far enough to be worth it.
    fn moved(&self) -> bool {
        self.sent.is_some() || self.pending()
    }

    fn send(&mut self, now: f64) -> ClientMessage {
        self.sent = Some((self.goal, now));
        let [x, y, z] = self.goal.into();
        ClientMessage::Target(Target { x, y, z })
    }
}

/// Where the ray through `pos` meets the drag plane through `through`: horizontal, or vertical
/// and facing the eye. None when it misses (parallel, or behind the eye).
fn hit(
    camera: &OrbitCamera,
    rect: Rect,
    pos: Pos2,
    through: Vector3<f64>,
    vertical: bool,
) -> Option<Vector3<f64>> {
    let (origin, dir) = camera.ray(rect, pos);
    let (origin, dir) = (origin.cast::<f64>(), dir.cast::<f64>());
    let normal = if vertical {
        Vector3::new(dir.x, dir.y, 0.0).try_normalize(1e-9)?
    } else {
        Vector3::z()
    };
    let facing = dir.dot(&normal);
    if facing.abs() < 1e-3 {
        return None;
    }
    let t = (through - origin).dot(&normal) / facing;
    (t > 0.0 && t.is_finite()).then(|| origin + t * dir)
}

/// The ghost's centre, robot frame, for drawing: where it is dragged to, else the target.
pub fn shown_at(drag: Option<&GhostDrag>, target: [f64; 3]) -> Vector3<f64> {
    drag.map_or_else(|| Vector3::from(target), GhostDrag::goal)
}

#[cfg(test)]
mod tests {
    use delta_core::robot::RobotDescription;

    use super::*;

    /// The default camera on a view the size of the app's.
    fn view() -> (OrbitCamera, Rect) {
        let camera = OrbitCamera::framing(0.16, 0.2);
        let rect = Rect::from_min_size(Pos2::new(360.0, 0.0), egui::vec2(920.0, 580.0));
        (camera, rect)
    }

    fn kin() -> DeltaKinematics {
        DeltaKinematics::new(&RobotDescription::vca_delta().geometry)
    }

    fn home() -> Vector3<f64> {
        kin().home().expect("home").p
    }

    #[test]
    fn the_ghost_wraps_the_platform_at_the_target() {
        let kin = kin();
        let mut mesh = Mesh::default();
        ghost(&mut mesh, &kin, home());
        assert!(!mesh.is_empty());
        assert!(mesh.vertices.iter().all(|v| v.color[3] < 1.0));
        let mut none = Mesh::default();
        ghost(&mut none, &kin, Vector3::new(f64::NAN, 0.0, 0.0));
        assert!(none.is_empty());
    }

    #[test]
    fn a_press_on_the_ghost_picks_it_and_one_beside_it_does_not() {
        let (camera, rect) = view();
        let centre = camera.project(rect, v(&home())).expect("visible");
        assert!(picks(&camera, rect, centre, home()));
        assert!(picks(
            &camera,
            rect,
            centre + egui::vec2(15.0, 10.0),
            home()
        ));
        assert!(!picks(
            &camera,
            rect,
            centre + egui::vec2(40.0, 0.0),
            home()
        ));
    }

    #[test]
    fn dragging_moves_the_goal_across_or_up_and_sends_targets_in_the_workspace() {
        let (camera, rect) = view();
        let kin = kin();
        let centre = camera.project(rect, v(&home())).expect("visible");
        let mut drag = GhostDrag::begin(&camera, rect, centre, home(), false).expect("hits");
        assert_eq!(
            drag.update(&camera, rect, centre, &kin, 0.0),
            None,
            "not moved yet"
        );
        let sent = drag.update(&camera, rect, centre + egui::vec2(20.0, 0.0), &kin, 0.01);
        let Some(ClientMessage::Target(t)) = sent else {
            panic!("{sent:?}");
        };
        let (right, _) = camera.screen_axes();
        let moved = Vector3::new(t.x, t.y, t.z) - home();
        assert!(moved.z.abs() < 1e-9, "across: {moved:?}");
        assert!(
            moved.dot(&right.cast::<f64>()) > 1e-3,
            "with the pointer: {moved:?}"
        );
        assert!(kin.is_reachable(&Vector3::new(t.x, t.y, t.z)));
        // Held back until the interval has passed, then sent; the release sends the rest.
        let far = centre + egui::vec2(400.0, 0.0);
        assert_eq!(drag.update(&camera, rect, far, &kin, 0.05), None);
        assert!(drag.due_in(0.05).is_some());
        let last = drag.finish(0.06);
        let Some(ClientMessage::Target(t)) = last else {
            panic!("{last:?}");
        };
        assert!(
            kin.is_reachable(&Vector3::new(t.x, t.y, t.z)),
            "clamped: {t:?}"
        );

        let mut up = GhostDrag::begin(&camera, rect, centre, home(), true).expect("hits");
        let sent = up.update(&camera, rect, centre - egui::vec2(0.0, 10.0), &kin, 0.0);
        let Some(ClientMessage::Target(t)) = sent else {
            panic!("{sent:?}");
        };
        assert_eq!([t.x, t.y], [home().x, home().y]);
        assert!(t.z > home().z, "up the screen is up: {t:?}");
    }

    #[test]
    fn a_drag_let_go_where_it_began_sends_nothing() {
        let (camera, rect) = view();
        let centre = camera.project(rect, v(&home())).expect("visible");
        let mut drag = GhostDrag::begin(&camera, rect, centre, home(), false).expect("hits");
        let _ = drag.update(&camera, rect, centre, &kin(), 0.0);
        assert_eq!(drag.finish(0.1), None);
    }
}

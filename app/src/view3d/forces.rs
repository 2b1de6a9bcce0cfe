//! The forces on the robot as parts of the 3D view: each leg's tension spring, and an arrow for
//! the external push on the platform.
//!
//! Spring geometry is the static model's (delta-core `statics::loads::spring`, VCA paper §2.3): in the
//! plane of leg i (radial u_i, up Z) the fixed end is S_i = B_i + base_mount[0]·u_i +
//! base_mount[1]·Z and the link end P_i = B_i + link_mount·(cos θ_i·u_i + sin θ_i·Z), θ_i the
//! measured angle. So the drawn spring stretches exactly as the modelled one does.

use delta_core::protocol::State;
use delta_core::robot::Spring;
use egui::Color32;
use nalgebra::Vector3;

use super::mesh::{Mesh, Vec3, lin, orthonormal_pair, v};
use super::model::RobotModel;
use crate::push::MIN_FORCE_N;

/// Turns of the coil: fixed, so the pitch stretches with the spring as a real one does.
const COIL_TURNS: f32 = 10.0;
/// Radius of the coil about its axis, m.
const COIL_RADIUS: f32 = 0.003;
/// Radius of the spring wire, m.
const WIRE_RADIUS: f32 = 0.0007;
/// Polyline points per turn of the coil (smooth enough at the default zoom).
const POINTS_PER_TURN: f32 = 16.0;
/// Faces around the wire.
const WIRE_SEGMENTS: u32 = 8;
/// The straight hook at each end of the spring, m.
const HOOK: f32 = 0.004;
/// Half-extents of the fixed mount block at S_i along u, w, Z, m.
const MOUNT_HALF: [f32; 3] = [0.005, 0.006, 0.004];
/// Radius of the bracket that carries the mount block from the actuator housing, m.
const BRACKET_RADIUS: f32 = 0.002;

/// Spring colours (sRGB): steel when slack, orange at full-scale tension.
const SPRING_SLACK: Color32 = Color32::from_rgb(150, 156, 168);
const SPRING_TAUT: Color32 = Color32::from_rgb(255, 140, 20);
const MOUNT: Color32 = Color32::from_rgb(70, 75, 86);

/// Arrow length per newton of push, m/N (15 mm per N).
pub const ARROW_M_PER_N: f32 = 0.015;
/// Shortest and longest arrow, m: a faint push stays visible, a hard one stays in the frame.
const ARROW_MIN_LENGTH: f32 = 0.025;
const ARROW_MAX_LENGTH: f32 = 0.15;
const ARROW_SHAFT_RADIUS: f32 = 0.0025;
const ARROW_HEAD_RADIUS: f32 = 0.0065;
const ARROW_HEAD_LENGTH: f32 = 0.018;
/// Arrow colours (sRGB): a red shaft and a yellow head, unlike any part of the robot.
const ARROW_SHAFT: Color32 = Color32::from_rgb(235, 50, 50);
const ARROW_HEAD: Color32 = Color32::from_rgb(255, 214, 60);

/// One tension spring per leg, from a mount block on a bracket under the actuator to the upper
/// link, tinted from steel (slack) to orange by the tension the state reports. A robot with no
/// spring (stiffness 0) draws none; a non-finite θ draws the mount but not the coil.
pub fn springs(mesh: &mut Mesh, model: &RobotModel, state: &State) {
    let spring = &model.spring;
    // Validation keeps the stiffness finite and non-negative; 0 is a robot without springs.
    if spring.stiffness.is_nan() || spring.stiffness <= 0.0 {
        return;
    }
    for (leg, joint) in model.kin.legs().iter().zip(&state.joints) {
        let z = Vector3::z();
        let corner = leg.base + spring.base_mount[1] * z;
        let fixed = corner + spring.base_mount[0] * leg.u;
        let (sin, cos) = joint.theta.sin_cos();
        let link = leg.base + spring.link_mount * (cos * leg.u + sin * z);

        // The bracket: down (or up) from the actuator axis to the mount's height, then out.
        mesh.cylinder(v(&leg.base), v(&corner), BRACKET_RADIUS, lin(MOUNT));
        mesh.cylinder(v(&corner), v(&fixed), BRACKET_RADIUS, lin(MOUNT));
        mesh.cuboid(
            v(&fixed),
            [v(&leg.u), v(&leg.w), Vec3::z()],
            MOUNT_HALF,
            lin(MOUNT),
        );

        let share = (joint.spring_force / model.spring_full_scale_n).clamp(0.0, 1.0);
        let share = if share.is_finite() { share as f32 } else { 0.0 };
        mesh.tube(
            &coil(v(&fixed), v(&link)),
            WIRE_RADIUS,
            WIRE_SEGMENTS,
            mix(SPRING_SLACK, SPRING_TAUT, share),
        );
    }
}

/// The lowest point of a spring's fixed mount block, m (what the floor must stay under).
pub fn lowest_mount(spring: &Spring) -> f32 {
    (spring.base_mount[1] as f32).min(0.0) - MOUNT_HALF[2]
}

/// The centre line of a coil spring from `a` to `b`: a straight hook at each end and
/// [`COIL_TURNS`] turns between them. Empty when the ends are not finite or coincide.
pub fn coil(a: Vec3, b: Vec3) -> Vec<Vec3> {
    let span = b - a;
    let length = span.norm();
    let Some(dir) = span.try_normalize(1e-9) else {
        return Vec::new();
    };
    if !length.is_finite() {
        return Vec::new();
    }
    let hook = HOOK.min(0.25 * length);
    let body = length - 2.0 * hook;
    let (e1, e2) = orthonormal_pair(&dir);
    let steps = (COIL_TURNS * POINTS_PER_TURN) as u32;
    let mut points = Vec::with_capacity(steps as usize + 5);
    points.push(a);
    points.push(a + hook * dir);
    for k in 0..=steps {
        let s = k as f32 / steps as f32;
        let phi = std::f32::consts::TAU * COIL_TURNS * s;
        let centre = a + (hook + s * body) * dir;
        points.push(centre + COIL_RADIUS * (phi.cos() * e1 + phi.sin() * e2));
    }
    points.push(b - hook * dir);
    points.push(b);
    points
}

/// The arrow for the push on the platform, [`State::force_ext`], when it is stronger than
/// [`MIN_FORCE_N`]. It is drawn as the hand that pushes: pointing along the force, with
/// its tip at the platform centre (`state.ee`) and its tail at `ee − L·F/|F|`, so the arrow
/// stays outside the robot for a push from outside. L is [`ARROW_M_PER_N`] per newton, clamped to
/// 25..150 mm. A non-finite force or position draws nothing.
pub fn push_arrow(mesh: &mut Mesh, state: &State) {
    let Some(arrow) = Arrow::of(state) else {
        return;
    };
    let (tip, dir, length) = (arrow.tip, arrow.dir, arrow.length);
    let head_base = tip - ARROW_HEAD_LENGTH * dir;
    mesh.cylinder(
        tip - length * dir,
        head_base,
        ARROW_SHAFT_RADIUS,
        lin(ARROW_SHAFT),
    );
    mesh.cone(head_base, tip, ARROW_HEAD_RADIUS, lin(ARROW_HEAD));
}

/// The push arrow's placement: tip at the platform, unit direction along the force, length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrow {
    /// The tip, at the platform centre, m.
    pub tip: Vec3,
    /// Unit vector along the force.
    pub dir: Vec3,
    /// Tail to tip, m.
    pub length: f32,
    /// The force's magnitude, N (what the label says).
    pub newtons: f64,
}

impl Arrow {
    /// The arrow for `state`'s push, or None when it is weaker than [`MIN_FORCE_N`] or not a
    /// number.
    pub fn of(state: &State) -> Option<Self> {
        let force = Vector3::from(state.force_ext);
        let magnitude = force.norm();
        let tip = v(&Vector3::from(state.ee));
        if !(magnitude.is_finite() && magnitude > MIN_FORCE_N && tip.iter().all(|c| c.is_finite()))
        {
            return None;
        }
        Some(Self {
            tip,
            dir: v(&(force / magnitude)),
            length: (magnitude as f32 * ARROW_M_PER_N).clamp(ARROW_MIN_LENGTH, ARROW_MAX_LENGTH),
            newtons: magnitude,
        })
    }

    /// The tail, where the label goes, m.
    pub fn tail(&self) -> Vec3 {
        self.tip - self.length * self.dir
    }
}

/// `a` blended towards `b` by `t` (0..1), in linear light.
fn mix(a: Color32, b: Color32, t: f32) -> [f32; 4] {
    let (a, b) = (lin(a), lin(b));
    std::array::from_fn(|i| a[i] + t * (b[i] - a[i]))
}

#[cfg(test)]
mod tests {
    use delta_core::protocol::{JointState, JointStatus, Mode, Snapshot};
    use delta_core::robot::RobotDescription;

    use super::*;

    fn state(theta: f64, force_ext: [f64; 3]) -> State {
        let joint = JointState {
            theta,
            theta_target: theta,
            current: 0.0,
            current_limit: 6.0,
            status: JointStatus::Tracking,
            current_expected: 0.0,
            pwm: 0,
            pwm_applied: None,
            encoder_counts: 0,
            spring_force: 1.0,
            ..JointState::default()
        };
        State::from(Snapshot {
            seq: 0,
            t: 0.0,
            mode: Mode::Position,
            ee: [0.0, 0.0, 0.16],
            target: [0.0, 0.0, 0.16],
            estop: false,
            fault: None,
            force_ext,
            joints: [joint; 3],
            ..Snapshot::default()
        })
    }

    fn model() -> RobotModel {
        RobotModel::new(&RobotDescription::vca_delta())
    }

    #[test]
    fn the_coil_runs_from_mount_to_mount_within_its_radius() {
        let (a, b) = (Vec3::new(0.1, 0.0, -0.04), Vec3::new(0.1, 0.0, 0.01));
        let points = coil(a, b);
        assert_eq!(points.first(), Some(&a));
        assert_eq!(points.last(), Some(&b));
        let axis = (b - a).normalize();
        for p in &points {
            let off = (p - a) - (p - a).dot(&axis) * axis;
            assert!(off.norm() <= COIL_RADIUS * 1.0001, "{p:?}");
        }
        assert!(coil(a, a).is_empty());
        assert!(coil(a, Vec3::new(f32::NAN, 0.0, 0.0)).is_empty());
    }

    #[test]
    fn springs_follow_the_link_and_skip_bad_angles() {
        let model = model();
        let mut at_rest = Mesh::default();
        springs(&mut at_rest, &model, &state(0.0, [0.0; 3]));
        let mut raised = Mesh::default();
        springs(&mut raised, &model, &state(0.25, [0.0; 3]));
        assert_eq!(at_rest.vertices.len(), raised.vertices.len());
        assert_ne!(at_rest, raised, "the link end moves with θ");
        let mut bad = Mesh::default();
        springs(&mut bad, &model, &state(f64::NAN, [0.0; 3]));
        assert!(!bad.is_empty(), "the mounts are still drawn");
        assert!(bad.vertices.len() < at_rest.vertices.len());
        let mut none = model;
        none.spring.stiffness = 0.0;
        let mut mesh = Mesh::default();
        springs(&mut mesh, &none, &state(0.1, [0.0; 3]));
        assert!(mesh.is_empty());
    }

    #[test]
    fn the_arrow_ends_at_the_platform_and_points_along_the_force() {
        let mut mesh = Mesh::default();
        push_arrow(&mut mesh, &state(0.1, [3.0, 0.0, -2.0]));
        assert!(!mesh.is_empty());
        let ee = Vec3::new(0.0, 0.0, 0.16);
        let dir = Vec3::new(3.0, 0.0, -2.0).normalize();
        // Every vertex lies behind the tip, along the force: the arrow pushes into the platform.
        for vertex in &mesh.vertices {
            let along = (Vec3::from(vertex.position) - ee).dot(&dir);
            assert!(along <= 1e-6, "{along}");
        }
        let reach = mesh
            .vertices
            .iter()
            .map(|vertex| -(Vec3::from(vertex.position) - ee).dot(&dir))
            .fold(0.0f32, f32::max);
        let expected = 13f32.sqrt() * ARROW_M_PER_N;
        assert!((reach - expected).abs() < 1e-4, "{reach} vs {expected}");
    }

    #[test]
    fn no_arrow_without_a_push_or_for_nonsense() {
        for force in [
            [0.0; 3],
            [0.001, 0.0, 0.0],
            [f64::NAN, 0.0, 1.0],
            [f64::INFINITY; 3],
        ] {
            let mut mesh = Mesh::default();
            push_arrow(&mut mesh, &state(0.1, force));
            assert!(mesh.is_empty(), "{force:?}");
        }
        let mut mesh = Mesh::default();
        let mut s = state(0.1, [1.0, 0.0, 0.0]);
        s.ee = [f64::NAN, 0.0, 0.0];
        push_arrow(&mut mesh, &s);
        assert!(mesh.is_empty());
    }
}

//! The robot as meshes: what to draw for a state, where, in which colour.
//!
//! Positions come from delta-core's kinematics of the measured joint angles, so the drawing is the
//! model the server uses. When the pose cannot be assembled (angles far out of range, a bad robot
//! description) the parts that depend only on θ1 (base, actuators, upper links, springs) are
//! still drawn. The springs and the push arrow are in [`super::forces`], the setpoint and the
//! virtual wall in [`super::overlay`], the ghost target in [`super::ghost`]; the floor, axes and workspace envelope, which never move, in
//! [`super::statics`].
//!
//! Each leg's upper link and actuator housing take the joint's status colour ([`joint_look`]:
//! green tracking, amber limiting, red unpowered, blue saturated), so which leg the current limit
//! holds reads from across the room.

use delta_core::kinematics::{DeltaKinematics, Pose};
use delta_core::protocol::{JointState, JointStatus, State};
use egui::Color32;
use nalgebra::Vector3;

use super::mesh::{Mesh, Vec3, lin, v};
use super::model::RobotModel;
use super::{forces, ghost, overlay};
use crate::status::joint_look;

/// Half the spacing of the two rods of a lower parallelogram, along the actuator axis, m.
pub const ROD_OFFSET: f32 = 0.008;

/// Part sizes, m.
const BASE_EDGE_RADIUS: f32 = 0.004;
const BASE_PLATE_THICKNESS: f32 = 0.003;
const ACTUATOR_HALF: [f32; 3] = [0.014, 0.018, 0.012]; // along u, w, z
const JOINT_RADIUS: f32 = 0.006;
const UPPER_LINK_RADIUS: f32 = 0.0045;
const ROD_RADIUS: f32 = 0.0018;
const CROSS_BAR_RADIUS: f32 = 0.0025;
const PLATFORM_EDGE_RADIUS: f32 = 0.003;
const PLATFORM_THICKNESS: f32 = 0.004;
const EFFECTOR_RADIUS: f32 = 0.004;
const TARGET_RADIUS: f32 = 0.0045;
/// The floor lies this far below the robot's lowest part, m.
const FLOOR_GAP: f32 = 0.002;

/// Part colours (sRGB).
const BASE: Color32 = Color32::from_rgb(96, 102, 114);
const BASE_EDGE: Color32 = Color32::from_rgb(70, 75, 86);
const JOINT: Color32 = Color32::from_rgb(200, 204, 212);
const ROD: Color32 = Color32::from_rgb(222, 222, 228);
const PLATFORM: Color32 = Color32::from_rgb(150, 158, 174);
const EFFECTOR: Color32 = Color32::from_rgb(240, 240, 240);
const TARGET: Color32 = Color32::from_rgb(236, 64, 208);

/// The actuator housing: neutral while tracking, otherwise the joint's colour as the panel's
/// badge shows it (amber while the current limit holds it), so a joint reads the same in both.
fn actuator_color(joint: &JointState) -> Color32 {
    let look = joint_look(joint);
    if joint.status == JointStatus::Tracking && !look.limiting {
        Color32::from_rgb(52, 54, 62)
    } else {
        look.colour
    }
}

/// The drawn scene and how much of it could be built.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    /// Everything opaque.
    pub mesh: Mesh,
    /// See-through parts (the wall, the ghost target), drawn after the opaque ones.
    pub translucent: Mesh,
    /// Why the lower links and platform are missing, when they are.
    pub problem: Option<String>,
}

/// Builds the meshes for `state` on the robot of `model`, with the ghost target at `ghost_at`
/// (the target, or where a drag has it).
pub fn build(model: &RobotModel, state: &State, ghost_at: Vector3<f64>) -> Scene {
    let kin = &model.kin;
    let mut mesh = Mesh::default();
    let theta = state.joints.map(|j| j.theta);
    let pose = kin.assemble(&theta);

    base(&mut mesh, kin, state);
    upper_links(&mut mesh, kin, state);
    forces::springs(&mut mesh, model, state);
    let problem = match &pose {
        Ok(pose) => {
            lower_links_and_platform(&mut mesh, kin, pose);
            None
        }
        Err(e) => Some(format!("pose cannot be assembled: {e}")),
    };
    let [x, y, z] = state.target;
    mesh.sphere(v(&Vector3::new(x, y, z)), TARGET_RADIUS, lin(TARGET));
    overlay::setpoint(&mut mesh, state);
    forces::push_arrow(&mut mesh, state);
    let mut translucent = Mesh::default();
    overlay::wall(&mut translucent, &mut mesh, kin, state);
    ghost::ghost(&mut translucent, kin, ghost_at);
    Scene {
        mesh,
        translucent,
        problem,
    }
}

/// The base triangle B1 B2 B3 and an actuator housing on each base joint along its axis w_i.
fn base(mesh: &mut Mesh, kin: &DeltaKinematics, state: &State) {
    let legs = kin.legs();
    let corners = legs.map(|leg| v(&leg.base));
    // The plate sits just below the joints so the links are not buried in it.
    let below = Vec3::new(0.0, 0.0, -ACTUATOR_HALF[2]);
    mesh.slab(corners.map(|c| c + below), BASE_PLATE_THICKNESS, lin(BASE));
    for i in 0..3 {
        mesh.cylinder(
            corners[i] + below,
            corners[(i + 1) % 3] + below,
            BASE_EDGE_RADIUS,
            lin(BASE_EDGE),
        );
    }
    for (leg, joint) in legs.iter().zip(&state.joints) {
        let axes = [v(&leg.u), v(&leg.w), Vec3::z()];
        mesh.cuboid(
            v(&leg.base),
            axes,
            ACTUATOR_HALF,
            lin(actuator_color(joint)),
        );
    }
}

/// Upper links B_i → M_i in their joint's status colour: these depend on θ1 alone, so they are
/// drawn even without a pose.
fn upper_links(mesh: &mut Mesh, kin: &DeltaKinematics, state: &State) {
    let l1 = kin.geometry().l1;
    for (leg, joint) in kin.legs().iter().zip(&state.joints) {
        let (base, elbow) = (v(&leg.base), v(&leg.elbow(l1, joint.theta)));
        let colour = lin(joint_look(joint).colour);
        mesh.sphere(base, JOINT_RADIUS, lin(JOINT));
        mesh.cylinder(base, elbow, UPPER_LINK_RADIUS, colour);
        mesh.sphere(elbow, JOINT_RADIUS, lin(JOINT));
    }
}

/// Each lower parallelogram as two rods offset ±[`ROD_OFFSET`] along w_i with a cross bar at
/// either end, then the platform triangle T1 T2 T3 and the end-effector point.
fn lower_links_and_platform(mesh: &mut Mesh, kin: &DeltaKinematics, pose: &Pose) {
    for (frame, leg) in kin.legs().iter().zip(&pose.legs) {
        let offset = ROD_OFFSET * v(&frame.w);
        let (elbow, platform) = (v(&leg.elbow), v(&leg.platform));
        for side in [offset, -offset] {
            mesh.cylinder(elbow + side, platform + side, ROD_RADIUS, lin(ROD));
        }
        mesh.cylinder(elbow - offset, elbow + offset, CROSS_BAR_RADIUS, lin(ROD));
        mesh.cylinder(
            platform - offset,
            platform + offset,
            CROSS_BAR_RADIUS,
            lin(ROD),
        );
    }
    let corners = pose.legs.map(|leg| v(&leg.platform));
    mesh.slab(corners, PLATFORM_THICKNESS, lin(PLATFORM));
    for i in 0..3 {
        mesh.cylinder(
            corners[i],
            corners[(i + 1) % 3],
            PLATFORM_EDGE_RADIUS,
            lin(PLATFORM),
        );
    }
    mesh.sphere(v(&pose.p), EFFECTOR_RADIUS, lin(EFFECTOR));
}

/// Height of the floor under the robot, m: just below its lowest part, the base plate or the
/// spring mounts hung under it.
pub fn floor_height(model: &RobotModel) -> f32 {
    let plate = -ACTUATOR_HALF[2] - 0.5 * BASE_PLATE_THICKNESS;
    let lowest = if model.spring.stiffness > 0.0 {
        plate.min(forces::lowest_mount(&model.spring))
    } else {
        plate
    };
    if lowest.is_finite() {
        lowest - FLOOR_GAP
    } else {
        plate - FLOOR_GAP
    }
}

/// The robot's reach from the base centre and home height, m: what the camera must frame.
pub fn extent(kin: &DeltaKinematics) -> (f32, f32) {
    let g = kin.geometry();
    let reach = (g.base_radius() + g.l1) as f32;
    let height = kin
        .home()
        .map_or((g.l2 * 0.8) as f32, |pose| pose.p.z as f32);
    (reach, height)
}

#[cfg(test)]
mod tests {
    use delta_core::protocol::{JointState, Mode, Snapshot};
    use delta_core::robot::RobotDescription;

    use super::*;

    fn state(theta: [f64; 3]) -> State {
        let joint = |theta| JointState {
            theta,
            theta_target: theta,
            current: 0.0,
            current_limit: 6.0,
            status: JointStatus::Tracking,
            current_expected: 0.0,
            pwm: 0,
            pwm_applied: None,
            encoder_counts: 0,
            spring_force: 0.0,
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
            force_ext: [0.0; 3],
            joints: theta.map(joint),
            ..Snapshot::default()
        })
    }

    fn target() -> Vector3<f64> {
        Vector3::new(0.0, 0.0, 0.16)
    }

    #[test]
    fn the_floor_is_under_every_part() {
        let model = RobotModel::new(&RobotDescription::vca_delta());
        let floor = floor_height(&model);
        let scene = build(&model, &state([0.0; 3]), target());
        assert!(scene.mesh.vertices.iter().all(|v| v.position[2] > floor));
        assert!(floor > -0.06, "close under the robot: {floor}");
    }

    #[test]
    fn each_upper_link_wears_its_joint_status() {
        let model = RobotModel::new(&RobotDescription::vca_delta());
        let mut s = state([0.13; 3]);
        s.joints[1].status = JointStatus::Limiting;
        let scene = build(&model, &s, target());
        let has = |c: Color32| scene.mesh.vertices.iter().any(|v| v.color == lin(c));
        assert!(has(crate::status::AMBER) && has(crate::status::GREEN));
        assert!(!has(crate::status::RED));
    }

    #[test]
    fn home_builds_everything() {
        let model = RobotModel::new(&RobotDescription::vca_delta());
        let scene = build(&model, &state([0.13; 3]), target());
        assert!(scene.problem.is_none());
        assert!(!scene.mesh.is_empty());
    }

    #[test]
    fn unreachable_angles_draw_what_they_can() {
        let model = RobotModel::new(&RobotDescription::vca_delta());
        let full = build(&model, &state([0.13; 3]), target())
            .mesh
            .indices
            .len();
        for theta in [[f64::NAN; 3], [0.1, f64::INFINITY, 0.1]] {
            let scene = build(&model, &state(theta), target());
            assert!(scene.mesh.indices.len() < full, "{theta:?}");
            assert!(
                scene
                    .mesh
                    .indices
                    .iter()
                    .all(|&i| (i as usize) < scene.mesh.vertices.len())
            );
        }
    }
}

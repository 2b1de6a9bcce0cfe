//! The robot as meshes: what to draw for a state, where, in which colour.
//!
//! Positions come from delta-core's kinematics of the measured joint angles, so the drawing is the
//! model the server uses. When the pose cannot be assembled (angles far out of range, a bad robot
//! description) the parts that depend only on θ1 (base, actuators, upper links, springs) are
//! still drawn. The springs and the push arrow are in [`super::forces`], the setpoint and the
//! virtual wall in [`super::overlay`].

use delta_core::kinematics::{DeltaKinematics, Pose};
use delta_core::protocol::{JointState, JointStatus, State};
use egui::Color32;
use nalgebra::Vector3;

use super::mesh::{Mesh, Vec3, lin, v};
use super::model::RobotModel;
use super::{forces, overlay};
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
const TARGET_RADIUS: f32 = 0.006;
const AXIS_LENGTH: f32 = 0.04;
const AXIS_RADIUS: f32 = 0.0012;

/// Part colours (sRGB).
const BASE: Color32 = Color32::from_rgb(96, 102, 114);
const BASE_EDGE: Color32 = Color32::from_rgb(70, 75, 86);
const JOINT: Color32 = Color32::from_rgb(200, 204, 212);
const UPPER_LINK: Color32 = Color32::from_rgb(64, 128, 210);
const ROD: Color32 = Color32::from_rgb(222, 222, 228);
const PLATFORM: Color32 = Color32::from_rgb(80, 176, 112);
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
    /// See-through parts (the wall), drawn after the opaque ones.
    pub translucent: Mesh,
    /// Why the lower links and platform are missing, when they are.
    pub problem: Option<String>,
}

/// Builds the meshes for `state` on the robot of `model`.
pub fn build(model: &RobotModel, state: &State) -> Scene {
    let kin = &model.kin;
    let mut mesh = Mesh::default();
    let theta = state.joints.map(|j| j.theta);
    let pose = kin.assemble(&theta);

    axes(&mut mesh);
    base(&mut mesh, kin, state);
    upper_links(&mut mesh, kin, &theta);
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
    Scene {
        mesh,
        translucent,
        problem,
    }
}

/// Small X/Y/Z axes at the base centre (red, green, blue), so the frame reads at a glance.
fn axes(mesh: &mut Mesh) {
    let colours = [
        Color32::from_rgb(220, 60, 60),
        Color32::from_rgb(60, 200, 80),
        Color32::from_rgb(70, 110, 240),
    ];
    for (axis, colour) in [Vec3::x(), Vec3::y(), Vec3::z()].into_iter().zip(colours) {
        mesh.cylinder(Vec3::zeros(), AXIS_LENGTH * axis, AXIS_RADIUS, lin(colour));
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

/// Upper links B_i → M_i: these depend on θ1 alone, so they are drawn even without a pose.
fn upper_links(mesh: &mut Mesh, kin: &DeltaKinematics, theta: &[f64; 3]) {
    let l1 = kin.geometry().l1;
    for (leg, &t) in kin.legs().iter().zip(theta) {
        let (base, elbow) = (v(&leg.base), v(&leg.elbow(l1, t)));
        mesh.sphere(base, JOINT_RADIUS, lin(JOINT));
        mesh.cylinder(base, elbow, UPPER_LINK_RADIUS, lin(UPPER_LINK));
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

    #[test]
    fn home_builds_everything() {
        let model = RobotModel::new(&RobotDescription::vca_delta());
        let scene = build(&model, &state([0.13; 3]));
        assert!(scene.problem.is_none());
        assert!(!scene.mesh.is_empty());
    }

    #[test]
    fn unreachable_angles_draw_what_they_can() {
        let model = RobotModel::new(&RobotDescription::vca_delta());
        let full = build(&model, &state([0.13; 3])).mesh.indices.len();
        for theta in [[f64::NAN; 3], [0.1, f64::INFINITY, 0.1]] {
            let scene = build(&model, &state(theta));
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

//! What `/delta/scene` and `/delta/ee` carry: the robot as Foxglove's 3D panel draws it
//! (`foxglove.SceneUpdate`) and the end-effector's pose (`foxglove.PoseInFrame`), both in the frame
//! `base` of `delta_core::kinematics` (origin at the centre of the base triangle, +Z towards the
//! platform, leg 0 along +X), in metres.
//!
//! Each part is its own entity with a fixed id, so every update replaces the last one of that id
//! and a part that has nothing to show (no push, or a pose that does not assemble) is sent empty
//! rather than left stale.

use ::foxglove::schemas::{
    ArrowPrimitive, Color, LinePrimitive, Point3, Pose, PoseInFrame, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, Timestamp, Vector3 as FoxVector3, line_primitive,
};
use delta_core::control::JointStatus;
use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::State;
use nalgebra::{UnitQuaternion, Vector3};

/// The frame every entity and pose is given in.
pub const FRAME: &str = "base";

/// The most scenes and poses a second, live and in a recording. A 3D panel redraws at the
/// display's rate, about 60 Hz; more would cost the encoding and the socket without being seen.
pub const SCENE_HZ: f64 = 60.0;

/// Entity ids, in the order [`scene`] lists them.
pub const ENTITIES: [&str; 7] = [
    "base", "leg0", "leg1", "leg2", "platform", "target", "force",
];

/// Line widths, m (world size, so the robot looks the same from any distance).
const LINK_WIDTH: f64 = 0.003;
const EDGE_WIDTH: f64 = 0.002;
/// Diameter of the joint, end-effector and target spheres, m.
const JOINT_DIAMETER: f64 = 0.006;
const TARGET_DIAMETER: f64 = 0.008;
/// Arrow length per newton of push, m/N: the app's scale (`app/src/view3d/forces.rs`), so the two
/// views agree.
const ARROW_M_PER_N: f64 = 0.015;
/// A push smaller than this draws no arrow (the app's `push::MIN_FORCE_N`).
const MIN_FORCE_N: f64 = 0.01;

const BASE: Color = rgb(0.45, 0.48, 0.55);
const ROD: Color = rgb(0.75, 0.77, 0.80);
const PLATFORM: Color = rgb(0.30, 0.60, 0.90);
const TARGET: Color = rgb(0.20, 0.85, 0.35);
const PUSH: Color = rgb(0.95, 0.55, 0.10);

const fn rgb(r: f64, g: f64, b: f64) -> Color {
    Color { r, g, b, a: 1.0 }
}

/// An upper arm in its joint's status colour, as the app shows it: grey tracking, amber limiting,
/// red saturated, dark when unpowered.
fn status_colour(status: JointStatus) -> Color {
    match status {
        JointStatus::Tracking => rgb(0.85, 0.87, 0.90),
        JointStatus::Limiting => rgb(1.0, 0.75, 0.1),
        JointStatus::Saturated => rgb(0.95, 0.25, 0.2),
        JointStatus::Estop | JointStatus::Fault => rgb(0.35, 0.35, 0.38),
    }
}

/// `t_ns` (ns since the Unix epoch) as a protobuf timestamp; past 2106 it saturates.
pub fn timestamp(t_ns: u64) -> Timestamp {
    let sec = u32::try_from(t_ns / 1_000_000_000).unwrap_or(u32::MAX);
    // The remainder is below 10⁹, which fits.
    let nsec = u32::try_from(t_ns % 1_000_000_000).unwrap_or(0);
    Timestamp::new(sec, nsec)
}

fn point(p: &Vector3<f64>) -> Point3 {
    Point3 {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

fn at(p: &Vector3<f64>, orientation: Quaternion) -> Pose {
    Pose {
        position: Some(FoxVector3 {
            x: p.x,
            y: p.y,
            z: p.z,
        }),
        orientation: Some(orientation),
    }
}

const IDENTITY: Quaternion = Quaternion {
    x: 0.0,
    y: 0.0,
    z: 0.0,
    w: 1.0,
};

fn line(
    kind: line_primitive::Type,
    points: &[Vector3<f64>],
    width: f64,
    colour: Color,
) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: Some(at(&Vector3::zeros(), IDENTITY)),
        thickness: width,
        scale_invariant: false,
        points: points.iter().map(point).collect(),
        color: Some(colour),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

fn sphere(p: &Vector3<f64>, diameter: f64, colour: Color) -> SpherePrimitive {
    SpherePrimitive {
        pose: Some(at(p, IDENTITY)),
        size: Some(FoxVector3 {
            x: diameter,
            y: diameter,
            z: diameter,
        }),
        color: Some(colour),
    }
}

fn entity(id: &str, stamp: Timestamp) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp),
        frame_id: FRAME.into(),
        id: id.into(),
        ..SceneEntity::default()
    }
}

fn vector(v: [f64; 3]) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// The arrow for push `force` (N) on the platform at `tail`, if it is big enough to draw: Foxglove
/// arrows point along their pose's +X, so the pose turns +X onto the force.
fn push_arrow(tail: &Vector3<f64>, force: &Vector3<f64>) -> Option<ArrowPrimitive> {
    let magnitude = force.norm();
    if !magnitude.is_finite() || magnitude < MIN_FORCE_N {
        return None;
    }
    // `rotation_between` has no answer for exactly opposite vectors: turn about Z then.
    let turn = UnitQuaternion::rotation_between(&Vector3::x(), force).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    });
    let q = turn.quaternion();
    let length = magnitude * ARROW_M_PER_N;
    let head = (0.3 * length).min(0.01);
    Some(ArrowPrimitive {
        pose: Some(at(
            tail,
            Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            },
        )),
        shaft_length: length - head,
        shaft_diameter: 0.002,
        head_length: head,
        head_diameter: 0.005,
        color: Some(PUSH),
    })
}

/// The scene for `state` on the robot of `kin`: the base triangle and its joints, each leg's
/// upper arm (base joint → elbow, in its status colour) and forearm (elbow → platform joint), the
/// platform triangle with the end-effector, the target and the push as an arrow.
///
/// The legs come from the measured angles through forward kinematics, as the app draws them; where
/// the angles do not assemble (a joint pressed past its stop in a fault) the upper arms are still
/// drawn, for they depend on θ1 alone, and the forearms and platform are left empty.
pub fn scene(kin: &DeltaKinematics, state: &State) -> SceneUpdate {
    let stamp = timestamp(state.t_ns);
    let l1 = kin.geometry().l1;
    let theta = state.joints.map(|j| j.theta);
    let pose = kin.assemble(&theta).ok();

    let mut base = entity("base", stamp);
    let corners = kin.legs().map(|leg| leg.base);
    base.lines.push(line(
        line_primitive::Type::LineLoop,
        &corners,
        EDGE_WIDTH,
        BASE,
    ));
    base.spheres
        .extend(corners.iter().map(|c| sphere(c, JOINT_DIAMETER, BASE)));

    let mut entities = vec![base];
    for (i, (frame, joint)) in kin.legs().iter().zip(&state.joints).enumerate() {
        let mut leg = entity(ENTITIES[1 + i], stamp);
        let elbow = frame.elbow(l1, joint.theta);
        leg.lines.push(line(
            line_primitive::Type::LineStrip,
            &[frame.base, elbow],
            LINK_WIDTH,
            status_colour(joint.status),
        ));
        leg.spheres.push(sphere(&elbow, JOINT_DIAMETER, ROD));
        if let Some(pose) = &pose {
            leg.lines.push(line(
                line_primitive::Type::LineStrip,
                &[elbow, pose.legs[i].platform],
                LINK_WIDTH,
                ROD,
            ));
        }
        entities.push(leg);
    }

    let mut platform = entity("platform", stamp);
    if let Some(pose) = &pose {
        let corners = pose.legs.map(|leg| leg.platform);
        platform.lines.push(line(
            line_primitive::Type::LineLoop,
            &corners,
            EDGE_WIDTH,
            PLATFORM,
        ));
        platform
            .spheres
            .push(sphere(&pose.p, JOINT_DIAMETER, PLATFORM));
    }
    entities.push(platform);

    let mut target = entity("target", stamp);
    target
        .spheres
        .push(sphere(&vector(state.target), TARGET_DIAMETER, TARGET));
    entities.push(target);

    let mut force = entity("force", stamp);
    force
        .arrows
        .extend(push_arrow(&vector(state.ee), &vector(state.force_ext)));
    entities.push(force);

    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// The end-effector: the platform centre from the measured angles (`State::ee`). The platform of
/// a delta only translates, so the orientation is always the identity.
pub fn ee_pose(state: &State) -> PoseInFrame {
    PoseInFrame {
        timestamp: Some(timestamp(state.t_ns)),
        frame_id: FRAME.into(),
        pose: Some(at(&vector(state.ee), IDENTITY)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EPS: f64 = 1e-12;

    fn home() -> (DeltaKinematics, State) {
        let robot = delta_assets::resolve(delta_assets::DEFAULT).expect("the default robot");
        let kin = DeltaKinematics::new(&robot.geometry);
        let pose = kin.home().expect("home assembles");
        let mut state = State::default();
        for (joint, theta) in state.joints.iter_mut().zip(pose.theta()) {
            joint.theta = theta;
        }
        state.ee = pose.p.into();
        state.target = pose.p.into();
        state.t_ns = 1_700_000_000_123_456_789;
        (kin, state)
    }

    fn close(p: &Point3, q: &Vector3<f64>) -> bool {
        (p.x - q.x).abs() < EPS && (p.y - q.y).abs() < EPS && (p.z - q.z).abs() < EPS
    }

    #[test]
    fn home_pose_draws_every_part_where_the_kinematics_put_it() {
        let (kin, state) = home();
        let pose = kin.home().expect("home assembles");
        let update = scene(&kin, &state);
        let ids: Vec<&str> = update.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ENTITIES);
        for e in &update.entities {
            assert_eq!(e.frame_id, FRAME);
            assert_eq!(
                e.timestamp,
                Some(Timestamp::new(1_700_000_000, 123_456_789))
            );
        }

        let base = &update.entities[0];
        assert_eq!(base.lines[0].points.len(), 3);
        for (p, leg) in base.lines[0].points.iter().zip(kin.legs()) {
            assert!(close(p, &leg.base));
            // The base lies in its own plane, z = 0, at the base radius.
            assert!(p.z.abs() < EPS);
            let r = (p.x * p.x + p.y * p.y).sqrt();
            assert!((r - kin.geometry().base_radius()).abs() < EPS);
        }

        for i in 0..3 {
            let leg = &update.entities[1 + i];
            let (upper, forearm) = (&leg.lines[0], &leg.lines[1]);
            let solved = &pose.legs[i];
            assert!(close(&upper.points[0], &solved.base));
            assert!(close(&upper.points[1], &solved.elbow));
            assert!(close(&forearm.points[0], &solved.elbow));
            assert!(close(&forearm.points[1], &solved.platform));
            // Link lengths as built.
            let length = |a: &Point3, b: &Point3| {
                ((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt()
            };
            let g = kin.geometry();
            assert!((length(&upper.points[0], &upper.points[1]) - g.l1).abs() < 1e-9);
            assert!((length(&forearm.points[0], &forearm.points[1]) - g.l2).abs() < 1e-9);
        }

        let platform = &update.entities[4];
        for (p, leg) in platform.lines[0].points.iter().zip(&pose.legs) {
            assert!(close(p, &leg.platform));
        }
        let centre = platform.spheres[0]
            .pose
            .and_then(|p| p.position)
            .expect("centre");
        assert!((centre.z - pose.p.z).abs() < EPS && pose.p.z > 0.0);

        let target = update.entities[5].spheres[0].pose.and_then(|p| p.position);
        assert_eq!(target.map(|t| t.z), Some(pose.p.z));
        // No push at home: the force entity is sent, empty, so an old arrow goes.
        assert!(update.entities[6].arrows.is_empty());

        let ee = ee_pose(&state);
        assert_eq!(ee.frame_id, FRAME);
        let position = ee.pose.and_then(|p| p.position).expect("position");
        assert_eq!([position.x, position.y, position.z], state.ee);
    }

    #[test]
    fn a_push_is_an_arrow_from_the_platform_along_the_force() {
        let (kin, mut state) = home();
        state.force_ext = [0.0, 0.0, -2.0];
        let update = scene(&kin, &state);
        let arrow = update.entities[6].arrows[0];
        let pose = arrow.pose.expect("pose");
        let tail = pose.position.expect("tail");
        assert_eq!([tail.x, tail.y, tail.z], state.ee);
        let q = pose.orientation.expect("orientation");
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
        let along = q * Vector3::x();
        assert!((along - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9);
        let length = arrow.shaft_length + arrow.head_length;
        assert!((length - 2.0 * ARROW_M_PER_N).abs() < 1e-12);
    }

    #[test]
    fn angles_that_do_not_assemble_still_draw_the_upper_arms() {
        let (kin, mut state) = home();
        state.joints[0].theta = 3.0;
        let update = scene(&kin, &state);
        for leg in &update.entities[1..4] {
            assert_eq!(leg.lines.len(), 1);
        }
        assert!(update.entities[4].lines.is_empty());
    }
}

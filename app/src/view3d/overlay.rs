//! What the controller is doing, drawn over the robot: the setpoint the joints track now, and the
//! virtual wall as a see-through horizontal surface with a solid edge.
//!
//! The wall is the only see-through part, so one blended pass after the opaque ones, without depth
//! writes, draws it correctly from any side ([`super::renderer`]).

use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::State;
use egui::Color32;
use nalgebra::Vector3;

use super::mesh::{Mesh, Vec3, lin, v};

/// The setpoint marker: smaller than the target's (6 mm) and cyan, so both read where they
/// differ (a trajectory, a shaped move) and the target hides it where they agree.
const SETPOINT_RADIUS: f32 = 0.0035;
const SETPOINT: Color32 = Color32::from_rgb(60, 220, 235);

/// The wall's half-width as a share of the robot's reach: wider than the platform moves, narrower
/// than the base, so the surface reads as a floor under the platform.
const WALL_SHARE_OF_REACH: f32 = 0.45;
/// Surface colour and opacity (linear alpha), and the solid edge and grid.
const WALL_FILL: Color32 = Color32::from_rgb(90, 160, 255);
const WALL_ALPHA: f32 = 0.28;
const WALL_EDGE: Color32 = Color32::from_rgb(150, 200, 255);
const WALL_EDGE_RADIUS: f32 = 0.0009;
const WALL_GRID_RADIUS: f32 = 0.0004;
/// Grid lines across the surface each way, so it reads as a plane and not a window.
const WALL_GRID_LINES: u32 = 5;

/// The setpoint, where the state has one (an all-zero one is an older server's missing field).
pub fn setpoint(mesh: &mut Mesh, state: &State) {
    let p = Vector3::from(state.setpoint);
    if p == Vector3::zeros() {
        return;
    }
    mesh.sphere(v(&p), SETPOINT_RADIUS, lin(SETPOINT));
}

/// The wall at `state.wall.z` while it is on: the surface into `translucent`, its edge and grid
/// into `opaque`. Nothing for an off wall or a height that is not a number.
pub fn wall(translucent: &mut Mesh, opaque: &mut Mesh, kin: &DeltaKinematics, state: &State) {
    let wall = &state.wall;
    if !(wall.enabled && wall.z.is_finite()) {
        return;
    }
    let g = kin.geometry();
    let half = WALL_SHARE_OF_REACH * (g.base_radius() + g.l1) as f32;
    if !(half.is_finite() && half > 0.0) {
        return;
    }
    let z = wall.z as f32;
    let corner = |x: f32, y: f32| Vec3::new(x * half, y * half, z);
    let corners = [
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    ];
    let mut fill = lin(WALL_FILL);
    fill[3] = WALL_ALPHA;
    translucent.rectangle(corners, fill);
    let edge = lin(WALL_EDGE);
    for i in 0..4 {
        opaque.cylinder(corners[i], corners[(i + 1) % 4], WALL_EDGE_RADIUS, edge);
    }
    for k in 1..WALL_GRID_LINES {
        let s = -1.0 + 2.0 * k as f32 / WALL_GRID_LINES as f32;
        opaque.cylinder(corner(s, -1.0), corner(s, 1.0), WALL_GRID_RADIUS, edge);
        opaque.cylinder(corner(-1.0, s), corner(1.0, s), WALL_GRID_RADIUS, edge);
    }
}

#[cfg(test)]
mod tests {
    use delta_core::protocol::{Snapshot, Wall};
    use delta_core::robot::RobotDescription;

    use super::*;

    fn kin() -> DeltaKinematics {
        DeltaKinematics::new(&RobotDescription::vca_delta().geometry)
    }

    #[test]
    fn the_wall_is_drawn_at_its_height_only_while_on() {
        let mut state = State::from(Snapshot {
            wall: Wall::disabled(0.15),
            ..Snapshot::default()
        });
        let (mut clear, mut solid) = (Mesh::default(), Mesh::default());
        wall(&mut clear, &mut solid, &kin(), &state);
        assert!(clear.is_empty() && solid.is_empty());
        state.wall.enabled = true;
        wall(&mut clear, &mut solid, &kin(), &state);
        assert!(!clear.is_empty() && !solid.is_empty());
        assert!(clear.vertices.iter().all(|v| v.position[2] == 0.15));
        assert!(clear.vertices.iter().all(|v| v.color[3] < 1.0));
        state.wall.z = f64::NAN;
        let (mut clear, mut solid) = (Mesh::default(), Mesh::default());
        wall(&mut clear, &mut solid, &kin(), &state);
        assert!(clear.is_empty() && solid.is_empty());
    }

    #[test]
    fn no_setpoint_marker_for_a_missing_setpoint() {
        let mut mesh = Mesh::default();
        setpoint(&mut mesh, &State::default());
        assert!(mesh.is_empty());
        let state = State::from(Snapshot {
            setpoint: [0.0, 0.0, 0.16],
            ..Snapshot::default()
        });
        setpoint(&mut mesh, &state);
        assert!(!mesh.is_empty());
    }
}

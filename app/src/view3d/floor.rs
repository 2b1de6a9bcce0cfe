//! The ground the robot stands on: a floor grid under its lowest part and the robot frame's axes
//! at the base centre (X red, Y green, Z blue). Both depend only on the robot, so they are built
//! once per robot into the view's static vertex buffer ([`super::statics`]).

use egui::Color32;

use super::mesh::{Mesh, Vec3, lin};

/// Spacing of the grid lines, m: 10 mm, a line every centimetre of the robot's scale.
pub const GRID_SPACING: f32 = 0.01;
/// Every this many lines is a major one (every 50 mm), drawn wider and brighter.
pub const MAJOR_EVERY: i32 = 5;
/// Width of a minor and a major line, m.
const MINOR_WIDTH: f32 = 0.0005;
const MAJOR_WIDTH: f32 = 0.0011;
/// Line colours (sRGB): a little lighter than the background, the major lines more so.
const MINOR: Color32 = Color32::from_rgb(52, 56, 66);
const MAJOR: Color32 = Color32::from_rgb(78, 84, 98);

/// The axes' length as a share of the robot's reach, their radius and head.
const AXIS_SHARE_OF_REACH: f32 = 0.35;
const AXIS_RADIUS: f32 = 0.0012;
const AXIS_HEAD_RADIUS: f32 = 0.003;
const AXIS_HEAD_LENGTH: f32 = 0.008;
/// X, Y, Z (sRGB).
pub const AXIS_COLOURS: [Color32; 3] = [
    Color32::from_rgb(220, 60, 60),
    Color32::from_rgb(60, 200, 80),
    Color32::from_rgb(70, 110, 240),
];

/// The grid line positions along one axis, m: multiples of [`GRID_SPACING`] from −`half` to
/// `half` (rounded out to a whole line), with whether each is a major line.
pub fn grid_lines(half: f32) -> Vec<(f32, bool)> {
    if !(half.is_finite() && half > 0.0) {
        return Vec::new();
    }
    // At most a few hundred lines: a bad reach cannot make a huge mesh.
    let n = ((half / GRID_SPACING).ceil() as i32).min(200);
    (-n..=n)
        .map(|k| (k as f32 * GRID_SPACING, k % MAJOR_EVERY == 0))
        .collect()
}

/// A square grid of half-width `half` (rounded out to a line) at height `z`, as flat strips.
pub fn grid(mesh: &mut Mesh, half: f32, z: f32) {
    let lines = grid_lines(half);
    let Some(&(edge, _)) = lines.last() else {
        return;
    };
    for &(s, major) in &lines {
        let (w, colour) = if major {
            (0.5 * MAJOR_WIDTH, lin(MAJOR))
        } else {
            (0.5 * MINOR_WIDTH, lin(MINOR))
        };
        // Along Y at x = s, then along X at y = s.
        mesh.rectangle(
            [
                Vec3::new(s - w, -edge, z),
                Vec3::new(s + w, -edge, z),
                Vec3::new(s + w, edge, z),
                Vec3::new(s - w, edge, z),
            ],
            colour,
        );
        mesh.rectangle(
            [
                Vec3::new(-edge, s - w, z),
                Vec3::new(edge, s - w, z),
                Vec3::new(edge, s + w, z),
                Vec3::new(-edge, s + w, z),
            ],
            colour,
        );
    }
}

/// The robot frame's axes at the origin, each [`AXIS_SHARE_OF_REACH`] of `reach` long with a
/// cone for its head.
pub fn axes(mesh: &mut Mesh, reach: f32) {
    let length = AXIS_SHARE_OF_REACH * reach;
    if !(length.is_finite() && length > AXIS_HEAD_LENGTH) {
        return;
    }
    for (axis, colour) in [Vec3::x(), Vec3::y(), Vec3::z()]
        .into_iter()
        .zip(AXIS_COLOURS)
    {
        let head = (length - AXIS_HEAD_LENGTH) * axis;
        mesh.cylinder(Vec3::zeros(), head, AXIS_RADIUS, lin(colour));
        mesh.cone(head, length * axis, AXIS_HEAD_RADIUS, lin(colour));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_lines_are_a_centimetre_apart_with_a_major_one_every_five() {
        let lines = grid_lines(0.123);
        assert_eq!(lines.len(), 2 * 13 + 1);
        assert!(lines.first().is_some_and(|l| (l.0 + 0.13).abs() < 1e-6));
        for pair in lines.windows(2) {
            assert!((pair[1].0 - pair[0].0 - GRID_SPACING).abs() < 1e-6);
        }
        let majors: Vec<f32> = lines.iter().filter(|l| l.1).map(|l| l.0).collect();
        assert_eq!(majors.len(), 5, "{majors:?}");
        assert!(majors.contains(&0.0));
        for s in majors {
            let k = (s / GRID_SPACING).round() as i32;
            assert_eq!(k % MAJOR_EVERY, 0);
        }
    }

    #[test]
    fn the_grid_lies_flat_at_its_height_and_nonsense_draws_nothing() {
        let mut mesh = Mesh::default();
        grid(&mut mesh, 0.05, -0.04);
        assert!(!mesh.is_empty());
        assert!(mesh.vertices.iter().all(|v| v.position[2] == -0.04));
        assert!(
            mesh.vertices
                .iter()
                .all(|v| v.position[0].abs() <= 0.0506 && v.position[1].abs() <= 0.0506)
        );
        for half in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            let mut mesh = Mesh::default();
            grid(&mut mesh, half, 0.0);
            assert!(mesh.is_empty(), "{half}");
        }
    }

    #[test]
    fn axes_scale_with_the_robot() {
        let reach = |r: f32| {
            let mut mesh = Mesh::default();
            axes(&mut mesh, r);
            mesh.vertices
                .iter()
                .map(|v| Vec3::from(v.position).norm())
                .fold(0.0f32, f32::max)
        };
        assert!((reach(0.2) - AXIS_SHARE_OF_REACH * 0.2).abs() < 1e-4);
        assert!((reach(0.4) - AXIS_SHARE_OF_REACH * 0.4).abs() < 1e-4);
    }
}

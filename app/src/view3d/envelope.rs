//! The reachable workspace as a see-through envelope, from delta-core's forward kinematics.
//!
//! The joint angles span a cube (each θ1 over the stroke), and forward kinematics maps it one to
//! one onto the workspace away from singularities, so the workspace's boundary is the image of the
//! cube's six faces. Each face is sampled on an [`ENVELOPE_STEPS`]² grid of joint angles, mapped
//! through [`DeltaKinematics::forward`] and drawn as a translucent surface, with the images of the
//! cube's twelve edges as thin tubes so the shape reads from any side. A few hundred triangles,
//! built once per robot into the static vertex buffer ([`super::statics`]). Samples forward
//! kinematics refuses (near a parallel singularity) leave a hole rather than a wrong surface.

use delta_core::kinematics::DeltaKinematics;
use egui::Color32;
use nalgebra::Vector3;

use super::mesh::{Mesh, Vec3, Vertex, lin, v};

/// Grid cells per face edge.
pub const ENVELOPE_STEPS: usize = 12;
/// Surface colour and opacity (linear alpha): faint, so the robot shows through it.
const FILL: Color32 = Color32::from_rgb(120, 200, 255);
const FILL_ALPHA: f32 = 0.12;
/// The edges of the joint cube's image.
const EDGE_ALPHA: f32 = 0.45;
const EDGE_RADIUS: f32 = 0.0005;

/// One face of the joint cube, sampled: `theta[i][j]` and its forward kinematics (None where
/// the pose is refused).
pub struct FaceSamples {
    /// Joint angles, rad, on the `(steps + 1)²` grid, row-major.
    pub theta: Vec<[f64; 3]>,
    /// The platform position for each, m.
    pub p: Vec<Option<Vector3<f64>>>,
}

/// The six faces of the joint cube of `kin`, sampled `steps` cells each way.
pub fn faces(kin: &DeltaKinematics, steps: usize) -> Vec<FaceSamples> {
    let [low, high] = kin.geometry().joint_range;
    let steps = steps.max(1);
    let at = |k: usize| low + (high - low) * k as f64 / steps as f64;
    let mut faces = Vec::with_capacity(6);
    for fixed in 0..3 {
        let (a, b) = ((fixed + 1) % 3, (fixed + 2) % 3);
        for side in [low, high] {
            let mut theta = Vec::with_capacity((steps + 1) * (steps + 1));
            for i in 0..=steps {
                for j in 0..=steps {
                    let mut t = [0.0; 3];
                    t[fixed] = side;
                    t[a] = at(i);
                    t[b] = at(j);
                    theta.push(t);
                }
            }
            let p = theta
                .iter()
                .map(|t| kin.forward(t).ok().map(|pose| pose.p))
                .collect();
            faces.push(FaceSamples { theta, p });
        }
    }
    faces
}

/// The envelope's mesh: every face's surface, then the cube's edges. All of it is translucent.
pub fn envelope(kin: &DeltaKinematics) -> Mesh {
    let mut mesh = Mesh::default();
    let steps = ENVELOPE_STEPS;
    let centre = kin.home().map_or_else(|_| Vec3::zeros(), |pose| v(&pose.p));
    let mut fill = lin(FILL);
    fill[3] = FILL_ALPHA;
    let mut edge = lin(FILL);
    edge[3] = EDGE_ALPHA;
    let row = steps + 1;
    for face in faces(kin, steps) {
        surface(&mut mesh, &face, row, centre, fill);
        // The face's four borders: each cube edge is shared by two faces, drawn twice at the
        // same place, which the depth test makes harmless.
        let border = |pick: &dyn Fn(usize) -> usize| -> Vec<Vec3> {
            (0..row)
                .filter_map(|k| face.p[pick(k)].as_ref().map(v))
                .collect()
        };
        for line in [
            border(&|k| k),
            border(&|k| (row - 1) * row + k),
            border(&|k| k * row),
            border(&|k| k * row + row - 1),
        ] {
            mesh.tube(&line, EDGE_RADIUS, 4, edge);
        }
    }
    mesh
}

/// One face as a grid of quads, normals turned away from `centre` (the home position).
fn surface(mesh: &mut Mesh, face: &FaceSamples, row: usize, centre: Vec3, color: [f32; 4]) {
    let first = mesh.vertices.len();
    let point = |i: usize, j: usize| face.p[i * row + j].as_ref().map(v);
    for i in 0..row {
        for j in 0..row {
            let p = point(i, j).unwrap_or_else(Vec3::zeros);
            // Normal from the grid's neighbours (one-sided at the borders).
            let du = point((i + 1).min(row - 1), j)
                .zip(point(i.saturating_sub(1), j))
                .map(|(a, b)| a - b);
            let dv = point(i, (j + 1).min(row - 1))
                .zip(point(i, j.saturating_sub(1)))
                .map(|(a, b)| a - b);
            let n = du
                .zip(dv)
                .and_then(|(du, dv)| du.cross(&dv).try_normalize(1e-12))
                .unwrap_or_else(Vec3::z);
            let n = if n.dot(&(p - centre)) < 0.0 { -n } else { n };
            mesh.vertices.push(Vertex {
                position: p.into(),
                normal: n.into(),
                color,
            });
        }
    }
    let index = |i: usize, j: usize| u32::try_from(first + i * row + j).unwrap_or(u32::MAX);
    for i in 0..row - 1 {
        for j in 0..row - 1 {
            let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            if corners.iter().any(|&(a, b)| point(a, b).is_none()) {
                continue;
            }
            let [a, b, c, d] = corners.map(|(a, b)| index(a, b));
            mesh.indices.extend_from_slice(&[a, b, c, a, c, d]);
        }
    }
}

#[cfg(test)]
mod tests {
    use delta_core::robot::RobotDescription;

    use super::*;

    fn kin() -> DeltaKinematics {
        DeltaKinematics::new(&RobotDescription::vca_delta().geometry)
    }

    #[test]
    fn every_sample_is_the_forward_kinematics_of_angles_on_the_stroke_boundary() {
        let kin = kin();
        let [low, high] = kin.geometry().joint_range;
        let faces = faces(&kin, 4);
        assert_eq!(faces.len(), 6);
        for face in &faces {
            assert_eq!(face.theta.len(), 25);
            for (theta, p) in face.theta.iter().zip(&face.p) {
                assert!(theta.iter().all(|t| (low..=high).contains(t)), "{theta:?}");
                assert!(
                    theta.iter().any(|&t| t == low || t == high),
                    "on the cube's boundary: {theta:?}"
                );
                let p = p.expect("the VCA delta's stroke has no singular corner");
                let fk = kin.forward(theta).expect("inside the stroke").p;
                assert!((p - fk).norm() < 1e-12);
                // And back: inverse kinematics of the drawn point gives the sampled angles.
                let back = kin.inverse(&p).map(|pose| pose.theta());
                if let Ok(back) = back {
                    for k in 0..3 {
                        assert!((back[k] - theta[k]).abs() < 1e-6, "{back:?} vs {theta:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_envelope_surrounds_home_and_is_see_through() {
        let kin = kin();
        let mesh = envelope(&kin);
        assert!(!mesh.is_empty());
        assert!(
            mesh.indices
                .iter()
                .all(|&i| (i as usize) < mesh.vertices.len())
        );
        assert!(mesh.vertices.iter().all(|v| v.color[3] < 1.0));
        let home = v(&kin.home().expect("home").p);
        let (mut lo, mut hi) = (Vec3::repeat(f32::MAX), Vec3::repeat(f32::MIN));
        for vertex in &mesh.vertices {
            let p = Vec3::from(vertex.position);
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        assert!(
            (0..3).all(|k| lo[k] < home[k] && home[k] < hi[k]),
            "{lo:?} {home:?} {hi:?}"
        );
    }
}

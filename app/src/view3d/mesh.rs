//! Triangle meshes for the 3D view, built on the CPU every frame: cylinders, cones, spheres,
//! boxes, slabs, rectangles and tubes along polylines.
//!
//! The whole robot is a few thousand triangles, so one vertex buffer rebuilt from the state each
//! frame is simpler than instanced unit meshes and needs nothing beyond WebGL2. Every primitive
//! gets outward normals (for Lambert shading) and a linear RGBA colour per vertex. Primitives with
//! non-finite or degenerate input are skipped: a bad frame draws less, it never panics.

use bytemuck::{Pod, Zeroable};
use egui::{Color32, Rgba};
use nalgebra::Vector3;

/// A point or direction in the view, robot frame, m.
pub type Vec3 = Vector3<f32>;

/// A robot-frame point (delta-core's f64) in the view's precision.
pub fn v(p: &Vector3<f64>) -> Vec3 {
    p.cast::<f32>()
}

/// Linear RGBA of an sRGB colour: a vertex's colour, as the shader shades in linear light.
pub fn lin(c: Color32) -> [f32; 4] {
    Rgba::from(c).to_array()
}

/// One vertex as the scene shader reads it (`scene.wgsl`, locations 0..2).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct Vertex {
    /// Position, robot frame, m.
    pub position: [f32; 3],
    /// Outward unit normal.
    pub normal: [f32; 3],
    /// Linear RGBA.
    pub color: [f32; 4],
}

/// Around a cylinder.
const CYLINDER_SEGMENTS: u32 = 20;
/// Around a sphere, and half as many from pole to pole.
const SPHERE_SEGMENTS: u32 = 20;

/// An indexed triangle list.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// The vertices.
    pub vertices: Vec<Vertex>,
    /// Three indices per triangle.
    pub indices: Vec<u32>,
}

impl Mesh {
    /// True when there is nothing to draw.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// A closed cylinder of `radius` from `a` to `b`.
    pub fn cylinder(&mut self, a: Vec3, b: Vec3, radius: f32, color: [f32; 4]) {
        let Some((dir, ring)) = Ring::along(&a, &b, radius) else {
            return;
        };
        // Side: one ring at each end, radial normals.
        let side = self.next_index();
        for i in 0..CYLINDER_SEGMENTS {
            let n = ring.at(i);
            self.push(a + radius * n, n, color);
            self.push(b + radius * n, n, color);
        }
        for i in 0..CYLINDER_SEGMENTS {
            let j = (i + 1) % CYLINDER_SEGMENTS;
            let (a0, b0, a1, b1) = (
                side + 2 * i,
                side + 2 * i + 1,
                side + 2 * j,
                side + 2 * j + 1,
            );
            self.indices.extend_from_slice(&[a0, a1, b1, a0, b1, b0]);
        }
        // Caps: a fan each, axial normals.
        for (centre, normal) in [(a, -dir), (b, dir)] {
            let hub = self.next_index();
            self.push(centre, normal, color);
            for i in 0..CYLINDER_SEGMENTS {
                self.push(centre + radius * ring.at(i), normal, color);
            }
            for i in 0..CYLINDER_SEGMENTS {
                let j = (i + 1) % CYLINDER_SEGMENTS;
                self.indices
                    .extend_from_slice(&[hub, hub + 1 + i, hub + 1 + j]);
            }
        }
    }

    /// A sphere of `radius` about `centre`.
    pub fn sphere(&mut self, centre: Vec3, radius: f32, color: [f32; 4]) {
        if !(finite(&centre) && radius.is_finite() && radius > 0.0) {
            return;
        }
        let stacks = SPHERE_SEGMENTS / 2;
        let first = self.next_index();
        for s in 0..=stacks {
            let theta = std::f32::consts::PI * s as f32 / stacks as f32;
            for k in 0..=SPHERE_SEGMENTS {
                let phi = std::f32::consts::TAU * k as f32 / SPHERE_SEGMENTS as f32;
                let n = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                );
                self.push(centre + radius * n, n, color);
            }
        }
        let row = SPHERE_SEGMENTS + 1;
        for s in 0..stacks {
            for k in 0..SPHERE_SEGMENTS {
                let i0 = first + s * row + k;
                let i1 = i0 + row;
                self.indices
                    .extend_from_slice(&[i0, i1, i1 + 1, i0, i1 + 1, i0 + 1]);
            }
        }
    }

    /// A cone with a disc of `radius` about `base` and its apex at `tip` (an arrow head).
    pub fn cone(&mut self, base: Vec3, tip: Vec3, radius: f32, color: [f32; 4]) {
        let height = (tip - base).norm();
        let Some((dir, ring)) = Ring::along(&base, &tip, radius) else {
            return;
        };
        // Side: the slant normal tilts the radial direction towards the tip by the half-angle.
        let side = self.next_index();
        for i in 0..CYLINDER_SEGMENTS {
            let radial = ring.at(i);
            let normal = (height * radial + radius * dir).normalize();
            self.push(base + radius * radial, normal, color);
            self.push(tip, normal, color);
        }
        for i in 0..CYLINDER_SEGMENTS {
            let j = (i + 1) % CYLINDER_SEGMENTS;
            self.indices
                .extend_from_slice(&[side + 2 * i, side + 2 * j, side + 2 * i + 1]);
        }
        let hub = self.next_index();
        self.push(base, -dir, color);
        for i in 0..CYLINDER_SEGMENTS {
            self.push(base + radius * ring.at(i), -dir, color);
        }
        for i in 0..CYLINDER_SEGMENTS {
            let j = (i + 1) % CYLINDER_SEGMENTS;
            self.indices
                .extend_from_slice(&[hub, hub + 1 + j, hub + 1 + i]);
        }
    }

    /// A tube of `radius` along the polyline `points` (a coil spring), `segments` around.
    ///
    /// One ring per point, oriented by a rotation-minimising frame (the previous ring's frame
    /// projected onto the plane across the local direction), so a helix does not twist and pinch.
    /// Points that repeat their predecessor are dropped; any non-finite point skips the whole tube.
    pub fn tube(&mut self, points: &[Vec3], radius: f32, segments: u32, color: [f32; 4]) {
        if !(points.iter().all(finite) && radius.is_finite() && radius > 0.0 && segments >= 3) {
            return;
        }
        let mut path: Vec<Vec3> = Vec::with_capacity(points.len());
        for &p in points {
            if path.last().is_none_or(|last| (p - last).norm() > 1e-7) {
                path.push(p);
            }
        }
        if path.len() < 2 {
            return;
        }
        let tangent = |i: usize| {
            let prev = path[i.saturating_sub(1)];
            let next = path[(i + 1).min(path.len() - 1)];
            (next - prev).try_normalize(1e-12)
        };
        let Some(t0) = tangent(0) else {
            return;
        };
        let first = self.next_index();
        let (mut e1, _) = orthonormal_pair(&t0);
        for (i, &centre) in path.iter().enumerate() {
            let t = tangent(i).unwrap_or(t0);
            e1 = (e1 - e1.dot(&t) * t)
                .try_normalize(1e-6)
                .unwrap_or_else(|| orthonormal_pair(&t).0);
            let e2 = t.cross(&e1);
            for k in 0..segments {
                let phi = std::f32::consts::TAU * k as f32 / segments as f32;
                let n = phi.cos() * e1 + phi.sin() * e2;
                self.push(centre + radius * n, n, color);
            }
        }
        for i in 0..path.len() as u32 - 1 {
            for k in 0..segments {
                let j = (k + 1) % segments;
                let (a0, a1) = (first + i * segments + k, first + i * segments + j);
                let (b0, b1) = (a0 + segments, a1 + segments);
                self.indices.extend_from_slice(&[a0, a1, b1, a0, b1, b0]);
            }
        }
    }

    /// A box centred at `centre` with half-extents `half` along the orthonormal `axes`.
    pub fn cuboid(&mut self, centre: Vec3, axes: [Vec3; 3], half: [f32; 3], color: [f32; 4]) {
        if !(finite(&centre)
            && axes.iter().all(finite)
            && half.iter().all(|h| h.is_finite() && *h > 0.0))
        {
            return;
        }
        for k in 0..3 {
            let (n, u, v) = (axes[k], axes[(k + 1) % 3], axes[(k + 2) % 3]);
            let (hn, hu, hv) = (half[k], half[(k + 1) % 3], half[(k + 2) % 3]);
            for sign in [1.0f32, -1.0] {
                let normal = sign * n;
                let c = centre + hn * normal;
                self.quad(
                    [
                        c - hu * u - hv * v,
                        c + hu * u - hv * v,
                        c + hu * u + hv * v,
                        c - hu * u + hv * v,
                    ],
                    normal,
                    color,
                );
            }
        }
    }

    /// A flat triangular slab: `corners` on its mid-plane, `thickness` thick along the normal.
    pub fn slab(&mut self, corners: [Vec3; 3], thickness: f32, color: [f32; 4]) {
        if !corners.iter().all(finite) {
            return;
        }
        let Some(normal) = (corners[1] - corners[0])
            .cross(&(corners[2] - corners[0]))
            .try_normalize(1e-12)
        else {
            return;
        };
        let half = 0.5 * thickness * normal;
        let top = corners.map(|c| c + half);
        let bottom = corners.map(|c| c - half);
        self.triangle(top, normal, color);
        self.triangle([bottom[0], bottom[2], bottom[1]], -normal, color);
        let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
        for i in 0..3 {
            let j = (i + 1) % 3;
            let edge_mid = 0.5 * (corners[i] + corners[j]);
            let Some(out) = (edge_mid - centroid).try_normalize(1e-12) else {
                continue;
            };
            self.quad([bottom[i], bottom[j], top[j], top[i]], out, color);
        }
    }

    /// A flat quadrilateral with no thickness, `corners` in order around it, facing the way
    /// their winding says (it is seen from both sides: the scene does not cull).
    pub fn rectangle(&mut self, corners: [Vec3; 4], color: [f32; 4]) {
        if !corners.iter().all(finite) {
            return;
        }
        let Some(normal) = (corners[1] - corners[0])
            .cross(&(corners[3] - corners[0]))
            .try_normalize(1e-12)
        else {
            return;
        };
        self.quad(corners, normal, color);
    }

    /// Adds all of `other` after what is here.
    pub fn append(&mut self, other: &Mesh) {
        let offset = self.next_index();
        self.vertices.extend_from_slice(&other.vertices);
        self.indices
            .extend(other.indices.iter().map(|i| i.saturating_add(offset)));
    }

    fn triangle(&mut self, corners: [Vec3; 3], normal: Vec3, color: [f32; 4]) {
        let first = self.next_index();
        for c in corners {
            self.push(c, normal, color);
        }
        self.indices
            .extend_from_slice(&[first, first + 1, first + 2]);
    }

    fn quad(&mut self, corners: [Vec3; 4], normal: Vec3, color: [f32; 4]) {
        let first = self.next_index();
        for c in corners {
            self.push(c, normal, color);
        }
        self.indices
            .extend_from_slice(&[first, first + 1, first + 2, first, first + 2, first + 3]);
    }

    fn push(&mut self, position: Vec3, normal: Vec3, color: [f32; 4]) {
        self.vertices.push(Vertex {
            position: position.into(),
            normal: normal.into(),
            color,
        });
    }

    fn next_index(&self) -> u32 {
        u32::try_from(self.vertices.len()).unwrap_or(u32::MAX)
    }
}

/// The unit directions around an axis at which a round part (cylinder, cone) puts its vertices,
/// [`CYLINDER_SEGMENTS`] of them.
struct Ring {
    e1: Vec3,
    e2: Vec3,
}

impl Ring {
    /// The axis from `a` to `b` (its unit direction) and the ring around it; `None` for a part
    /// that could not be drawn: zero length, a non-finite end, or a radius that is not positive.
    fn along(a: &Vec3, b: &Vec3, radius: f32) -> Option<(Vec3, Ring)> {
        let dir = (b - a).try_normalize(1e-9)?;
        if !(finite(a) && finite(b) && radius.is_finite() && radius > 0.0) {
            return None;
        }
        let (e1, e2) = orthonormal_pair(&dir);
        Some((dir, Ring { e1, e2 }))
    }

    /// The `i`-th direction.
    fn at(&self, i: u32) -> Vec3 {
        let phi = std::f32::consts::TAU * i as f32 / CYLINDER_SEGMENTS as f32;
        phi.cos() * self.e1 + phi.sin() * self.e2
    }
}

/// Two unit vectors that, with `dir`, form a right-handed orthonormal basis.
pub fn orthonormal_pair(dir: &Vec3) -> (Vec3, Vec3) {
    let helper = if dir.z.abs() < 0.9 {
        Vec3::z()
    } else {
        Vec3::x()
    };
    let e1 = dir.cross(&helper).normalize();
    let e2 = dir.cross(&e1);
    (e1, e2)
}

fn finite(v: &Vec3) -> bool {
    v.iter().all(|c| c.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    const WHITE: [f32; 4] = [1.0; 4];

    fn indices_in_range(mesh: &Mesh) -> bool {
        mesh.indices
            .iter()
            .all(|&i| (i as usize) < mesh.vertices.len())
    }

    #[test]
    fn primitives_are_well_formed() {
        let mut mesh = Mesh::default();
        mesh.cylinder(Vec3::zeros(), Vec3::new(0.0, 0.0, 0.1), 0.01, WHITE);
        mesh.sphere(Vec3::new(0.1, 0.0, 0.0), 0.01, WHITE);
        mesh.cuboid(
            Vec3::zeros(),
            [Vec3::x(), Vec3::y(), Vec3::z()],
            [0.01, 0.02, 0.03],
            WHITE,
        );
        mesh.slab([Vec3::zeros(), Vec3::x(), Vec3::y()], 0.002, WHITE);
        mesh.cone(Vec3::zeros(), Vec3::new(0.0, 0.0, 0.02), 0.005, WHITE);
        let helix: Vec<Vec3> = (0..=48)
            .map(|i| {
                let a = i as f32 * 0.5;
                Vec3::new(0.003 * a.cos(), 0.003 * a.sin(), 0.001 * a)
            })
            .collect();
        mesh.tube(&helix, 0.0006, 8, WHITE);
        mesh.rectangle(
            [Vec3::zeros(), Vec3::x(), Vec3::x() + Vec3::y(), Vec3::y()],
            WHITE,
        );
        let copy = mesh.clone();
        mesh.append(&copy);
        assert_eq!(mesh.vertices.len(), 2 * copy.vertices.len());
        assert_eq!(mesh.indices.len() % 3, 0);
        assert!(indices_in_range(&mesh));
        for v in &mesh.vertices {
            let n = Vec3::from(v.normal).norm();
            assert!((n - 1.0).abs() < 1e-4, "normal {n}");
        }
    }

    #[test]
    fn bad_input_draws_nothing() {
        let mut mesh = Mesh::default();
        mesh.cylinder(Vec3::zeros(), Vec3::zeros(), 0.01, WHITE);
        mesh.cylinder(Vec3::zeros(), Vec3::new(f32::NAN, 0.0, 0.0), 0.01, WHITE);
        mesh.sphere(Vec3::new(f32::INFINITY, 0.0, 0.0), 0.01, WHITE);
        mesh.sphere(Vec3::zeros(), -1.0, WHITE);
        mesh.slab([Vec3::zeros(), Vec3::x(), 2.0 * Vec3::x()], 0.002, WHITE);
        mesh.cone(Vec3::zeros(), Vec3::zeros(), 0.01, WHITE);
        mesh.cone(Vec3::zeros(), Vec3::x(), f32::NAN, WHITE);
        mesh.tube(&[Vec3::zeros(), Vec3::zeros()], 0.001, 8, WHITE);
        mesh.tube(
            &[Vec3::zeros(), Vec3::new(0.0, f32::NAN, 0.0)],
            0.001,
            8,
            WHITE,
        );
        mesh.tube(&[], 0.001, 8, WHITE);
        mesh.rectangle(
            [Vec3::zeros(), Vec3::x(), 2.0 * Vec3::x(), 3.0 * Vec3::x()],
            WHITE,
        );
        mesh.rectangle([Vec3::new(f32::NAN, 0.0, 0.0); 4], WHITE);
        assert!(mesh.is_empty());
        assert!(mesh.vertices.is_empty());
    }

    #[test]
    fn cylinder_side_normals_point_outwards() {
        let mut mesh = Mesh::default();
        mesh.cylinder(Vec3::zeros(), Vec3::new(0.0, 0.1, 0.0), 0.01, WHITE);
        for v in &mesh.vertices {
            let p = Vec3::from(v.position);
            let radial = Vec3::new(p.x, 0.0, p.z);
            let n = Vec3::from(v.normal);
            assert!(radial.dot(&n) >= -1e-6);
        }
    }
}

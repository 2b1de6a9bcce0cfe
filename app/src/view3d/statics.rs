//! The parts of the view that depend only on the robot: the floor grid, the axes and the
//! workspace envelope. Built once per robot description and uploaded to the GPU once (the
//! renderer keeps them in their own vertex buffer and re-uploads only for a new [`StaticScene`]),
//! so a frame rebuilds and uploads only the moving robot.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use super::mesh::Mesh;
use super::model::RobotModel;
use super::{envelope, floor, scene};

/// Gives every static scene its own id, which the renderer compares to what it uploaded.
static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// The floor and axes (opaque), then the envelope (see-through), as one mesh.
#[derive(Debug)]
pub struct StaticScene {
    /// Unique per scene built: the GPU copy is replaced when it changes.
    pub id: u64,
    /// Floor and axes, then the envelope.
    pub mesh: Mesh,
    /// Where the envelope's triangles start in `mesh.indices`.
    pub envelope_from: usize,
    /// The robot it was built for.
    pub model: RobotModel,
}

impl StaticScene {
    /// The static parts for `model`.
    pub fn new(model: &RobotModel) -> Arc<Self> {
        let (reach, _) = scene::extent(&model.kin);
        let mut mesh = Mesh::default();
        floor::grid(&mut mesh, 1.15 * reach, scene::floor_height(model));
        floor::axes(&mut mesh, reach);
        let envelope_from = mesh.indices.len();
        mesh.append(&envelope::envelope(&model.kin));
        Arc::new(Self {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            mesh,
            envelope_from,
            model: *model,
        })
    }
}

#[cfg(test)]
mod tests {
    use delta_core::robot::RobotDescription;

    use super::*;

    #[test]
    fn each_build_has_its_own_id_and_the_envelope_comes_last() {
        let model = RobotModel::new(&RobotDescription::vca_delta());
        let (a, b) = (StaticScene::new(&model), StaticScene::new(&model));
        assert_ne!(a.id, b.id);
        assert!(a.envelope_from > 0 && a.envelope_from < a.mesh.indices.len());
        assert!(
            a.mesh.indices[..a.envelope_from]
                .iter()
                .all(|&i| { a.mesh.vertices[i as usize].color[3] == 1.0 })
        );
        assert!(
            a.mesh.indices[a.envelope_from..]
                .iter()
                .all(|&i| { a.mesh.vertices[i as usize].color[3] < 1.0 })
        );
    }
}

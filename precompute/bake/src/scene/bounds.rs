//! The bounding sphere of SPEC §1 "Views" (centre = the middle of the axis-aligned bounding box,
//! radius = the largest distance from it to a vertex): computed from a [`Model`]'s vertices, used
//! by [`crate::camera`] to place the 24 cameras and by [`crate::chain`] to check LOD alignment.

use glam::Vec3;

use super::Model;

/// The reference's bounding sphere (SPEC §1): centre at the middle of the axis-aligned bounding
/// box, radius the largest distance from that centre to a vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Sphere centre (object space).
    pub center: Vec3,
    /// Sphere radius (object units).
    pub radius: f32,
}

impl Bounds {
    /// The bounding sphere of the vertices referenced by the model's triangles (all vertices
    /// when it has no triangles). A model with no vertices gives a zero radius, which
    /// [`crate::camera::Camera::new`] refuses.
    pub fn of_model(model: &Model) -> Self {
        let used: Vec<Vec3> = if model.triangles.is_empty() {
            model.positions.clone()
        } else {
            model
                .triangles
                .iter()
                .flatten()
                .filter_map(|&i| model.positions.get(i as usize).copied())
                .collect()
        };
        Self::of_points(&used)
    }

    /// The bounding sphere of a point set per SPEC §1 (zero radius at the origin when empty).
    pub fn of_points(points: &[Vec3]) -> Self {
        let Some(&first) = points.first() else {
            return Self {
                center: Vec3::ZERO,
                radius: 0.0,
            };
        };
        let (lo, hi) = points
            .iter()
            .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        let center = 0.5 * (lo + hi);
        let radius = points
            .iter()
            .map(|&p| p.distance(center))
            .fold(0.0_f32, f32::max);
        Self { center, radius }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_are_aabb_centre_and_max_vertex_distance() {
        let pts = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 4.0, 0.0),
        ];
        let b = Bounds::of_points(&pts);
        assert_eq!(b.center, Vec3::new(1.0, 2.0, 0.0));
        assert!((b.radius - 5f32.sqrt()).abs() < 1e-6);
    }
}

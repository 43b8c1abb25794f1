//! Packet traversal of the obvhs BVH2 for coherent primary rays (Wald et al. 2001's "any ray
//! hits the box" packets): 4 × 4 neighbouring samples share one origin, so a node's slab
//! offsets `bounds − origin` and a triangle's `v0 − origin` and `ng·(v0 − origin)` are computed
//! once per packet and only the per-ray products run across the 16 lanes (plain arrays that
//! the compiler vectorises; no `target-cpu` needed).
//!
//! Each lane's result is that of obvhs's single-ray `RtTriangle::intersect` (Möller–Trumbore,
//! the same arithmetic) with the closest hit kept, except that the edge test has a tolerance of
//! 1e-6 in barycentric units so rays cannot slip through shared edges; ties in `t` go to the
//! lower BVH slot, so the hit does not depend on traversal order or on which other rays share
//! the packet.

use glam::Vec3A;

mod candidates;
mod frustum;
mod intersect;
mod screen;
mod traverse;

pub(crate) use candidates::{
    pixel_triangles, pixel_triangles_in, prepare, tile_triangles, Candidate, Prepared,
};
pub(crate) use frustum::PixelFrustum;
#[cfg(test)]
pub(crate) use intersect::trace_candidates_in;
pub(crate) use intersect::{intersect_rows, trace_candidates, Closest};
pub(crate) use screen::{screen_bounds, Projector, Screen, ScreenBounds};
pub(crate) use traverse::trace;
#[cfg(test)]
pub(crate) use traverse::trace_in;

/// Packet width in samples.
pub(crate) const LANES_X: usize = 4;
/// Packet height in samples.
pub(crate) const LANES_Y: usize = 4;
/// Rays per packet.
pub(crate) const LANES: usize = LANES_X * LANES_Y;

type F = [f32; LANES];

/// Up to [`LANES`] rays from one origin; unused lanes are inactive.
pub(crate) struct Packet {
    pub origin: Vec3A,
    pub dx: F,
    pub dy: F,
    pub dz: F,
    pub active: u32,
}

impl Packet {
    pub fn empty(origin: Vec3A) -> Self {
        Self {
            origin,
            dx: [0.0; LANES],
            dy: [0.0; LANES],
            dz: [1.0; LANES],
            active: 0,
        }
    }

    pub fn set(&mut self, lane: usize, d: Vec3A) {
        self.dx[lane] = d.x;
        self.dy[lane] = d.y;
        self.dz[lane] = d.z;
        self.active |= 1 << lane;
    }

    pub fn dir(&self, lane: usize) -> Vec3A {
        Vec3A::new(self.dx[lane], self.dy[lane], self.dz[lane])
    }
}

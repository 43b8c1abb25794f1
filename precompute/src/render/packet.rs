//! Ray packets of 4 × 4 neighbouring samples (coherent primary rays share one origin).

use glam::Vec3A;

use super::{Hit, Renderer};

/// Packet width in samples.
pub(crate) const LANES_X: usize = 4;
/// Packet height in samples.
pub(crate) const LANES_Y: usize = 4;
/// Rays per packet.
pub(crate) const LANES: usize = LANES_X * LANES_Y;

/// Up to [`LANES`] rays from one origin; unused lanes are inactive.
pub(crate) struct Packet {
    pub origin: Vec3A,
    pub dx: [f32; LANES],
    pub dy: [f32; LANES],
    pub dz: [f32; LANES],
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

/// Closest hits of the packet's active rays (inactive lanes are left as they are).
pub(crate) fn trace(r: &Renderer, p: &Packet, out: &mut [Hit; LANES]) {
    for (lane, o) in out.iter_mut().enumerate() {
        if p.active & (1 << lane) != 0 {
            *o = r.trace_single(p.origin, p.dir(lane));
        } else {
            *o = Hit::MISS;
        }
    }
}

//! `render` stage: an `obvhs` BVH2 ray tracer giving the value image `v` and the coverage image
//! of one view (SPEC §1), the two renders whose difference is Qu & Meyer's faceting signal (§2).
//!
//! * Primary rays only, `s × s` stratified samples per pixel at sub-pixel offsets
//!   `((a + 0.5)/s, (b + 0.5)/s)` averaged with a box filter; the same positions for every model,
//!   so a reference and an LOD are sampled identically.
//! * A sample's value is `v = a · (max(n·l, 0) + k_a)` (SPEC §1; Qu & Meyer §2.1's `I = n·l`
//!   plus an ambient term), with `a` the material's linear luminance times its texture
//!   ([`Texture::sample`](crate::scene::Texture::sample): bilinear, glTF wrap modes, repeat by
//!   default); misses take the background value.
//! * Shading models (Qu & Meyer §2.3): `flat` (geometric normal), `gouraud` (Lambert at the
//!   vertices, interpolated), `phong` (interpolated, renormalised normals). Faces are two-sided:
//!   where the geometric normal faces away from the ray the shading normals are negated.
//! * The BVH (obvhs BVH2, `RtTriangle`s reordered by `primitive_indices`) is built once per model
//!   in [`Renderer::new`]; rays are traced in coherent 4 × 4 sample packets (module `packet`) by
//!   `rayon` over bands of rows. Every pixel's result depends only on its own samples, summed
//!   in a fixed order, so images are identical whatever the thread count.

pub mod analytic;
mod band;
mod build;
mod error;
mod frame;
mod lanes;
pub mod noise;
mod packet;
#[cfg(test)]
mod paper_checks;
mod raster;
pub mod refine;
mod region;
mod settings;
#[cfg(test)]
mod tests;

use std::time::Duration;

use glam::{Vec2, Vec3, Vec3A};
use obvhs::{bvh2::Bvh2, rt_triangle::RtTriangle};

use crate::image::Image;
use crate::scene::Material;

pub use error::RenderError;
pub(crate) use frame::Frame;
#[cfg(test)]
use region::Visibility;
use settings::light_direction;
pub use settings::{Light, RenderSettings, MAX_SAMPLES_PER_AXIS};

/// Shading model (SPEC §1; Qu & Meyer §2.3): the table's vocabulary, `flat`, `gouraud`, `phong`.
pub use facetlod_tables::Shading;

pub use refine::{
    Coverage, EdgeSampling, DEFAULT_EDGE_SAMPLES, DEFAULT_EDGE_TOLERANCE, EDGE_DIFFERENCE,
    EDGE_SPAN, MAX_EDGE_SAMPLES, MAX_EDGE_TOLERANCE, REFINEMENT_RULE,
};

/// One rendered view: the value image `v` and the coverage image (fraction of each pixel's
/// samples that hit the object), both `N × N` for the camera's window.
#[derive(Clone, Debug, PartialEq)]
pub struct Render {
    /// Box-filtered sample values `v` (background where no sample hit).
    pub value: Image,
    /// Fraction of the pixel's samples that hit the object, in [0, 1].
    pub coverage: Image,
    /// Spread `max − min` of the pixel's base sample values (an input of the edge rule of
    /// [`refine`]; refinement leaves it as the base render measured it).
    pub span: Image,
    /// Primary rays traced (`N² · s²`).
    pub rays: u64,
    /// Rays that hit the object.
    pub hits: u64,
}

/// Per-triangle shading data, stored in BVH order.
#[derive(Clone, Copy, Debug)]
struct ShadeTri {
    n: [Vec3; 3],
    /// Unit geometric normal `(p1 − p0) × (p2 − p0)` normalised.
    ng: Vec3,
    uv: [Vec2; 3],
    material: u32,
}

/// A model prepared for ray tracing: its BVH (built once) and shading data.
pub struct Renderer {
    bvh: Bvh2,
    /// Triangles in BVH leaf order (`rt[i]` is model triangle `source[i]`).
    rt: Vec<RtTriangle>,
    shade: Vec<ShadeTri>,
    source: Vec<u32>,
    materials: Vec<Material>,
    has_uvs: bool,
    /// Depth of the BVH (root = 1), measured after the build.
    depth: usize,
    triangles: usize,
    dropped: usize,
    build_time: Duration,
}

/// The closest hit of one ray: BVH slot and the barycentric weights of vertices 1 and 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Hit {
    pub slot: u32,
    pub t: f32,
    pub u: f32,
    pub v: f32,
}

impl Hit {
    pub(crate) const MISS: Hit = Hit {
        slot: u32::MAX,
        t: f32::INFINITY,
        u: 0.0,
        v: 0.0,
    };
}

impl Renderer {
    /// Number of triangles traced (the model's, less the dropped zero-area ones).
    pub fn triangle_count(&self) -> usize {
        self.triangles
    }

    /// Number of zero-area triangles dropped when building.
    pub fn dropped_triangles(&self) -> usize {
        self.dropped
    }

    /// Wall time of the BVH build in [`Renderer::new`].
    pub fn build_time(&self) -> Duration {
        self.build_time
    }

    /// The model triangle index hit in BVH slot `slot`.
    pub fn source_triangle(&self, slot: usize) -> Option<u32> {
        self.source.get(slot).copied()
    }

    /// The value `v = a · (max(n·l, 0) + k_a)` of a hit (SPEC §1).
    #[inline(always)]
    pub(crate) fn shade(&self, ctx: &Frame, h: &Hit, dir: Vec3A) -> f32 {
        let tri = &self.shade[h.slot as usize];
        let (u, v) = (h.u, h.v);
        let w = 1.0 - u - v;
        // Two-sided faces: flip the shading normals where the geometric normal faces away from
        // the ray (SPEC §1).
        let flip = if Vec3A::from(tri.ng).dot(dir) > 0.0 {
            -1.0
        } else {
            1.0
        };
        let l = ctx.light;
        let lambert = match ctx.settings.shading {
            Shading::Flat => (flip * tri.ng.dot(l)).max(0.0),
            Shading::Gouraud => {
                let d = tri.n.map(|n| (flip * n.dot(l)).max(0.0));
                w * d[0] + u * d[1] + v * d[2]
            }
            Shading::Phong => {
                let n = w * tri.n[0] + u * tri.n[1] + v * tri.n[2];
                let n = n.try_normalize().unwrap_or(tri.ng);
                (flip * n.dot(l)).max(0.0)
            }
        };
        let m = &self.materials[tri.material as usize];
        let mut a = m.base_luminance;
        if let (Some(tex), true) = (&m.texture, self.has_uvs) {
            let uv = w * tri.uv[0] + u * tri.uv[1] + v * tri.uv[2];
            a *= tex.sample(uv);
        }
        if let Some(noise) = &ctx.noise {
            a *= noise.factor_on_ray(ctx.origin, dir, h.t);
        }
        a * (lambert + ctx.settings.ambient)
    }

    /// Traces one ray with obvhs's own single-ray traversal (reference path for tests).
    pub(crate) fn trace_single(&self, origin: Vec3A, dir: Vec3A) -> Hit {
        let ray = obvhs::ray::Ray::new_inf(origin, dir);
        let mut hit = obvhs::ray::RayHit::none();
        if self
            .bvh
            .ray_traverse(ray, &mut hit, |ray, id| self.rt[id].intersect(ray))
        {
            let slot = hit.primitive_id as usize;
            let r = obvhs::ray::Ray::new_inf(origin, dir);
            let bc = self.rt[slot].compute_barycentric(&r);
            Hit {
                slot: slot as u32,
                t: hit.t,
                u: bc.x,
                v: bc.y,
            }
        } else {
            Hit::MISS
        }
    }
}

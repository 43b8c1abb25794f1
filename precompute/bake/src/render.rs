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
mod lanes;
pub mod noise;
mod packet;
#[cfg(test)]
mod paper_checks;
mod raster;
pub mod refine;
#[cfg(test)]
mod tests;

use std::time::{Duration, Instant};

use glam::{Vec2, Vec3, Vec3A};
use obvhs::{bvh2::Bvh2, rt_triangle::RtTriangle, triangle::Triangle, BvhBuildParams};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::image::Image;
use crate::scene::{Material, Model, ModelError};

/// Errors from building a renderer or rendering.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// A solid texture setting out of range.
    #[error(
        "solid texture {0:?}: frequency must be finite and > 0, contrast in [0, 1], stretch finite"
    )]
    BadSolidTexture(noise::PerlinTexture),
    /// The model has no (non-degenerate) triangle to trace.
    #[error("model '{model}' has no renderable triangle ({dropped} zero-area triangles dropped)")]
    NoTriangles {
        /// Model name.
        model: String,
        /// Zero-area triangles dropped.
        dropped: usize,
    },
    /// The model is inconsistent ([`Model::check`]) or has a non-finite normal or UV.
    #[error("model '{model}': {source}")]
    Model {
        /// Model name.
        model: String,
        /// What is wrong.
        #[source]
        source: ModelError,
    },
    /// A texture's texel array does not match its size.
    #[error(
        "model '{model}': texture of material {material} is {width}×{height} but has {len} texels"
    )]
    BadTexture {
        /// Model name.
        model: String,
        /// Material index.
        material: usize,
        /// Texture width.
        width: u32,
        /// Texture height.
        height: u32,
        /// Number of texels.
        len: usize,
    },
    /// A material's base luminance is NaN or infinite.
    #[error(
        "render settings: model '{model}': material {material} has a non-finite base luminance"
    )]
    NonFiniteLuminance {
        /// Model name.
        model: String,
        /// Material index.
        material: usize,
    },
    /// The light direction is not finite or is zero.
    #[error("render settings: light direction {light:?} must be finite and non-zero")]
    BadLight {
        /// The light.
        light: Light,
    },
    /// `samples_per_axis` is 0 or more than [`MAX_SAMPLES_PER_AXIS`].
    #[error("render settings: samples_per_axis = {samples} must be in 1..={max}")]
    SamplesOutOfRange {
        /// The samples per axis asked for.
        samples: u32,
        /// [`MAX_SAMPLES_PER_AXIS`].
        max: u32,
    },
    /// The background or the ambient term is NaN or infinite.
    #[error("render settings: background ({background}) and ambient ({ambient}) must be finite")]
    NonFiniteShading {
        /// The background value.
        background: f32,
        /// The ambient term.
        ambient: f32,
    },
    /// The stopping rule's tolerance is negative or not finite.
    #[error("render settings: edge tolerance = {0} must be finite and ≥ 0")]
    EdgeToleranceOutOfRange(f64),
    /// `S_edge` is 0 or more than [`MAX_EDGE_SAMPLES`] where refinement needs it.
    #[error("render settings: edge samples = {samples} must be in 1..={max}")]
    EdgeSamplesOutOfRange {
        /// The edge samples asked for.
        samples: u32,
        /// [`MAX_EDGE_SAMPLES`].
        max: u32,
    },
    /// A render to refine is not the camera window's size.
    #[error(
        "render settings: refinement of a {width}×{height} render with a {window}×{window} \
         camera window"
    )]
    RenderSizeMismatch {
        /// The render's width.
        width: usize,
        /// The render's height.
        height: usize,
        /// The camera window's side N.
        window: usize,
    },
    /// A pixel to refine is outside the camera window.
    #[error("render settings: pixel {pixel} is outside the {window}×{window} window")]
    PixelOutsideWindow {
        /// The pixel index (row-major).
        pixel: u32,
        /// The camera window's side N.
        window: usize,
    },
    /// A chain refinement with a different number of renderers and renders.
    #[error("render settings: {renderers} renderers for {renders} renders")]
    RendererCountMismatch {
        /// Renderers given.
        renderers: usize,
        /// Renders given.
        renders: usize,
    },
}

/// Shading model (SPEC §1; Qu & Meyer §2.3): the table's vocabulary, `flat`, `gouraud`, `phong`.
pub use facetlod_tables::Shading;

/// The directional light (SPEC §1). Vectors point *towards* the light (the `l` of `n·l`) and
/// need not be unit length.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Light {
    /// Shines along the view direction: `l = −forward` (Qu & Meyer's "perpendicular" light).
    #[default]
    Headlight,
    /// Fixed in camera space: `[x, y, z]` with x = image right, y = image up, z = towards the
    /// viewer (`−forward`), so `Camera([0, 0, 1])` is the headlight.
    Camera([f32; 3]),
    /// Fixed in object space.
    Object([f32; 3]),
}

impl Light {
    /// The unit direction towards the light in object space for this camera.
    pub fn direction(&self, camera: &Camera) -> Result<Vec3, RenderError> {
        let v = match *self {
            Light::Headlight => -camera.forward,
            Light::Camera([x, y, z]) => camera.right * x + camera.up * y - camera.forward * z,
            Light::Object(v) => Vec3::from(v),
        };
        if v.is_finite() && v.length_squared() > 1e-20 {
            Ok(v.normalize())
        } else {
            Err(RenderError::BadLight { light: *self })
        }
    }
}

/// Everything that fixes how a view is rendered (SPEC §1 defaults).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderSettings {
    /// Shading model (default `phong`).
    pub shading: Shading,
    /// Light (default headlight).
    pub light: Light,
    /// `s`: samples per pixel along each axis (default 2, so 4 samples per pixel).
    pub samples_per_axis: u32,
    /// Value `v_bg` of rays that miss (default 0.18).
    pub background: f32,
    /// Ambient term `k_a` (default 0).
    pub ambient: f32,
    /// A solid Perlin noise texture on every model (default none; [`noise`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub texture: Option<noise::PerlinTexture>,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            shading: Shading::Phong,
            light: Light::Headlight,
            samples_per_axis: 2,
            background: 0.18,
            ambient: 0.0,
            texture: None,
        }
    }
}

/// The most samples per axis accepted (64² = 4096 samples per pixel).
pub const MAX_SAMPLES_PER_AXIS: u32 = 64;

pub use refine::{
    EdgeSampling, DEFAULT_EDGE_SAMPLES, DEFAULT_EDGE_TOLERANCE, EDGE_DIFFERENCE, EDGE_SPAN,
    MAX_EDGE_SAMPLES, MAX_EDGE_TOLERANCE, REFINEMENT_RULE,
};

impl RenderSettings {
    /// Checks the settings: `1 ≤ s ≤ 64`, finite background and ambient.
    pub fn validate(&self) -> Result<(), RenderError> {
        if self.samples_per_axis == 0 || self.samples_per_axis > MAX_SAMPLES_PER_AXIS {
            return Err(RenderError::SamplesOutOfRange {
                samples: self.samples_per_axis,
                max: MAX_SAMPLES_PER_AXIS,
            });
        }
        if let Some(t) = self.texture.filter(|t| !t.is_valid()) {
            return Err(RenderError::BadSolidTexture(t));
        }
        if !self.background.is_finite() || !self.ambient.is_finite() {
            return Err(RenderError::NonFiniteShading {
                background: self.background,
                ambient: self.ambient,
            });
        }
        Ok(())
    }
}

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
    /// Validates the model and builds its BVH (obvhs BVH2, `medium_build`). Zero-area triangles
    /// are dropped and counted ([`Renderer::dropped_triangles`]).
    pub fn new(model: &Model) -> Result<Renderer, RenderError> {
        check_attributes(model)?;
        let materials = checked_materials(model)?;
        let Traceable {
            tris,
            kept,
            dropped,
        } = Traceable::of(model)?;
        let start = Instant::now();
        let bvh = obvhs::bvh2::builder::build_bvh2_from_tris(
            &tris,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let build_time = start.elapsed();
        let has_uvs = !model.uvs.is_empty();
        let LeafOrder { rt, shade, source } = LeafOrder::of(model, &bvh, &tris, &kept, has_uvs);
        let depth = bvh_depth(&bvh);
        Ok(Renderer {
            bvh,
            rt,
            shade,
            source,
            materials,
            has_uvs,
            depth,
            triangles: tris.len(),
            dropped,
            build_time,
        })
    }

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

    /// Renders the camera's whole `N × N` window.
    pub fn render(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<Render, RenderError> {
        let n = camera.window;
        self.render_region(camera, settings, 0..n, 0..n)
    }

    /// Renders the part `columns × rows` of the camera's window (pixel indices of the full
    /// window), e.g. a few scanlines; pixels are exactly those of [`Renderer::render`].
    pub fn render_region(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
        columns: std::ops::Range<usize>,
        rows: std::ops::Range<usize>,
    ) -> Result<Render, RenderError> {
        self.render_region_with(camera, settings, columns, rows, None)
    }

    /// [`Renderer::render_region`] with the closest hits found by `visibility` (`None`: as
    /// [`Renderer::visibility_for`] chooses).
    pub(crate) fn render_region_with(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
        columns: std::ops::Range<usize>,
        rows: std::ops::Range<usize>,
        visibility: Option<Visibility>,
    ) -> Result<Render, RenderError> {
        settings.validate()?;
        let light = light_direction(settings, camera)?;
        let n = camera.window;
        let columns = columns.start.min(n)..columns.end.min(n);
        let rows = rows.start.min(n)..rows.end.min(n);
        let width = columns.len();
        let height = rows.len();
        let s = settings.samples_per_axis as usize;
        let ctx = Frame::new(camera, settings, light, columns.start);
        let mut value = vec![0.0f32; width * height];
        let mut coverage = vec![0.0f32; width * height];
        let mut span = vec![0.0f32; width * height];
        let visibility =
            visibility.unwrap_or_else(|| self.visibility_for((width * height * s * s) as u64));
        let (band_rows, bins) = match visibility {
            Visibility::Traverse => (BAND_ROWS, None),
            _ => {
                let grid = raster::Grid {
                    s,
                    x0: columns.start,
                    y0: rows.start,
                    width,
                    height,
                    half: ctx.half,
                    band_rows: BIN_BAND_ROWS,
                };
                let bins = match visibility {
                    #[cfg(test)]
                    Visibility::Everything => raster::Bins::everywhere(self, &grid),
                    _ => raster::Bins::new(self, &ctx.screen(), &grid),
                };
                (BIN_BAND_ROWS, Some(bins))
            }
        };
        let band = band_rows * width;
        let hits: u64 = if width == 0 {
            0
        } else {
            value
                .par_chunks_mut(band)
                .zip(coverage.par_chunks_mut(band))
                .zip(span.par_chunks_mut(band))
                .enumerate()
                .map(|(b, ((vband, cband), sband))| {
                    let out = BandOut {
                        value: vband,
                        coverage: cband,
                        span: sband,
                    };
                    let band = bins.as_ref().map(|bins| bins.band(b));
                    self.render_band(&ctx, rows.start + b * band_rows, width, out, band)
                })
                .sum()
        };
        let to_image = |d: Vec<f32>| {
            Image::from_vec(width, height, d).unwrap_or_else(|| Image::filled(0, 0, 0.0))
        };
        Ok(Render {
            value: to_image(value),
            coverage: to_image(coverage),
            span: to_image(span),
            rays: (width * height * s * s) as u64,
            hits,
        })
    }

    /// The choice [`Renderer::render_region`] makes for a region of `samples` samples: bins
    /// ([`raster`]) where the region has at least [`BIN_SAMPLES_PER_TRIANGLE`] samples per
    /// triangle, else the traversal.
    pub(crate) fn visibility_for(&self, samples: u64) -> Visibility {
        if samples >= BIN_SAMPLES_PER_TRIANGLE * self.rt.len() as u64 {
            Visibility::Bins
        } else {
            Visibility::Traverse
        }
    }

    /// A band of pixel rows starting at window row `j0`: its `rows·s` sample rows are traced in
    /// packets of 4 × 4 neighbouring samples, by the traversal or, given the band of the
    /// region's bins, by them ([`raster::trace_band`]).
    fn render_band(
        &self,
        ctx: &Frame,
        j0: usize,
        width: usize,
        out_band: BandOut<'_>,
        bins: Option<raster::Band<'_>>,
    ) -> u64 {
        let s = ctx.s;
        let rows = out_band.value.len() / width;
        let inv_s = 1.0 / s as f64;
        let sample_cols = width * s;
        let sample_rows = rows * s;
        // The direction of sample (column c, row r) of the band is `right·x − up·y + forward`
        // (SPEC §1): the two products per column and per row, each the same `f32` operation
        // as per sample. Sample row r is pixel row j0 + r / s, sub-row r % s; its image y is
        // j + (b' + 0.5)/s − N/2, and likewise x.
        let xs: Vec<Vec3A> = (0..sample_cols)
            .map(|c| {
                let x = (ctx.x0 * s + c) as f64 * inv_s + 0.5 * inv_s - ctx.half;
                ctx.right * x as f32
            })
            .collect();
        let ys: Vec<Vec3A> = (0..sample_rows)
            .map(|r| {
                let y = (j0 * s + r) as f64 * inv_s + 0.5 * inv_s - ctx.half;
                ctx.up * y as f32
            })
            .collect();
        // The packet of block (bx, by): samples 4·bx … and rows 4·by … of the band.
        let packet_of = |bx: usize, by: usize| {
            let (sx, sy) = (bx * packet::LANES_X, by * packet::LANES_Y);
            let rows_here = (sample_rows - sy).min(packet::LANES_Y);
            let cols_here = (sample_cols - sx).min(packet::LANES_X);
            let mut rays = packet::Packet::empty(ctx.origin);
            for b in 0..rows_here {
                for a in 0..cols_here {
                    let d = xs[sx + a] - ys[sy + b] + ctx.forward;
                    rays.set(b * packet::LANES_X + a, d);
                }
            }
            rays
        };
        let blocks_x = sample_cols.div_ceil(packet::LANES_X);
        let blocks_y = sample_rows.div_ceil(packet::LANES_Y);
        let binned = bins.map(|b| raster::trace_band(self, b, (blocks_x, blocks_y), packet_of));
        let inv = 1.0 / (s * s) as f32;
        let mut hits = 0u64;
        let mut write = |p: usize, (v, h, lo, hi): (f32, u32, f32, f32)| {
            out_band.value[p] = v * inv;
            out_band.coverage[p] = h as f32 * inv;
            out_band.span[p] = hi - lo;
            hits += u64::from(h);
        };
        let mut out = [Hit::MISS; packet::LANES];
        let mut values = [0.0f32; packet::LANES];
        // Where s divides the packet's sides every packet holds whole pixels (the band's
        // sample rows and columns are multiples of s): each pixel is summed from the packet
        // right away, and a packet whose samples all miss gives each of its pixels the sum of
        // s² background samples, computed once. Otherwise the samples are kept and summed
        // after.
        let whole = packet::LANES_X.is_multiple_of(s) && packet::LANES_Y.is_multiple_of(s);
        let background = ctx.settings.background;
        let missed = pixel_sum(std::iter::repeat_n((background, false), s * s));
        let mut samples = if whole {
            Vec::new()
        } else {
            vec![(0.0f32, false); sample_cols * sample_rows]
        };
        for by in 0..blocks_y {
            let sy = by * packet::LANES_Y;
            let rows_here = (sample_rows - sy).min(packet::LANES_Y);
            for bx in 0..blocks_x {
                let sx = bx * packet::LANES_X;
                let cols_here = (sample_cols - sx).min(packet::LANES_X);
                // The packet's hits (a packet no bin reaches has none, and no rays).
                let traced;
                let rays = match &binned {
                    Some(blocks) => match &blocks[by * blocks_x + bx] {
                        Some((rays, closest)) => {
                            closest.write(&mut out);
                            Some(rays)
                        }
                        None => {
                            out = [Hit::MISS; packet::LANES];
                            None
                        }
                    },
                    None => {
                        traced = packet_of(bx, by);
                        packet::trace(self, &traced, &mut out);
                        Some(&traced)
                    }
                };
                if whole && out.iter().all(|h| h.slot == u32::MAX) {
                    for pb in (0..rows_here).step_by(s) {
                        for pa in (0..cols_here).step_by(s) {
                            write(((sy + pb) / s) * width + (sx + pa) / s, missed);
                        }
                    }
                    continue;
                }
                for b in 0..rows_here {
                    for a in 0..cols_here {
                        let lane = b * packet::LANES_X + a;
                        let h = &out[lane];
                        values[lane] = match rays {
                            Some(rays) if h.slot != u32::MAX => self.shade(ctx, h, rays.dir(lane)),
                            _ => background,
                        };
                    }
                }
                if whole {
                    for pb in (0..rows_here).step_by(s) {
                        for pa in (0..cols_here).step_by(s) {
                            let lanes = (pb..pb + s)
                                .flat_map(|b| (pa..pa + s).map(move |a| b * packet::LANES_X + a));
                            let pixel =
                                pixel_sum(lanes.map(|l| (values[l], out[l].slot != u32::MAX)));
                            write(((sy + pb) / s) * width + (sx + pa) / s, pixel);
                        }
                    }
                } else {
                    for b in 0..rows_here {
                        for a in 0..cols_here {
                            let lane = b * packet::LANES_X + a;
                            samples[(sy + b) * sample_cols + sx + a] =
                                (values[lane], out[lane].slot != u32::MAX);
                        }
                    }
                }
            }
        }
        if !whole {
            let samples = &samples;
            for pr in 0..rows {
                for pc in 0..width {
                    let row = |b: usize| (pr * s + b) * sample_cols + pc * s;
                    let pixel =
                        pixel_sum((0..s).flat_map(|b| (0..s).map(move |a| samples[row(b) + a])));
                    write(pr * width + pc, pixel);
                }
            }
        }
        hits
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

/// A pixel's samples `(value, hit)` in their order (sub-row, then sub-column): the sum of the
/// values, the hit count, and the smallest and largest value (`<`/`>`, which give `f32::min`'s
/// and `max`'s values on non-NaN inputs and also skip a NaN).
#[inline(always)]
fn pixel_sum(samples: impl Iterator<Item = (f32, bool)>) -> (f32, u32, f32, f32) {
    let (mut v, mut h) = (0.0f32, 0u32);
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for (x, hit) in samples {
        v += x;
        lo = if x < lo { x } else { lo };
        hi = if x > hi { x } else { hi };
        h += u32::from(hit);
    }
    (v, h, lo, hi)
}

/// Checks the model's arrays ([`Model::check`]: lengths, finite positions, vertex and material
/// indices) and that its normals and UVs are finite.
fn check_attributes(model: &Model) -> Result<(), RenderError> {
    let bad_model = |source| RenderError::Model {
        model: model.name.clone(),
        source,
    };
    model.check().map_err(bad_model)?;
    let has_uvs = !model.uvs.is_empty();
    let non_finite = |attribute, vertex| bad_model(ModelError::NonFinite { attribute, vertex });
    for (i, n) in model.normals.iter().enumerate() {
        if !n.is_finite() {
            return Err(non_finite("normal", i));
        }
        if has_uvs && !model.uvs[i].is_finite() {
            return Err(non_finite("uv", i));
        }
    }
    Ok(())
}

/// The model's materials (one default material where it has none), each with a texture whose
/// texels match its size and a finite base luminance.
fn checked_materials(model: &Model) -> Result<Vec<Material>, RenderError> {
    let materials = if model.materials.is_empty() {
        vec![Material::default()]
    } else {
        model.materials.clone()
    };
    for (k, m) in materials.iter().enumerate() {
        if let Some(t) = &m.texture {
            let expected = t.width as usize * t.height as usize;
            if expected == 0 || t.texels.len() != expected {
                return Err(RenderError::BadTexture {
                    model: model.name.clone(),
                    material: k,
                    width: t.width,
                    height: t.height,
                    len: t.texels.len(),
                });
            }
        }
        if !m.base_luminance.is_finite() {
            return Err(RenderError::NonFiniteLuminance {
                model: model.name.clone(),
                material: k,
            });
        }
    }
    Ok(materials)
}

/// The model's triangles with a non-zero, finite area: what the BVH is built from.
struct Traceable {
    /// The triangles, in model order.
    tris: Vec<Triangle>,
    /// `tris[i]` is model triangle `kept[i]`.
    kept: Vec<u32>,
    /// Zero-area (or non-finite) triangles left out.
    dropped: usize,
}

impl Traceable {
    /// The traceable triangles of `model`; an error where there is none.
    fn of(model: &Model) -> Result<Traceable, RenderError> {
        let mut tris = Vec::with_capacity(model.triangles.len());
        let mut kept = Vec::with_capacity(model.triangles.len());
        let mut dropped = 0;
        for (t, idx) in model.triangles.iter().enumerate() {
            let p = idx.map(|i| model.positions[i as usize]);
            let ng = (p[1] - p[0]).cross(p[2] - p[0]);
            if !ng.is_finite() || ng.length_squared() <= 0.0 {
                dropped += 1;
                continue;
            }
            tris.push(Triangle {
                v0: p[0].into(),
                v1: p[1].into(),
                v2: p[2].into(),
            });
            kept.push(t as u32);
        }
        if tris.is_empty() {
            return Err(RenderError::NoTriangles {
                model: model.name.clone(),
                dropped,
            });
        }
        Ok(Traceable {
            tris,
            kept,
            dropped,
        })
    }
}

/// The per-triangle data in BVH leaf order (`bvh.primitive_indices`).
struct LeafOrder {
    rt: Vec<RtTriangle>,
    shade: Vec<ShadeTri>,
    source: Vec<u32>,
}

impl LeafOrder {
    /// Reorders `tris` (model triangles `kept`) as the BVH's leaves reference them.
    fn of(model: &Model, bvh: &Bvh2, tris: &[Triangle], kept: &[u32], has_uvs: bool) -> LeafOrder {
        let len = bvh.primitive_indices.len();
        let mut out = LeafOrder {
            rt: Vec::with_capacity(len),
            shade: Vec::with_capacity(len),
            source: Vec::with_capacity(len),
        };
        for &pi in &bvh.primitive_indices {
            let pi = pi as usize;
            let t = kept[pi] as usize;
            out.rt.push(RtTriangle::from(&tris[pi]));
            out.shade.push(ShadeTri::of(model, t, has_uvs));
            out.source.push(t as u32);
        }
        out
    }
}

impl ShadeTri {
    /// The shading data of model triangle `t`.
    fn of(model: &Model, t: usize, has_uvs: bool) -> ShadeTri {
        let idx = model.triangles[t];
        let p = idx.map(|i| model.positions[i as usize]);
        let ng = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        let n = idx.map(|i| model.normals[i as usize]);
        let uv = if has_uvs {
            idx.map(|i| model.uvs[i as usize])
        } else {
            [Vec2::ZERO; 3]
        };
        ShadeTri {
            n,
            ng,
            uv,
            material: model.triangle_materials.get(t).copied().unwrap_or(0),
        }
    }
}

/// The number of levels of a BVH2 (1 for a lone root leaf).
fn bvh_depth(bvh: &Bvh2) -> usize {
    let mut deepest = 0;
    let mut todo = vec![(0usize, 1usize)];
    while let Some((i, d)) = todo.pop() {
        let Some(node) = bvh.nodes.get(i) else {
            continue;
        };
        deepest = deepest.max(d);
        if node.prim_count == 0 {
            let c = node.first_index as usize;
            todo.push((c, d + 1));
            todo.push((c + 1, d + 1));
        }
    }
    deepest
}

/// Pixel rows per parallel work item.
const BAND_ROWS: usize = 4;

/// Pixel rows per parallel work item with bins: a triangle whose bounds span two bands is
/// listed in both, so bands taller than the traversal's halve those repeats.
const BIN_BAND_ROWS: usize = 8;

/// Samples per triangle from which a region's closest hits are found by bins ([`raster`]):
/// each triangle then costs about as much as a few of the region's packets. Measured on the
/// bunny (docs/benchmarks/bake.md).
const BIN_SAMPLES_PER_TRIANGLE: u64 = 4;

/// How a region's closest hits are found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Visibility {
    /// A BVH traversal per packet ([`packet::trace`]).
    Traverse,
    /// Triangles sorted into bands by their image-plane bounds ([`raster`]).
    Bins,
    /// Every sample against every triangle (tests: what the bins must give).
    #[cfg(test)]
    Everything,
}

/// The output rows of one band.
struct BandOut<'a> {
    value: &'a mut [f32],
    coverage: &'a mut [f32],
    span: &'a mut [f32],
}

/// Per-render constants.
pub(crate) struct Frame {
    /// The camera window's side N.
    window: usize,
    origin: Vec3A,
    /// `right / f`.
    right: Vec3A,
    /// `up / f`.
    up: Vec3A,
    forward: Vec3A,
    half: f64,
    s: usize,
    light: Vec3,
    settings: RenderSettings,
    x0: usize,
    /// The solid texture in the camera's bounding-sphere frame.
    noise: Option<noise::SolidNoise>,
}

impl Frame {
    /// The ray direction through image point `(x, y)`, in pixels from the window's centre
    /// (y down).
    #[inline(always)]
    fn direction(&self, x: f64, y: f64) -> Vec3A {
        self.right * x as f32 - self.up * y as f32 + self.forward
    }

    /// The frustum of the pixel square `[px, px + 1] × [py, py + 1]` (image coordinates as in
    /// [`Frame::direction`]): every direction `direction(x, y)` with `(x, y)` in the square
    /// lies in it, rounding included ([`packet::PixelFrustum`]).
    fn pixel_frustum(&self, px: f64, py: f64) -> packet::PixelFrustum {
        self.square_frustum(px, py, 1.0)
    }

    /// The image plane for [`packet::screen_bounds`].
    fn screen(&self) -> packet::Screen {
        packet::Screen {
            origin: self.origin,
            right: self.right.as_dvec3(),
            up: self.up.as_dvec3(),
            forward: self.forward.as_dvec3(),
        }
    }

    /// The frustum of the square `[px, px + size] × [py, py + size]` (a tile of pixels), in the
    /// same sense as [`Frame::pixel_frustum`].
    fn square_frustum(&self, px: f64, py: f64, size: f64) -> packet::PixelFrustum {
        // The side planes from the basis in f64: the plane of the directions with image
        // `x = x₀` is spanned by `right·x₀ + forward` and `up`, that of `y = y₀` by
        // `forward − up·y₀` and `right`. Crossing two corner directions instead, which differ
        // by a pixel's angle (about 1e-3), would cancel: in f32 their rounding tilts the plane
        // by up to 1e-4 rad, more than the tests' slack of 1e-5.
        let (r, u, f) = (
            self.right.as_dvec3(),
            self.up.as_dvec3(),
            self.forward.as_dvec3(),
        );
        let (x1, y1) = (px + size, py + size);
        let normals = [
            (f - u * py).cross(r),
            (r * x1 + f).cross(u),
            (f - u * y1).cross(r),
            (r * px + f).cross(u),
        ];
        packet::PixelFrustum::new(
            self.origin,
            [
                self.direction(px, py),
                self.direction(x1, py),
                self.direction(x1, y1),
                self.direction(px, y1),
            ],
            normals,
        )
    }

    /// The constants of `camera` and `settings` for window columns from `x0` on, with the light
    /// direction `light` (see [`light_direction`]).
    fn new(camera: &Camera, settings: &RenderSettings, light: Vec3, x0: usize) -> Self {
        Self {
            window: camera.window,
            origin: camera.position.into(),
            right: Vec3A::from(camera.right) * (1.0 / camera.focal) as f32,
            up: Vec3A::from(camera.up) * (1.0 / camera.focal) as f32,
            forward: camera.forward.into(),
            half: camera.window as f64 / 2.0,
            s: settings.samples_per_axis as usize,
            light,
            settings: *settings,
            x0,
            noise: settings.texture.map(|t| {
                noise::SolidNoise::new(&t, camera.bounds.center.into(), camera.bounds.radius)
            }),
        }
    }
}

fn light_direction(settings: &RenderSettings, camera: &Camera) -> Result<Vec3, RenderError> {
    settings.light.direction(camera)
}

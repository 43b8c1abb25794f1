//! Solid gradient noise as a material option: Perlin 1985 ("An Image Synthesizer", SIGGRAPH),
//! with the quintic interpolant and the 12 edge gradients of Perlin 2002 ("Improving Noise",
//! SIGGRAPH). A solid texture needs no UVs: it is evaluated at a 3-D point of the object's
//! frame.
//!
//! Where the noise is evaluated: at the point where the pixel's ray enters the reference's
//! bounding sphere, in object space. That is a solid texture seen through the sphere's shell:
//! it turns with the object and scales with it, and the reference and every LOD, rendered with
//! the same rays, carry exactly the same texture in every pixel. At the hit point itself (a
//! plain solid texture) an LOD's texture would differ from the reference's by the noise's
//! gradient times the depth offset of the LOD's surface. At the faceting signal's own
//! frequency that difference is as large as the faceting itself (about `π·a/2` of it on a
//! cylinder: the sagitta `(π/N)²/2` times the gradient `2π·N/(2π)` against the normal error
//! `π/N`), so a texture meant to mask the facets would add a signal of its own. Qu & Meyer add
//! the same texture to both images; this is its solid-texture form.
//!
//! The lattice gradients come from an integer hash of the cell and the seed instead of Perlin's
//! permutation table (the same noise family, any seed, no table to build per render).
//! [`PerlinTexture::frequency`] is in cycles per bounding radius: the lattice is scaled so that
//! the energy-weighted mean frequency of a plane slice of the noise is that frequency
//! ([`SLICE_MEAN_FREQUENCY`], measured by this module's tests).

use glam::Vec3A;

pub use facetlod_tables::PerlinTexture;

/// The energy-weighted mean spatial frequency of a plane slice of unit-lattice noise, in cycles
/// per lattice unit (`slice_mean_frequency_is_the_documented_constant` measures it: 0.53).
pub const SLICE_MEAN_FREQUENCY: f32 = 0.53;

/// Perlin 2002's gradient set: the 12 edge midpoints of a cube (and 4 repeats, so a 4-bit hash
/// picks one without bias toward any axis).
const GRADIENTS: [[f32; 3]; 16] = [
    [1.0, 1.0, 0.0],
    [-1.0, 1.0, 0.0],
    [1.0, -1.0, 0.0],
    [-1.0, -1.0, 0.0],
    [1.0, 0.0, 1.0],
    [-1.0, 0.0, 1.0],
    [1.0, 0.0, -1.0],
    [-1.0, 0.0, -1.0],
    [0.0, 1.0, 1.0],
    [0.0, -1.0, 1.0],
    [0.0, 1.0, -1.0],
    [0.0, -1.0, -1.0],
    [1.0, 1.0, 0.0],
    [0.0, -1.0, 1.0],
    [-1.0, 1.0, 0.0],
    [0.0, -1.0, -1.0],
];

/// A 32-bit hash of a lattice point and the seed (a multiply–xorshift finaliser, as in
/// MurmurHash3's `fmix32`).
fn hash(x: i32, y: i32, z: i32, seed: u32) -> u32 {
    let mut h = seed
        ^ (x as u32).wrapping_mul(0x8DA6_B343)
        ^ (y as u32).wrapping_mul(0xD816_3841)
        ^ (z as u32).wrapping_mul(0xCB1A_B31F);
    h ^= h >> 16;
    h = h.wrapping_mul(0x85EB_CA6B);
    h ^= h >> 13;
    h = h.wrapping_mul(0xC2B2_AE35);
    h ^ (h >> 16)
}

/// Perlin 2002's interpolant `6t⁵ − 15t⁴ + 10t³` (C² at the lattice).
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// Gradient noise at `p` (lattice units), in about [−1, 1] (clamped there).
pub fn noise(p: Vec3A, seed: u32) -> f32 {
    let cell = p.floor();
    let f = p - cell;
    let (ix, iy, iz) = (cell.x as i32, cell.y as i32, cell.z as i32);
    let corner = |dx: i32, dy: i32, dz: i32| {
        let g = GRADIENTS[(hash(ix + dx, iy + dy, iz + dz, seed) & 15) as usize];
        let d = f - Vec3A::new(dx as f32, dy as f32, dz as f32);
        g[0] * d.x + g[1] * d.y + g[2] * d.z
    };
    let (u, v, w) = (fade(f.x), fade(f.y), fade(f.z));
    let lerp = |a: f32, b: f32, t: f32| a + t * (b - a);
    let x00 = lerp(corner(0, 0, 0), corner(1, 0, 0), u);
    let x10 = lerp(corner(0, 1, 0), corner(1, 1, 0), u);
    let x01 = lerp(corner(0, 0, 1), corner(1, 0, 1), u);
    let x11 = lerp(corner(0, 1, 1), corner(1, 1, 1), u);
    lerp(lerp(x00, x10, v), lerp(x01, x11, v), w).clamp(-1.0, 1.0)
}

/// A [`PerlinTexture`] ready to evaluate in one camera's frame: the bounding sphere that fixes
/// its coordinates and the lattice scale.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SolidNoise {
    centre: Vec3A,
    radius: f32,
    /// Lattice units per object unit.
    scale: f32,
    /// Unit stretch direction and `1 − 1/k` (0: isotropic).
    axis: Vec3A,
    squeeze: f32,
    contrast: f32,
    seed: u32,
}

impl SolidNoise {
    /// `texture` on the sphere `(centre, radius)` of the reference (the camera's bounds).
    pub(crate) fn new(texture: &PerlinTexture, centre: Vec3A, radius: f32) -> Self {
        let s = Vec3A::from(texture.stretch);
        let k = s.length();
        let (axis, squeeze) = if k > 1.0 {
            (s / k, 1.0 - 1.0 / k)
        } else {
            (Vec3A::ZERO, 0.0)
        };
        Self {
            centre,
            radius,
            scale: texture.frequency / (SLICE_MEAN_FREQUENCY * radius.max(f32::MIN_POSITIVE)),
            axis,
            squeeze,
            contrast: texture.contrast,
            seed: texture.seed,
        }
    }

    /// The albedo factor of a hit at `t` along the ray `origin + t·dir`: the noise where the ray
    /// enters the bounding sphere (the hit point itself if it does not, which a hit inside the
    /// sphere cannot do). The reference and every LOD are rendered with the same rays, so they
    /// get exactly the same texture in every pixel (see the module docs for why not at the hit
    /// point).
    pub(crate) fn factor_on_ray(&self, origin: Vec3A, dir: Vec3A, t: f32) -> f32 {
        let oc = origin - self.centre;
        let (a, b, c) = (
            dir.dot(dir),
            oc.dot(dir),
            oc.dot(oc) - self.radius * self.radius,
        );
        let disc = b * b - a * c;
        let t_in = if a > 0.0 && disc >= 0.0 {
            ((-b - disc.sqrt()) / a).min(t)
        } else {
            t
        };
        self.factor(origin + dir * t_in)
    }

    /// The albedo factor `1 + a · n` at object-space point `p`.
    pub(crate) fn factor(&self, p: Vec3A) -> f32 {
        let q = (p - self.centre) * self.scale;
        let q = q - self.squeeze * q.dot(self.axis) * self.axis;
        1.0 + self.contrast * noise(q, self.seed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_zero_on_the_lattice_bounded_and_seeded() {
        for (x, y, z) in [(0, 0, 0), (3, -2, 7), (-5, 1, 1)] {
            let p = Vec3A::new(x as f32, y as f32, z as f32);
            assert_eq!(
                noise(p, 1),
                0.0,
                "gradient noise vanishes at lattice points"
            );
        }
        let mut lo = f32::INFINITY;
        let mut hi = f32::NEG_INFINITY;
        let mut differs = 0;
        for i in 0..20_000 {
            let t = i as f32 * 0.0137;
            let p = Vec3A::new(t, (t * 1.7).sin() * 5.0, t * 0.31);
            let n = noise(p, 7);
            lo = lo.min(n);
            hi = hi.max(n);
            differs += usize::from((n - noise(p, 8)).abs() > 1e-3);
        }
        assert!(
            lo >= -1.0 && hi <= 1.0 && lo < -0.5 && hi > 0.5,
            "{lo} {hi}"
        );
        assert!(differs > 15_000, "another seed is another noise");
    }

    /// The energy-weighted mean frequency of a 128 × 128 plane slice (8 samples per lattice
    /// unit) by a direct DFT over the lower half-plane of frequencies.
    fn slice_mean_frequency(seed: u32) -> f64 {
        let n = 128usize;
        let step = 1.0 / 8.0;
        let v: Vec<f64> = (0..n * n)
            .map(|i| {
                let (x, y) = ((i % n) as f32 * step, (i / n) as f32 * step);
                f64::from(noise(Vec3A::new(x, y, 0.37), seed))
            })
            .collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        // Separable DFT: rows, then columns.
        let tw = |k: usize, x: usize| {
            let a = -2.0 * std::f64::consts::PI * (k * x) as f64 / n as f64;
            (a.cos(), a.sin())
        };
        let mut rows = vec![(0.0, 0.0); n * n];
        for y in 0..n {
            for k in 0..n {
                let (mut re, mut im) = (0.0, 0.0);
                for x in 0..n {
                    let (c, s) = tw(k, x);
                    re += (v[y * n + x] - mean) * c;
                    im += (v[y * n + x] - mean) * s;
                }
                rows[y * n + k] = (re, im);
            }
        }
        let (mut num, mut den) = (0.0, 0.0);
        for kx in 0..n {
            for ky in 0..n {
                let (mut re, mut im) = (0.0, 0.0);
                for y in 0..n {
                    let (c, s) = tw(ky, y);
                    let (a, b) = rows[y * n + kx];
                    re += a * c - b * s;
                    im += a * s + b * c;
                }
                let fx = if kx > n / 2 {
                    kx as f64 - n as f64
                } else {
                    kx as f64
                };
                let fy = if ky > n / 2 {
                    ky as f64 - n as f64
                } else {
                    ky as f64
                };
                // Cycles per lattice unit: k cycles over n samples of `step` units.
                let f = (fx * fx + fy * fy).sqrt() / (n as f64 * f64::from(step));
                let e = re * re + im * im;
                num += e * f;
                den += e;
            }
        }
        num / den
    }

    #[test]
    fn slice_mean_frequency_is_the_documented_constant() {
        let f = (slice_mean_frequency(1) + slice_mean_frequency(2)) / 2.0;
        // Two seeds of a 16 × 16-cell slice: the estimate varies by about 2 % between seeds.
        assert!(
            (f - f64::from(SLICE_MEAN_FREQUENCY)).abs() < 0.03,
            "measured {f:.3} cycles per lattice unit"
        );
    }

    #[test]
    fn the_stretch_elongates_along_its_direction() {
        let t = PerlinTexture {
            frequency: 4.0,
            contrast: 1.0,
            seed: 3,
            stretch: [0.0, 8.0, 0.0],
        };
        let s = SolidNoise::new(&t, Vec3A::ZERO, 1.0);
        // Along y the noise changes 8 times slower than along x.
        let along = |d: Vec3A| {
            (0..400)
                .map(|i| {
                    let p = Vec3A::new(0.3, 0.2, 0.1) + d * (i as f32 * 0.01);
                    (s.factor(p + d * 0.01) - s.factor(p)).abs()
                })
                .sum::<f32>()
        };
        let (x, y) = (along(Vec3A::X), along(Vec3A::Y));
        assert!(x > 4.0 * y, "x {x} y {y}");
        assert_eq!(
            SolidNoise::new(&PerlinTexture { contrast: 0.0, ..t }, Vec3A::ZERO, 1.0)
                .factor(Vec3A::new(0.3, 0.4, 0.5)),
            1.0
        );
    }
}

#[cfg(test)]
mod bake_tests {
    use super::*;
    use crate::bake::{bake_chain, Chain, NoProgress, Preset};

    fn bake(texture: Option<PerlinTexture>) -> Vec<u8> {
        let lods = crate::procedural::cylinder_chain(&[64, 12]);
        let chain = Chain {
            names: vec!["a".into(), "b".into()],
            lods,
            reference: None,
            warnings: Vec::new(),
            notes: Vec::new(),
        };
        let s = crate::bake::BakeSettings {
            viewport_height: 96,
            camera_distances: vec![3.0, 8.0],
            views: vec![0, 9, 17],
            edge_samples: 16,
            texture,
            ..Preset::Preview.settings()
        };
        bake_chain("t", &chain, &s, [0; 32], 0, &NoProgress)
            .unwrap()
            .bytes
    }

    #[test]
    fn no_texture_or_zero_contrast_gives_the_untextured_values_bit_for_bit() {
        let plain = bake(None);
        let t = PerlinTexture {
            frequency: 5.0,
            contrast: 0.0,
            seed: 1,
            stretch: [0.0; 3],
        };
        let zero = bake(Some(t));
        // Only the header's texture fields (120 … 147) and the checksum differ.
        let n = plain.len();
        assert_eq!(n, zero.len());
        let differs: Vec<usize> = (0..n - 8).filter(|&i| plain[i] != zero[i]).collect();
        assert!(
            differs.iter().all(|i| (120..148).contains(i)),
            "{differs:?}"
        );
        // A real texture changes the values.
        let textured = bake(Some(PerlinTexture { contrast: 0.5, ..t }));
        assert_ne!(&plain[192..n - 8], &textured[192..n - 8]);
    }
}

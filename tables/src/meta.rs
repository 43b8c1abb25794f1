//! The table's metadata (SPEC §3: "the header records everything needed to use and explain the
//! table") and the vocabulary enums that the bake, the CLI and the reader share.

use crate::views::VIEW_COUNT;

/// Why a name is not one of a vocabulary enum's names: what was parsed and the accepted names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnknownName {
    /// What was being parsed (`"shading model"`, `"aggregator"`, `"view aggregation"`).
    pub kind: &'static str,
    /// The accepted names.
    pub expected: &'static [&'static str],
}

impl core::fmt::Display for UnknownName {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "unknown {} (expected ", self.kind)?;
        for (i, name) in self.expected.iter().enumerate() {
            write!(f, "{}{name}", if i == 0 { "" } else { ", " })?;
        }
        f.write_str(")")
    }
}

impl core::error::Error for UnknownName {}

/// One vocabulary enum: its stored byte, its lowercase name (configurations, command lines,
/// `inspect`; `Display`, `FromStr` and, with the `serde` feature, serde) and its default.
macro_rules! vocabulary {
    ($(#[$doc:meta])* $name:ident, $kind:literal,
     $($(#[$vdoc:meta])* $variant:ident = $byte:literal, $word:literal;)+) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
        pub enum $name {
            $($(#[$vdoc])* $variant = $byte,)+
        }

        impl $name {
            /// Every value, in stored-byte order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];
            /// Every name, in stored-byte order.
            pub const NAMES: &'static [&'static str] = &[$($word),+];
            /// Decodes the stored byte; `None` for an unknown value.
            pub fn from_u8(v: u8) -> Option<Self> {
                match v { $($byte => Some(Self::$variant),)+ _ => None }
            }
            /// The stored byte.
            pub fn to_u8(self) -> u8 {
                self as u8
            }
            /// The lowercase name.
            pub fn as_str(self) -> &'static str {
                match self { $(Self::$variant => $word,)+ }
            }
        }

        impl core::fmt::Display for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl core::str::FromStr for $name {
            type Err = UnknownName;
            fn from_str(s: &str) -> Result<Self, UnknownName> {
                match s {
                    $($word => Ok(Self::$variant),)+
                    _ => Err(UnknownName { kind: $kind, expected: Self::NAMES }),
                }
            }
        }

        #[cfg(feature = "serde")]
        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.as_str())
            }
        }

        #[cfg(feature = "serde")]
        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                struct Visitor;
                impl serde::de::Visitor<'_> for Visitor {
                    type Value = $name;
                    fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                        write!(f, "a {}: one of {:?}", $kind, $name::NAMES)
                    }
                    fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<$name, E> {
                        v.parse().map_err(|_| E::unknown_variant(v, $name::NAMES))
                    }
                }
                d.deserialize_str(Visitor)
            }
        }
    };
}

vocabulary! {
    /// Shading model of the bake (SPEC §1), stored as flat 0, gouraud 1, phong 2.
    Shading, "shading model",
    /// Geometric face normal.
    Flat = 0, "flat";
    /// Lambert at the vertices, interpolated barycentrically.
    Gouraud = 1, "gouraud";
    /// Interpolated, renormalised vertex normals, Lambert per sample (SPEC default).
    #[default]
    Phong = 2, "phong";
}

vocabulary! {
    /// Per-view aggregator of the visibility map (SPEC §2.9), stored as detect 0, mean 1, max 2, psum 3.
    Aggregator, "aggregator",
    /// Gaussian log-space pooling (σ = 0.3°), then the maximum (SPEC default).
    #[default]
    Detect = 0, "detect";
    /// Mean of P over the footprint (the paper's per-image average).
    Mean = 1, "mean";
    /// Unpooled maximum of P.
    Max = 2, "max";
    /// Probability summation `1 − Π(1 − P)` over the footprint.
    Psum = 3, "psum";
}

vocabulary! {
    /// How the 24 per-view values make the view aggregate (SPEC §2.10), stored as mean 0, max 1.
    ViewAggregation, "view aggregation",
    /// Mean over the 24 views: the average probability of visibility (SPEC default).
    #[default]
    Mean = 0, "mean";
    /// Maximum over the 24 views.
    Max = 1, "max";
}

/// The directional light of the bake (SPEC §1), stored as a kind byte (headlight 0, camera space 1,
/// object space 2) and three f32 components, all `+0.0` for the headlight. Directions point *towards*
/// the light, as configured (not normalised); camera space is x = right, y = up, z = towards the viewer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightDirection {
    /// Shines along the view direction (SPEC default; the paper's "perpendicular to the surface").
    Headlight,
    /// A fixed direction in camera space.
    Camera([f32; 3]),
    /// A fixed direction in object space.
    Object([f32; 3]),
}

impl LightDirection {
    /// The stored kind byte and direction.
    pub fn to_raw(self) -> (u8, [f32; 3]) {
        match self {
            Self::Headlight => (0, [0.0; 3]),
            Self::Camera(v) => (1, v),
            Self::Object(v) => (2, v),
        }
    }
    /// Decodes the stored kind and direction; `None` for an unknown kind or a headlight whose direction
    /// is not all `+0.0` (one encoding per headlight). [`Metadata::invalid_field`] checks the others.
    pub fn from_raw(kind: u8, direction: [f32; 3]) -> Option<Self> {
        match kind {
            0 if direction.iter().all(|c| c.to_bits() == 0) => Some(Self::Headlight),
            1 => Some(Self::Camera(direction)),
            2 => Some(Self::Object(direction)),
            _ => None,
        }
    }
}

/// Refinement rule byte: no edge refinement (`edge_samples` is then 0).
pub const REFINEMENT_NONE: u8 = 0;
/// Refinement rule byte: facetlod's progressive form of SPEC §1's edge rule: edge pixels where the
/// base samples of any model disagree on hit/miss or span more than `edge_span`, and their 8
/// neighbours, get `edge_samples / 8` points of a per-pixel shifted Sobol' (0, 2)-sequence for
/// every model; a (reference, LOD) pair whose per-sample differences still disagree on hit/miss
/// or span more than `edge_difference` gets all `edge_samples` (see the bake's `render::refine`).
pub const REFINEMENT_SPEC: u8 = 1;
/// Refinement rule byte: [`REFINEMENT_SPEC`] with a stopping rule: a (reference, LOD) pair that
/// goes on past the first stage doubles its points per pixel only while the standard error of
/// its mean difference, estimated from 8 blocks of its points, exceeds `edge_tolerance` (scaled
/// by `(r_px / 180)²` for objects of projected radius `r_px` < 180 px), up to `edge_samples`
/// (see the bake's `render::refine`). The default since 2026-12-17.
pub const REFINEMENT_CONVERGED: u8 = 2;
/// Refinement rule byte: [`REFINEMENT_CONVERGED`]'s edge pixels, each resolved exactly where
/// its candidate triangles are few enough: the visible parts of the triangles clipped to the
/// pixel square give the exact coverage, and each part's shading is integrated with a
/// degree-2 quadrature rule (SPEC §1's analytic form); the other pixels, and the (reference,
/// LOD) pairs of a pixel that one of them cannot resolve, are sampled as with
/// [`REFINEMENT_CONVERGED`] (see the bake's `render::refine::exact`).
pub const REFINEMENT_EXACT: u8 = 3;

/// View mask with all 24 views (bits 0..24, SPEC §1).
pub const ALL_VIEWS: u32 = (1 << VIEW_COUNT) - 1;

/// A solid Perlin noise texture on every model of a bake (Qu & Meyer §4's masking example;
/// Perlin 1985, "An Image Synthesizer"): the albedo is multiplied by `1 + contrast · n(p)`, with
/// `n` band-limited gradient noise in [−1, 1] evaluated at the hit point in the reference's
/// bounding-sphere frame, so the reference and every LOD carry the same texture.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct PerlinTexture {
    /// Dominant frequency in cycles per bounding radius, finite > 0.
    pub frequency: f32,
    /// Contrast `a` in [0, 1].
    pub contrast: f32,
    /// Seed of the gradient lattice.
    #[cfg_attr(feature = "serde", serde(default))]
    pub seed: u32,
    /// Anisotropy: a direction (object space) whose length `k > 1` elongates the noise `k` times
    /// along it (its frequency along the direction divided by `k`); length ≤ 1 (the default, all
    /// zero) keeps the noise isotropic. Finite.
    #[cfg_attr(feature = "serde", serde(default))]
    pub stretch: [f32; 3],
}

impl PerlinTexture {
    /// Whether every field is in its documented range.
    pub fn is_valid(&self) -> bool {
        self.frequency.is_finite()
            && self.frequency > 0.0
            && (0.0..=1.0).contains(&self.contrast)
            && self.stretch.iter().all(|c| c.is_finite())
    }
}

/// Settings of the bake that produced a table, stored in its header. [`Metadata::default`] gives the
/// SPEC defaults (with an all-zero content hash).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metadata {
    /// Reference vertical field of view `fov_y` in degrees, in (0, 180) (SPEC §1, default 60).
    pub fov_y_deg: f32,
    /// Reference viewport height `H` in pixels, ≥ 1 (SPEC §1, default 1080).
    pub viewport_height_px: u32,
    /// Display pixel pitch `p` in metres, > 0 (SPEC §2.5, default 0.000277).
    pub pixel_pitch_m: f32,
    /// Shading model (SPEC §1, default phong).
    pub shading: Shading,
    /// Psychometric α, > 0 (paper eq. 3, SPEC §2.8, default 1).
    pub alpha: f32,
    /// Psychometric β, > 0 (paper eq. 3, SPEC §2.8, default 3.5).
    pub beta: f32,
    /// Per-view aggregator (SPEC §2.9, default detect).
    pub aggregator: Aggregator,
    /// Aggregation over views (SPEC §2.10, default mean).
    pub view_aggregation: ViewAggregation,
    /// Base samples per pixel axis `s`, ≥ 1 (SPEC §1, default 2: 2 × 2 per pixel).
    pub samples_per_axis: u32,
    /// Whether texture masking was on (SPEC §2.7, default off).
    pub masking: bool,
    /// With `masking`: masking within the channels of a log-Gabor bank, summed over them (the
    /// metric's opt-in `channels` stage; default off: SPEC §2.7's single channel). Stored as
    /// `masking` = 2.
    pub masking_channels: bool,
    /// Samples `S_edge` of each refined edge pixel, 0 = no refinement (SPEC §1 suggests 256, the
    /// default here; the bake defaults to 512, see `docs/rendering.md`).
    pub edge_samples: u32,
    /// [`REFINEMENT_NONE`] exactly when `edge_samples` is 0, else [`REFINEMENT_SPEC`],
    /// [`REFINEMENT_CONVERGED`] or [`REFINEMENT_EXACT`].
    pub refinement_rule: u8,
    /// The stopping rule's tolerance (units of `v`): 0 with [`REFINEMENT_NONE`] and
    /// [`REFINEMENT_SPEC`], finite > 0 with [`REFINEMENT_CONVERGED`] (the bake's default 0.008),
    /// finite ≥ 0 with [`REFINEMENT_EXACT`] (its sampled pixels' rule).
    pub edge_tolerance: f32,
    /// The light direction setting (SPEC §1, default headlight); camera and object space directions
    /// finite and not all zero.
    pub light: LightDirection,
    /// Ambient term `k_a`, finite ≥ 0 (SPEC §1, default 0).
    pub ambient: f32,
    /// Background value `v_bg` of misses, finite ≥ 0 (SPEC §1, default 0.18).
    pub background: f32,
    /// Retinal eccentricity in degrees, finite ≥ 0 (SPEC §2.6, default 0: foveal).
    pub eccentricity_deg: f32,
    /// σ of the detect aggregator's pooling in degrees, finite > 0 (SPEC §2.9, default 0.3; recorded
    /// whatever the aggregator).
    pub pooling_sigma_deg: f32,
    /// Exponent of the masking model, finite ≥ 0 (SPEC §2.7, default 0.7; recorded with masking off).
    pub masking_exponent: f32,
    /// Bit `v` set when view `v` of [`VIEW_DIRECTIONS`](crate::VIEW_DIRECTIONS) was rendered and
    /// aggregated: not zero, bits 0..24 only, [`ALL_VIEWS`] (the default) with per-view values.
    pub view_mask: u32,
    /// Edge rule: base samples spanning more than this make an edge pixel, finite ≥ 0 (SPEC §1, 0.05).
    pub edge_span: f32,
    /// Edge rule: a (reference, LOD) pair whose per-sample differences in an edge pixel span more than
    /// this gets all `edge_samples` there, finite ≥ 0 (SPEC §1, default 0.025).
    pub edge_difference: f32,
    /// The solid texture of every model (None, the default: SPEC §1's materials only). Stored in
    /// bytes that are zero without one, so untextured tables are unchanged.
    pub texture: Option<PerlinTexture>,
    /// Content hash of the inputs and settings, filled by the bake; stored opaque.
    pub content_hash: [u8; 32],
}

impl Default for Metadata {
    /// The SPEC defaults, with an all-zero content hash.
    fn default() -> Self {
        Self {
            fov_y_deg: 60.0,
            viewport_height_px: 1080,
            pixel_pitch_m: 0.000_277,
            shading: Shading::Phong,
            alpha: 1.0,
            beta: 3.5,
            aggregator: Aggregator::Detect,
            view_aggregation: ViewAggregation::Mean,
            samples_per_axis: 2,
            masking: false,
            masking_channels: false,
            edge_samples: 256,
            refinement_rule: REFINEMENT_SPEC,
            edge_tolerance: 0.0,
            light: LightDirection::Headlight,
            ambient: 0.0,
            background: 0.18,
            eccentricity_deg: 0.0,
            pooling_sigma_deg: 0.3,
            masking_exponent: 0.7,
            view_mask: ALL_VIEWS,
            edge_span: 0.05,
            edge_difference: 0.025,
            texture: None,
            content_hash: [0; 32],
        }
    }
}

impl Metadata {
    /// The name of the first field out of its documented range, or `None` when all are valid.
    pub fn invalid_field(&self) -> Option<&'static str> {
        let positive = |x: f32| x.is_finite() && x > 0.0;
        let non_negative = |x: f32| x.is_finite() && x >= 0.0;
        let (_, light) = self.light.to_raw();
        let light_ok = self.light == LightDirection::Headlight
            || (light.iter().all(|c| c.is_finite()) && light.iter().any(|&c| c != 0.0));
        let rule = (self.refinement_rule, self.edge_samples);
        [
            (
                positive(self.fov_y_deg) && self.fov_y_deg < 180.0,
                "fov_y_deg",
            ),
            (self.viewport_height_px > 0, "viewport_height_px"),
            (positive(self.pixel_pitch_m), "pixel_pitch_m"),
            (positive(self.alpha), "alpha"),
            (positive(self.beta), "beta"),
            (self.samples_per_axis > 0, "samples_per_axis"),
            (
                match rule {
                    (REFINEMENT_NONE, 0) | (REFINEMENT_SPEC, 1..) => self.edge_tolerance == 0.0,
                    (REFINEMENT_CONVERGED, 1..) => positive(self.edge_tolerance),
                    (REFINEMENT_EXACT, 1..) => non_negative(self.edge_tolerance),
                    _ => false,
                },
                "refinement_rule",
            ),
            (light_ok, "light_direction"),
            (non_negative(self.ambient), "ambient"),
            (non_negative(self.background), "background"),
            (non_negative(self.eccentricity_deg), "eccentricity_deg"),
            (positive(self.pooling_sigma_deg), "pooling_sigma_deg"),
            (non_negative(self.masking_exponent), "masking_exponent"),
            (
                self.view_mask != 0 && self.view_mask & !ALL_VIEWS == 0,
                "view_mask",
            ),
            (non_negative(self.edge_span), "edge_span"),
            (non_negative(self.edge_difference), "edge_difference"),
            (self.texture.is_none_or(|t| t.is_valid()), "texture"),
            (self.masking || !self.masking_channels, "masking_channels"),
        ]
        .into_iter()
        .find_map(|(ok, name)| (!ok).then_some(name))
    }

    /// [`invalid_field`](Self::invalid_field), and `"view_mask"` for per-view values without all 24
    /// views (per-view values exist only when every view was rendered).
    pub(crate) fn invalid_for(&self, per_view: bool) -> Option<&'static str> {
        let partial = per_view && self.view_mask != ALL_VIEWS;
        self.invalid_field().or(partial.then_some("view_mask"))
    }

    /// Number of views rendered (set bits of [`view_mask`](Self::view_mask)).
    pub fn rendered_view_count(&self) -> u32 {
        (self.view_mask & ALL_VIEWS).count_ones()
    }

    /// Whether view `v` (0..24) was rendered.
    pub fn renders_view(&self, v: usize) -> bool {
        v < VIEW_COUNT && self.view_mask & (1 << v) != 0
    }
}

#[cfg(test)]
mod tests {
    use super::{Aggregator, Shading, UnknownName, ViewAggregation};

    #[test]
    fn every_name_and_byte_round_trips() {
        for &s in Shading::ALL {
            assert_eq!(s.as_str().parse::<Shading>(), Ok(s));
            assert_eq!(Shading::from_u8(s.to_u8()), Some(s));
        }
        for &a in Aggregator::ALL {
            assert_eq!(a.as_str().parse::<Aggregator>(), Ok(a));
            assert_eq!(Aggregator::from_u8(a.to_u8()), Some(a));
        }
        for &v in ViewAggregation::ALL {
            assert_eq!(v.as_str().parse::<ViewAggregation>(), Ok(v));
            assert_eq!(ViewAggregation::from_u8(v.to_u8()), Some(v));
        }
        // The stored bytes and names of docs/table-format.md.
        assert_eq!(Shading::NAMES, ["flat", "gouraud", "phong"]);
        assert_eq!(Aggregator::NAMES, ["detect", "mean", "max", "psum"]);
        assert_eq!(ViewAggregation::NAMES, ["mean", "max"]);
        assert_eq!(Shading::Phong.to_u8(), 2);
        assert_eq!(Aggregator::Psum.to_u8(), 3);
        assert_eq!(
            (
                Shading::default(),
                Aggregator::default(),
                ViewAggregation::default()
            ),
            (Shading::Phong, Aggregator::Detect, ViewAggregation::Mean)
        );
    }

    #[test]
    fn unknown_names_are_refused_with_the_accepted_ones() {
        let e = "Phong".parse::<Shading>();
        assert_eq!(
            e,
            Err(UnknownName {
                kind: "shading model",
                expected: Shading::NAMES
            })
        );
        let mut text = [0u8; 96];
        let mut w = Writer(&mut text, 0);
        if let Err(e) = e {
            let _ = core::fmt::write(&mut w, format_args!("{e}"));
        }
        let n = w.1;
        assert_eq!(
            text.get(..n).map(core::str::from_utf8),
            Some(Ok("unknown shading model (expected flat, gouraud, phong)"))
        );
        assert!(Shading::from_u8(3).is_none() && Aggregator::from_u8(4).is_none());
    }

    /// A fixed-buffer `fmt::Write` (the crate is `no_std`).
    struct Writer<'a>(&'a mut [u8], usize);

    impl core::fmt::Write for Writer<'_> {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            let end = self.1 + s.len();
            let dst = self.0.get_mut(self.1..end).ok_or(core::fmt::Error)?;
            dst.copy_from_slice(s.as_bytes());
            self.1 = end;
            Ok(())
        }
    }
}

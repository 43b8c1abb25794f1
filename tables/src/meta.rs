//! The table's metadata (SPEC §3: "the header records everything needed to use and explain the table").

/// Why a name did not parse as one of the vocabulary's values ([`Shading`], [`Aggregator`],
/// [`ViewAggregation`]): which kind of value was expected and the accepted names.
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
            let sep = if i == 0 { "" } else { ", " };
            write!(f, "{sep}{name}")?;
        }
        f.write_str(")")
    }
}

#[cfg(feature = "std")]
impl std::error::Error for UnknownName {}

/// One enum of the table's vocabulary: its stored byte, its lowercase name (configuration files,
/// command lines, `inspect`, serde with the `serde` feature) and its default.
macro_rules! vocabulary {
    (
        $(#[$doc:meta])* $name:ident, $kind:literal, default $default:ident,
        $( $(#[$vdoc:meta])* $variant:ident = $byte:literal, $word:literal; )+
    ) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum $name {
            $( $(#[$vdoc])* $variant = $byte, )+
        }

        impl $name {
            /// Every value, in stored-byte order.
            pub const ALL: &'static [$name] = &[$( $name::$variant ),+];
            /// Every name, in stored-byte order.
            pub const NAMES: &'static [&'static str] = &[$( $word ),+];

            /// Decodes the stored byte; `None` for an unknown value.
            pub fn from_u8(v: u8) -> Option<Self> {
                match v {
                    $( $byte => Some(Self::$variant), )+
                    _ => None,
                }
            }

            /// The stored byte.
            pub fn to_u8(self) -> u8 {
                self as u8
            }

            /// The lowercase name used in configurations, command lines and `inspect`.
            pub fn as_str(self) -> &'static str {
                match self {
                    $( Self::$variant => $word, )+
                }
            }
        }

        impl Default for $name {
            fn default() -> Self {
                Self::$default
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
                    $( $word => Ok(Self::$variant), )+
                    _ => Err(UnknownName {
                        kind: $kind,
                        expected: Self::NAMES,
                    }),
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
    /// Shading model of the bake (SPEC §1). Stored as a u8: flat 0, gouraud 1, phong 2.
    Shading, "shading model", default Phong,
    /// Geometric face normal.
    Flat = 0, "flat";
    /// Lambert at the vertices, interpolated barycentrically.
    Gouraud = 1, "gouraud";
    /// Interpolated, renormalised vertex normals, Lambert per sample (SPEC default).
    Phong = 2, "phong";
}

vocabulary! {
    /// Per-view aggregator of the visibility map (SPEC §2.9). Stored as a u8: detect 0, mean 1,
    /// max 2, psum 3.
    Aggregator, "aggregator", default Detect,
    /// Gaussian log-space pooling (σ = 0.3°), then the maximum (SPEC default).
    Detect = 0, "detect";
    /// Mean of P over the footprint (the paper's per-image average).
    Mean = 1, "mean";
    /// Unpooled maximum of P.
    Max = 2, "max";
    /// Probability summation `1 − Π(1 − P)` over the footprint.
    Psum = 3, "psum";
}

vocabulary! {
    /// How the 24 per-view values make the view aggregate (SPEC §2.10). Stored as a u8: mean 0,
    /// max 1.
    ViewAggregation, "view aggregation", default Mean,
    /// Mean over the 24 views: the average probability of visibility (SPEC default).
    Mean = 0, "mean";
    /// Maximum over the 24 views.
    Max = 1, "max";
}

/// The directional light of the bake (SPEC §1). Stored as a u8 kind (headlight 0, camera space 1,
/// object space 2) and three f32 components, all zero for the headlight.
///
/// Directions point *towards* the light and are stored as given (not normalised); they must be
/// finite and not all zero. Camera space is x = right, y = up, z = towards the viewer.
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
    /// The stored kind byte: headlight 0, camera space 1, object space 2.
    pub fn kind(&self) -> u8 {
        match self {
            Self::Headlight => 0,
            Self::Camera(_) => 1,
            Self::Object(_) => 2,
        }
    }
    /// The stored direction: all zero for the headlight.
    pub fn direction(&self) -> [f32; 3] {
        match *self {
            Self::Headlight => [0.0; 3],
            Self::Camera(v) | Self::Object(v) => v,
        }
    }
    /// Decodes the stored kind byte and direction; `None` for an unknown kind or a headlight whose
    /// stored direction is not all `+0.0` (so that a headlight has exactly one encoding). Whether a
    /// camera- or object-space direction is usable is checked by [`Metadata::invalid_field`].
    pub fn from_raw(kind: u8, direction: [f32; 3]) -> Option<Self> {
        match kind {
            0 if direction.iter().all(|c| c.to_bits() == 0) => Some(Self::Headlight),
            1 => Some(Self::Camera(direction)),
            2 => Some(Self::Object(direction)),
            _ => None,
        }
    }
    /// Whether the direction is usable: always for the headlight (which has none), finite and not
    /// all zero for a camera- or object-space direction.
    pub fn is_valid(&self) -> bool {
        match self {
            Self::Headlight => true,
            Self::Camera(v) | Self::Object(v) => {
                v.iter().all(|c| c.is_finite()) && v.iter().any(|&c| c != 0.0)
            }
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

/// View mask with all 24 views (bits 0..24).
pub const ALL_VIEWS: u32 = (1 << crate::views::VIEW_COUNT) - 1;

/// Settings of the bake that produced a table, stored in its header.
///
/// [`Metadata::default`] gives the SPEC defaults (with an all-zero content hash).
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
    /// Samples of each refined edge pixel `S_edge` (SPEC §1 suggests 256, the `Default` here; the
    /// bake defaults to 512, see `docs/rendering.md`); 0 = no refinement.
    pub edge_samples: u32,
    /// The refinement rule: [`REFINEMENT_NONE`] (0) exactly when `edge_samples` is 0, else
    /// [`REFINEMENT_SPEC`] (1, the default).
    pub refinement_rule: u8,
    /// The light direction setting (SPEC §1, default headlight).
    pub light: LightDirection,
    /// Ambient term `k_a`, finite ≥ 0 (SPEC §1, default 0).
    pub ambient: f32,
    /// Background value `v_bg` of misses, finite ≥ 0 (SPEC §1, default 0.18).
    pub background: f32,
    /// Retinal eccentricity in degrees, finite ≥ 0 (SPEC §2.6, default 0: foveal).
    pub eccentricity_deg: f32,
    /// σ of the detect aggregator's log-space Gaussian pooling in degrees, finite > 0 (SPEC §2.9,
    /// default 0.3; recorded whatever the aggregator).
    pub pooling_sigma_deg: f32,
    /// Exponent of the texture-masking model, finite ≥ 0 (SPEC §2.7, default 0.7; recorded even
    /// with masking off).
    pub masking_exponent: f32,
    /// The views rendered: bit `v` set when view `v` of [`VIEW_DIRECTIONS`](crate::VIEW_DIRECTIONS)
    /// was rendered (and averaged or maxed into the aggregate). Not zero, only bits 0..24; all 24
    /// ([`ALL_VIEWS`], the default) when the table keeps per-view values.
    pub view_mask: u32,
    /// Edge rule threshold: base sample values spanning more than this make an edge pixel, finite ≥ 0
    /// (SPEC §1, default 0.05).
    pub edge_span: f32,
    /// Edge rule threshold: a (reference, LOD) pair whose per-sample differences inside an edge
    /// pixel span more than this gets all `edge_samples` there, finite ≥ 0 (default 0.025, SPEC §1's
    /// difference threshold).
    pub edge_difference: f32,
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
            edge_samples: 256,
            refinement_rule: REFINEMENT_SPEC,
            light: LightDirection::Headlight,
            ambient: 0.0,
            background: 0.18,
            eccentricity_deg: 0.0,
            pooling_sigma_deg: 0.3,
            masking_exponent: 0.7,
            view_mask: ALL_VIEWS,
            edge_span: 0.05,
            edge_difference: 0.025,
            content_hash: [0; 32],
        }
    }
}

impl Metadata {
    /// The name of the first field out of its documented range, or `None` when all are valid.
    pub fn invalid_field(&self) -> Option<&'static str> {
        let positive = |x: f32| x.is_finite() && x > 0.0;
        let non_negative = |x: f32| x.is_finite() && x >= 0.0;
        if !(positive(self.fov_y_deg) && self.fov_y_deg < 180.0) {
            Some("fov_y_deg")
        } else if self.viewport_height_px == 0 {
            Some("viewport_height_px")
        } else if !positive(self.pixel_pitch_m) {
            Some("pixel_pitch_m")
        } else if !positive(self.alpha) {
            Some("alpha")
        } else if !positive(self.beta) {
            Some("beta")
        } else if self.samples_per_axis == 0 {
            Some("samples_per_axis")
        } else if !matches!(
            (self.refinement_rule, self.edge_samples),
            (REFINEMENT_NONE, 0) | (REFINEMENT_SPEC, 1..)
        ) {
            Some("refinement_rule")
        } else if !self.light.is_valid() {
            Some("light_direction")
        } else if !non_negative(self.ambient) {
            Some("ambient")
        } else if !non_negative(self.background) {
            Some("background")
        } else if !non_negative(self.eccentricity_deg) {
            Some("eccentricity_deg")
        } else if !positive(self.pooling_sigma_deg) {
            Some("pooling_sigma_deg")
        } else if !non_negative(self.masking_exponent) {
            Some("masking_exponent")
        } else if self.view_mask == 0 || self.view_mask & !ALL_VIEWS != 0 {
            Some("view_mask")
        } else if !non_negative(self.edge_span) {
            Some("edge_span")
        } else if !non_negative(self.edge_difference) {
            Some("edge_difference")
        } else {
            None
        }
    }

    /// Number of views rendered (set bits of [`view_mask`](Self::view_mask)).
    pub fn rendered_view_count(&self) -> u32 {
        (self.view_mask & ALL_VIEWS).count_ones()
    }

    /// Whether view `v` (0..24) was rendered.
    pub fn renders_view(&self, v: usize) -> bool {
        v < crate::views::VIEW_COUNT && self.view_mask & (1 << v) != 0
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

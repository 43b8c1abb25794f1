//! The table's metadata (SPEC §3: "the header records everything needed to use and explain the table").

/// Shading model of the bake (SPEC §1). Stored as a u8: flat 0, gouraud 1, phong 2.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Shading {
    /// Geometric face normal.
    Flat = 0,
    /// Lambert at the vertices, interpolated barycentrically.
    Gouraud = 1,
    /// Interpolated, renormalised vertex normals, Lambert per sample (SPEC default).
    Phong = 2,
}

impl Shading {
    /// Decodes the stored byte; `None` for an unknown value.
    pub fn from_u8(v: u8) -> Option<Self> {
        match v {
            0 => Some(Self::Flat),
            1 => Some(Self::Gouraud),
            2 => Some(Self::Phong),
            _ => None,
        }
    }
}

/// Per-view aggregator of the visibility map (SPEC §2.9). Stored as a u8: detect 0, mean 1, max 2, psum 3.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Aggregator {
    /// Gaussian log-space pooling (σ = 0.3°), then the maximum (SPEC default).
    Detect = 0,
    /// Mean of P over the footprint (the paper's per-image average).
    Mean = 1,
    /// Unpooled maximum of P.
    Max = 2,
    /// Probability summation `1 − Π(1 − P)` over the footprint.
    Psum = 3,
}

impl Aggregator {
    /// Decodes the stored byte; `None` for an unknown value.
    pub fn from_u8(v: u8) -> Option<Self> {
        match v {
            0 => Some(Self::Detect),
            1 => Some(Self::Mean),
            2 => Some(Self::Max),
            3 => Some(Self::Psum),
            _ => None,
        }
    }
}

/// How the 24 per-view values make the view aggregate (SPEC §2.10). Stored as a u8: mean 0, max 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ViewAggregation {
    /// Mean over the 24 views: the average probability of visibility (SPEC default).
    Mean = 0,
    /// Maximum over the 24 views.
    Max = 1,
}

impl ViewAggregation {
    /// Decodes the stored byte; `None` for an unknown value.
    pub fn from_u8(v: u8) -> Option<Self> {
        match v {
            0 => Some(Self::Mean),
            1 => Some(Self::Max),
            _ => None,
        }
    }
}

/// Settings of the bake that produced a table, stored in its header.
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
    /// Samples per pixel axis `s`, ≥ 1 (SPEC §1, default 2).
    pub samples_per_axis: u32,
    /// Whether texture masking was on (SPEC §2.7, default off).
    pub masking: bool,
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
            content_hash: [0; 32],
        }
    }
}

impl Metadata {
    /// The name of the first field out of its documented range, or `None` when all are valid.
    pub fn invalid_field(&self) -> Option<&'static str> {
        let positive = |x: f32| x.is_finite() && x > 0.0;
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
        } else {
            None
        }
    }
}

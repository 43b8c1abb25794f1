//! The table writer (feature `std`): validates a [`TableInput`] and lays out the bytes.

use core::fmt;
use std::vec::Vec;

use zerocopy::little_endian::{F32, U16, U32};
use zerocopy::IntoBytes;

use crate::layout::{
    checksum, sections, RawHeader, FLAG_PER_VIEW, FORMAT_VERSION, HEADER_SIZE, MAGIC,
};
use crate::meta::{Metadata, ALL_VIEWS};
use crate::views::VIEW_COUNT;

/// Which axis an error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AxisName {
    /// Light level L, cd/m².
    Light,
    /// Observer distance d, metres.
    Observer,
    /// Camera distance D, bounding radii.
    Camera,
}

impl fmt::Display for AxisName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Light => "light (L, cd/m²)",
            Self::Observer => "observer distance (d, m)",
            Self::Camera => "camera distance (D, bounding radii)",
        })
    }
}

/// Why [`write_table`] refused its input.
#[derive(Clone, Debug, PartialEq)]
pub enum WriteError {
    /// An axis has no points or more than [`MAX_AXIS_LEN`](crate::MAX_AXIS_LEN).
    AxisLength {
        /// The axis.
        axis: AxisName,
        /// Its number of points.
        len: usize,
    },
    /// An axis value (after conversion to f32) is NaN or infinite.
    NonFiniteAxis {
        /// The axis.
        axis: AxisName,
        /// Index of the value.
        index: usize,
    },
    /// An axis value is outside its domain: L ≤ 0, d ≤ 0 or D ≤ 1.
    AxisOutOfDomain {
        /// The axis.
        axis: AxisName,
        /// Index of the value.
        index: usize,
    },
    /// An axis value (after conversion to f32) is not greater than the one before it.
    NonIncreasingAxis {
        /// The axis.
        axis: AxisName,
        /// Index of the value that is not greater than its predecessor.
        index: usize,
    },
    /// No LODs, or more than [`MAX_LODS`](crate::MAX_LODS).
    LodCount(usize),
    /// The probabilities (or per-view probabilities) do not have the length the axes and LODs imply.
    ProbabilityCount {
        /// `false`: the view aggregate; `true`: the per-view array.
        per_view: bool,
        /// Expected number of values.
        expected: usize,
        /// Number given.
        found: usize,
    },
    /// A probability is NaN or outside [0, 1].
    ProbabilityOutOfRange {
        /// `None`: the view aggregate; `Some(v)`: view `v`.
        view: Option<usize>,
        /// Index within that array (same order as the table).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A metadata field is out of range (its name, as [`Metadata::invalid_field`] gives it;
    /// `"view_mask"` also when per-view values are given without all 24 views in the mask).
    InvalidMetadata(&'static str),
    /// The table would not fit in the format's u32 file size.
    TooLarge,
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::AxisLength { axis, len } => {
                write!(
                    f,
                    "{axis} axis has {len} points (need 1 to {})",
                    crate::MAX_AXIS_LEN
                )
            }
            Self::NonFiniteAxis { axis, index } => {
                write!(f, "{axis} axis value {index} is not finite")
            }
            Self::AxisOutOfDomain { axis, index } => write!(
                f,
                "{axis} axis value {index} is out of its domain (L > 0, d > 0, D > 1)"
            ),
            Self::NonIncreasingAxis { axis, index } => {
                write!(
                    f,
                    "{axis} axis value {index} is not greater than the value before it"
                )
            }
            Self::LodCount(n) => write!(f, "{n} LODs (need 1 to {})", crate::MAX_LODS),
            Self::ProbabilityCount {
                per_view,
                expected,
                found,
            } => write!(
                f,
                "{} has {found} values, expected {expected}",
                if *per_view {
                    "per-view probabilities"
                } else {
                    "probabilities"
                }
            ),
            Self::ProbabilityOutOfRange { view, index, value } => match view {
                None => write!(f, "probability {index} = {value} is not in [0, 1]"),
                Some(v) => write!(f, "view {v} probability {index} = {value} is not in [0, 1]"),
            },
            Self::InvalidMetadata(field) => write!(f, "metadata field {field} is out of range"),
            Self::TooLarge => f.write_str("table would exceed 4 GiB"),
        }
    }
}

impl std::error::Error for WriteError {}

/// Everything a table holds, as the bake produces it.
///
/// Probability order (both arrays): `((light · n_obs + obs) · n_cam + cam) · n_lods + lod`, i.e. LOD
/// fastest-varying, then camera distance, observer distance, light. `per_view` holds 24 such arrays
/// one after the other, views in the order of [`VIEW_DIRECTIONS`](crate::VIEW_DIRECTIONS).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TableInput {
    /// Light axis L in cd/m², strictly increasing, each > 0 (stored as f32).
    pub light: Vec<f64>,
    /// Observer-distance axis d in metres, strictly increasing, each > 0 (stored as f32).
    pub observer: Vec<f64>,
    /// Camera-distance axis D in bounding radii, strictly increasing, each > 1 (stored as f32).
    pub camera: Vec<f64>,
    /// Triangle count of each LOD, finest (LOD 0) first; its length is the LOD count.
    pub triangle_counts: Vec<u32>,
    /// Bake settings for the header.
    pub metadata: Metadata,
    /// The view-aggregate probabilities in [0, 1], `n_light · n_obs · n_cam · n_lods` values.
    pub probabilities: Vec<f64>,
    /// Optional per-view probabilities in [0, 1], `24 · n_light · n_obs · n_cam · n_lods` values.
    pub per_view: Option<Vec<f64>>,
}

fn axis_f32(values: &[f64], axis: AxisName, lower_exclusive: f32) -> Result<Vec<f32>, WriteError> {
    if values.is_empty() || values.len() > crate::MAX_AXIS_LEN as usize {
        return Err(WriteError::AxisLength {
            axis,
            len: values.len(),
        });
    }
    let mut out = Vec::with_capacity(values.len());
    let mut prev: Option<f32> = None;
    for (index, &v) in values.iter().enumerate() {
        let v = v as f32;
        if !v.is_finite() {
            return Err(WriteError::NonFiniteAxis { axis, index });
        }
        if v <= lower_exclusive {
            return Err(WriteError::AxisOutOfDomain { axis, index });
        }
        if prev.is_some_and(|p| v <= p) {
            return Err(WriteError::NonIncreasingAxis { axis, index });
        }
        prev = Some(v);
        out.push(v);
    }
    Ok(out)
}

/// `round(P · 65535)` after checking `P ∈ [0, 1]`.
fn quantise(values: &[f64], view: Option<usize>, out: &mut Vec<u8>) -> Result<(), WriteError> {
    for (index, &value) in values.iter().enumerate() {
        if !(0.0..=1.0).contains(&value) {
            return Err(WriteError::ProbabilityOutOfRange { view, index, value });
        }
        // In [0, 65535] after the check above, so the cast is exact.
        let q = (value * 65535.0).round() as u16;
        out.extend_from_slice(U16::new(q).as_bytes());
    }
    Ok(())
}

/// Validates `input` and returns the table's bytes (header, axes, triangle counts, probabilities,
/// padding, checksum), ready to be written to a file and opened with [`Table::open`](crate::Table::open).
pub fn write_table(input: &TableInput) -> Result<Vec<u8>, WriteError> {
    let light = axis_f32(&input.light, AxisName::Light, 0.0)?;
    let observer = axis_f32(&input.observer, AxisName::Observer, 0.0)?;
    let camera = axis_f32(&input.camera, AxisName::Camera, 1.0)?;
    let lods = input.triangle_counts.len();
    if lods == 0 || lods > crate::MAX_LODS as usize {
        return Err(WriteError::LodCount(lods));
    }
    if let Some(field) = input.metadata.invalid_field() {
        return Err(WriteError::InvalidMetadata(field));
    }
    let per_view = input.per_view.is_some();
    // Per-view values need every view rendered.
    if per_view && input.metadata.view_mask != ALL_VIEWS {
        return Err(WriteError::InvalidMetadata("view_mask"));
    }
    let blocks: u32 = if per_view { 1 + VIEW_COUNT as u32 } else { 1 };
    let n32 = |n: usize| u32::try_from(n).map_err(|_| WriteError::TooLarge);
    let s = sections(
        n32(lods)?,
        n32(light.len())?,
        n32(observer.len())?,
        n32(camera.len())?,
        blocks,
    )
    .ok_or(WriteError::TooLarge)?;
    let block_len = light.len() * observer.len() * camera.len() * lods;
    if input.probabilities.len() != block_len {
        return Err(WriteError::ProbabilityCount {
            per_view: false,
            expected: block_len,
            found: input.probabilities.len(),
        });
    }
    if let Some(pv) = &input.per_view {
        if pv.len() != VIEW_COUNT * block_len {
            return Err(WriteError::ProbabilityCount {
                per_view: true,
                expected: VIEW_COUNT * block_len,
                found: pv.len(),
            });
        }
    }

    let m = &input.metadata;
    let header = RawHeader {
        magic: MAGIC,
        version: U16::new(FORMAT_VERSION),
        header_size: U16::new(HEADER_SIZE as u16),
        flags: U32::new(if per_view { FLAG_PER_VIEW } else { 0 }),
        file_size: U32::new(n32(s.file_size)?),
        lod_count: U32::new(n32(lods)?),
        light_count: U32::new(n32(light.len())?),
        observer_count: U32::new(n32(observer.len())?),
        camera_count: U32::new(n32(camera.len())?),
        view_count: U32::new(if per_view { VIEW_COUNT as u32 } else { 1 }),
        fov_y_deg: F32::new(m.fov_y_deg),
        viewport_height_px: U32::new(m.viewport_height_px),
        pixel_pitch_m: F32::new(m.pixel_pitch_m),
        alpha: F32::new(m.alpha),
        beta: F32::new(m.beta),
        shading: m.shading as u8,
        aggregator: m.aggregator as u8,
        view_aggregation: m.view_aggregation as u8,
        masking: u8::from(m.masking),
        samples_per_axis: U32::new(m.samples_per_axis),
        edge_samples: U32::new(m.edge_samples),
        refinement_rule: m.refinement_rule,
        light_kind: m.light.kind(),
        reserved_light: [0; 2],
        light_direction: m.light.direction().map(F32::new),
        ambient: F32::new(m.ambient),
        background: F32::new(m.background),
        eccentricity_deg: F32::new(m.eccentricity_deg),
        pooling_sigma_deg: F32::new(m.pooling_sigma_deg),
        masking_exponent: F32::new(m.masking_exponent),
        view_mask: U32::new(m.view_mask),
        edge_span: F32::new(m.edge_span),
        edge_difference: F32::new(m.edge_difference),
        reserved: [0; 40],
        content_hash: m.content_hash,
    };
    let mut out = Vec::with_capacity(s.file_size);
    out.extend_from_slice(header.as_bytes());
    for v in light.iter().chain(&observer).chain(&camera) {
        out.extend_from_slice(F32::new(*v).as_bytes());
    }
    for &t in &input.triangle_counts {
        out.extend_from_slice(U32::new(t).as_bytes());
    }
    quantise(&input.probabilities, None, &mut out)?;
    if let Some(pv) = &input.per_view {
        for (v, chunk) in pv.chunks_exact(block_len.max(1)).enumerate() {
            quantise(chunk, Some(v), &mut out)?;
        }
    }
    out.resize(s.checksum, 0);
    let sum = checksum(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    debug_assert_eq!(out.len(), s.file_size);
    Ok(out)
}

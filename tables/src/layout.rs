//! The fixed byte layout (`docs/table-format.md` gives it with offsets): the 192-byte header, the light,
//! observer and camera axes (f32 each), the triangle counts (u32 per LOD), the probabilities (u16 per
//! value; block 0 the view aggregate, blocks 1..=24 the views with [`FLAG_PER_VIEW`]), zero padding to
//! a multiple of 8, and the xxh3-64 (seed 0) of every byte before it.

use zerocopy::little_endian::{F32, U16, U32};
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout, Unaligned};

use crate::grid::Grid;
use crate::meta::{Aggregator, LightDirection, Metadata, Shading, ViewAggregation};

/// The 8 magic bytes at offset 0 (SPEC §3).
pub const MAGIC: [u8; 8] = *b"FACETLOD";
/// The format version this crate reads and writes (SPEC §3).
pub const FORMAT_VERSION: u16 = 2;
/// Size of the fixed header in bytes (version 2; version 1's was 128).
pub const HEADER_SIZE: usize = 192;
/// Size of the trailing checksum in bytes.
pub const CHECKSUM_SIZE: usize = 8;
/// Flag bit 0: the table keeps 24 per-view blocks after the view aggregate (SPEC §3).
pub const FLAG_PER_VIEW: u32 = 1;
/// Largest number of points on one axis (SPEC §3's default grid has 5, 6 and 15): the runtime
/// brackets a query with one fixed-length compare of at most this many keys.
pub const MAX_AXIS_LEN: usize = 32;
/// Largest number of LODs (chains have ≤ 6 in practice): the runtime evaluates all LODs of a query
/// at once in this many lanes.
pub const MAX_LODS: usize = 16;
/// An upper bound of a valid table's size in bytes, from the limits: the header, three axes of
/// [`MAX_AXIS_LEN`] `f32`s, [`MAX_LODS`] triangle counts, the view aggregate and 24 per-view
/// blocks of `u16` probabilities, the checksum, and 1 KiB for alignment padding (about 26 MB).
/// Readers refuse larger files before reading them.
pub const MAX_FILE_SIZE: usize = HEADER_SIZE
    + 3 * MAX_AXIS_LEN * 4
    + MAX_LODS * 4
    + 25 * MAX_AXIS_LEN * MAX_AXIS_LEN * MAX_AXIS_LEN * MAX_LODS * 2
    + CHECKSUM_SIZE
    + 1024;

/// The 192-byte header of format version 2, as stored (all fields little-endian, alignment 1).
/// Offsets 0..68 are those of version 1; the fields from 68 on are new in version 2.
#[derive(FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned, Clone, Copy, Debug)]
#[repr(C)]
pub(crate) struct RawHeader {
    pub magic: [u8; 8],
    pub version: U16,
    pub header_size: U16,
    pub flags: U32,
    pub file_size: U32,
    pub lod_count: U32,
    pub light_count: U32,
    pub observer_count: U32,
    pub camera_count: U32,
    pub view_count: U32,
    pub fov_y_deg: F32,
    pub viewport_height_px: U32,
    pub pixel_pitch_m: F32,
    pub alpha: F32,
    pub beta: F32,
    pub shading: u8,
    pub aggregator: u8,
    pub view_aggregation: u8,
    pub masking: u8,
    pub samples_per_axis: U32,
    pub edge_samples: U32,
    pub refinement_rule: u8,
    pub light_kind: u8,
    pub reserved_light: [u8; 2],
    pub light_direction: [F32; 3],
    pub ambient: F32,
    pub background: F32,
    pub eccentricity_deg: F32,
    pub pooling_sigma_deg: F32,
    pub masking_exponent: F32,
    pub view_mask: U32,
    pub edge_span: F32,
    pub edge_difference: F32,
    /// 0: no texture; 1: [`crate::PerlinTexture`] in the next fields (all zero without one).
    pub texture_kind: u8,
    pub reserved_texture: [u8; 3],
    pub texture_seed: U32,
    pub texture_frequency: F32,
    pub texture_contrast: F32,
    pub texture_stretch: [F32; 3],
    pub edge_tolerance: F32,
    pub reserved: [u8; 8],
    pub content_hash: [u8; 32],
}

const _: () = assert!(core::mem::size_of::<RawHeader>() == HEADER_SIZE);
const _: () = assert!(core::mem::offset_of!(RawHeader, edge_samples) == 68);
const _: () = assert!(core::mem::offset_of!(RawHeader, view_mask) == 108);
const _: () = assert!(core::mem::offset_of!(RawHeader, texture_kind) == 120);
const _: () = assert!(core::mem::offset_of!(RawHeader, content_hash) == 160);

/// Calls `$m!` with the metadata fields that are stored as one number of the same name.
macro_rules! numbers {
    ($m:ident) => {
        $m!(fov_y_deg viewport_height_px pixel_pitch_m alpha beta samples_per_axis edge_samples
            ambient background eccentricity_deg pooling_sigma_deg masking_exponent view_mask edge_span
            edge_difference edge_tolerance)
    };
}

impl RawHeader {
    /// The header of a table of shape `g` (within the limits) holding `m`.
    #[cfg(feature = "std")]
    pub(crate) fn new(m: &Metadata, g: &Grid, per_view: bool, file_size: usize) -> Self {
        let mut h = <Self as zerocopy::FromZeros>::new_zeroed();
        macro_rules! put { ($($f:ident)*) => { $(h.$f = m.$f.into();)* }; }
        numbers!(put);
        h.magic = MAGIC;
        h.version = FORMAT_VERSION.into();
        h.header_size = (HEADER_SIZE as u16).into();
        h.flags = u32::from(per_view).into();
        h.file_size = (file_size as u32).into();
        h.lod_count = (g.lods as u32).into();
        h.light_count = (g.lights as u32).into();
        h.observer_count = (g.observers as u32).into();
        h.camera_count = (g.cameras as u32).into();
        h.view_count = (if per_view {
            crate::VIEW_COUNT as u32
        } else {
            1
        })
        .into();
        h.shading = m.shading.to_u8();
        h.aggregator = m.aggregator.to_u8();
        h.view_aggregation = m.view_aggregation.to_u8();
        // 0: off; 1: SPEC §2.7's single channel; 2: per channel (the metric's `channels`).
        h.masking = u8::from(m.masking) + u8::from(m.masking && m.masking_channels);
        h.refinement_rule = m.refinement_rule;
        let (kind, direction) = m.light.to_raw();
        (h.light_kind, h.light_direction) = (kind, direction.map(F32::new));
        if let Some(t) = m.texture {
            h.texture_kind = 1;
            h.texture_seed = t.seed.into();
            h.texture_frequency = t.frequency.into();
            h.texture_contrast = t.contrast.into();
            h.texture_stretch = t.stretch.map(F32::new);
        }
        h.content_hash = m.content_hash;
        h
    }

    /// The texture fields: `Some(None)` for none (every byte zero), `None` when unreadable.
    fn texture(&self) -> Option<Option<crate::PerlinTexture>> {
        match self.texture_kind {
            0 => {
                let zero = self.texture_seed.get() == 0
                    && [self.texture_frequency, self.texture_contrast]
                        .iter()
                        .chain(&self.texture_stretch)
                        .all(|f| f.get().to_bits() == 0);
                zero.then_some(None)
            }
            1 => Some(Some(crate::PerlinTexture {
                frequency: self.texture_frequency.get(),
                contrast: self.texture_contrast.get(),
                seed: self.texture_seed.get(),
                stretch: self.texture_stretch.map(F32::get),
            })),
            _ => None,
        }
    }

    /// The stored metadata, or `None` when a value is unknown or out of range
    /// ([`Metadata::invalid_for`]).
    pub(crate) fn metadata(&self, per_view: bool) -> Option<Metadata> {
        let h = self;
        let mut m = Metadata {
            shading: Shading::from_u8(h.shading)?,
            aggregator: Aggregator::from_u8(h.aggregator)?,
            view_aggregation: ViewAggregation::from_u8(h.view_aggregation)?,
            masking: [false, true, true].get(usize::from(h.masking)).copied()?,
            masking_channels: h.masking == 2,
            refinement_rule: h.refinement_rule,
            light: LightDirection::from_raw(h.light_kind, h.light_direction.map(F32::get))?,
            texture: h.texture()?,
            content_hash: h.content_hash,
            ..Metadata::default()
        };
        macro_rules! get { ($($f:ident)*) => { $(m.$f = h.$f.get();)* }; }
        numbers!(get);
        m.invalid_for(per_view).is_none().then_some(m)
    }
}

/// Byte offsets of the probability section and of its end, and the file size, for a table of shape
/// `g` with `blocks` probability blocks (counts within the limits, so nothing overflows).
pub(crate) fn layout(g: &Grid, blocks: usize) -> [usize; 3] {
    let probabilities = HEADER_SIZE + 4 * (g.lights + g.observers + g.cameras + g.lods);
    let end = probabilities + 2 * blocks * g.block_len();
    [probabilities, end, end.next_multiple_of(8) + CHECKSUM_SIZE]
}

/// Exclusive lower bounds of the light, observer and camera axes (SPEC §1, §4): ln L needs L > 0,
/// d is a distance, sqrt(D² − 1) needs D > 1.
pub(crate) const AXIS_FLOOR: [f32; 3] = [0.0, 0.0, 1.0];

/// What is wrong with an axis value.
pub(crate) enum AxisFault {
    NonFinite,
    OutOfDomain,
    NonIncreasing,
}

/// The first value (index and fault) of an axis that is not finite, not above `floor` or not above
/// the value before it; `None` for a valid axis.
pub(crate) fn axis_fault(
    values: impl Iterator<Item = f32>,
    floor: f32,
) -> Option<(usize, AxisFault)> {
    let mut prev = f32::NEG_INFINITY;
    for (i, v) in values.enumerate() {
        let fault = match v {
            _ if !v.is_finite() => AxisFault::NonFinite,
            _ if v <= floor => AxisFault::OutOfDomain,
            _ if v <= prev => AxisFault::NonIncreasing,
            _ => {
                prev = v;
                continue;
            }
        };
        return Some((i, fault));
    }
    None
}

//! The fixed byte layout (see `docs/table-format.md` for the same, with offsets).
//!
//! ```text
//! [0, 192)            header (RawHeader)
//! [192, ..)           light axis f32 × n_light, observer axis f32 × n_obs, camera axis f32 × n_cam
//! then                triangle counts u32 × n_lods
//! then                probabilities u16 × blocks · n_light · n_obs · n_cam · n_lods
//!                     (block 0: view aggregate; blocks 1..=24: views 0..24 when FLAG_PER_VIEW)
//! then                0–7 zero bytes so that the checksum starts at a multiple of 8
//! last 8 bytes        xxh3-64 (seed 0) of every byte before it, u64 little-endian
//! ```

use zerocopy::little_endian::{F32, U16, U32};
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout, Unaligned};

/// The 8 magic bytes at offset 0.
pub const MAGIC: [u8; 8] = *b"FACETLOD";
/// The format version this crate reads and writes.
pub const FORMAT_VERSION: u16 = 2;
/// Size of the fixed header in bytes (version 2; version 1's was 128).
pub const HEADER_SIZE: usize = 192;
/// Size of the trailing checksum in bytes.
pub const CHECKSUM_SIZE: usize = 8;
/// Flag bit 0: the table keeps 24 per-view blocks after the view aggregate.
pub const FLAG_PER_VIEW: u32 = 1;
/// Largest number of points on one axis.
pub const MAX_AXIS_LEN: u32 = 65_535;
/// Largest number of LODs.
pub const MAX_LODS: u32 = 65_535;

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
    // Version 2 from here on.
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
    pub reserved: [u8; 40],
    pub content_hash: [u8; 32],
}

const _: () = assert!(core::mem::size_of::<RawHeader>() == HEADER_SIZE);
const _: () = assert!(core::mem::offset_of!(RawHeader, samples_per_axis) == 64);
const _: () = assert!(core::mem::offset_of!(RawHeader, edge_samples) == 68);
const _: () = assert!(core::mem::offset_of!(RawHeader, light_direction) == 76);
const _: () = assert!(core::mem::offset_of!(RawHeader, view_mask) == 108);
const _: () = assert!(core::mem::offset_of!(RawHeader, reserved) == 120);
const _: () = assert!(core::mem::offset_of!(RawHeader, content_hash) == 160);

/// Bytes a reader needs to see the magic and the version (offsets 0..10, the same in every version).
pub(crate) const VERSION_PREFIX: usize = 10;

/// Byte offsets of every section, derived from the counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Sections {
    pub light: usize,
    pub observer: usize,
    pub camera: usize,
    pub triangles: usize,
    pub probabilities: usize,
    /// Number of u16 probability values.
    pub probability_count: usize,
    pub padding: usize,
    pub checksum: usize,
    pub file_size: usize,
}

/// Section offsets for the given counts, or `None` when a count is 0, over its limit, or the file would
/// not fit in a u32 size.
pub(crate) fn sections(lods: u32, light: u32, obs: u32, cam: u32, blocks: u32) -> Option<Sections> {
    if lods == 0 || lods > MAX_LODS {
        return None;
    }
    for n in [light, obs, cam] {
        if n == 0 || n > MAX_AXIS_LEN {
            return None;
        }
    }
    let (lods, light, obs, cam, blocks) = (
        u64::from(lods),
        u64::from(light),
        u64::from(obs),
        u64::from(cam),
        u64::from(blocks),
    );
    let h = HEADER_SIZE as u64;
    let o_obs = h.checked_add(4 * light)?;
    let o_cam = o_obs.checked_add(4 * obs)?;
    let o_tri = o_cam.checked_add(4 * cam)?;
    let o_prob = o_tri.checked_add(4 * lods)?;
    let count = blocks
        .checked_mul(light)?
        .checked_mul(obs)?
        .checked_mul(cam)?
        .checked_mul(lods)?;
    let end = o_prob.checked_add(count.checked_mul(2)?)?;
    let pad = (8 - end % 8) % 8;
    let o_sum = end.checked_add(pad)?;
    let size = o_sum.checked_add(CHECKSUM_SIZE as u64)?;
    if size > u64::from(u32::MAX) {
        return None;
    }
    let u = |x: u64| usize::try_from(x).ok();
    Some(Sections {
        light: HEADER_SIZE,
        observer: u(o_obs)?,
        camera: u(o_cam)?,
        triangles: u(o_tri)?,
        probabilities: u(o_prob)?,
        probability_count: u(count)?,
        padding: u(pad)?,
        checksum: u(o_sum)?,
        file_size: u(size)?,
    })
}

/// The checksum of a table's bytes before the trailer.
pub(crate) fn checksum(bytes: &[u8]) -> u64 {
    xxhash_rust::xxh3::xxh3_64(bytes)
}

/// Typed views of the sections (used by the reader).
pub(crate) type Floats = [F32];
pub(crate) type Words = [U32];
pub(crate) type Halves = [U16];

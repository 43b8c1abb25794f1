//! The fixed byte layout (see `docs/table-format.md` for the same, with offsets).
//!
//! ```text
//! [0, 128)            header (RawHeader)
//! [128, ..)           light axis f32 × n_light, observer axis f32 × n_obs, camera axis f32 × n_cam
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
pub const FORMAT_VERSION: u16 = 1;
/// Size of the fixed header in bytes.
pub const HEADER_SIZE: usize = 128;
/// Size of the trailing checksum in bytes.
pub const CHECKSUM_SIZE: usize = 8;
/// Flag bit 0: the table keeps 24 per-view blocks after the view aggregate.
pub const FLAG_PER_VIEW: u32 = 1;
/// Largest number of points on one axis.
pub const MAX_AXIS_LEN: u32 = 65_535;
/// Largest number of LODs.
pub const MAX_LODS: u32 = 65_535;

/// The 128-byte header, as stored (all fields little-endian, alignment 1).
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
    pub reserved: [u8; 28],
    pub content_hash: [u8; 32],
}

const _: () = assert!(core::mem::size_of::<RawHeader>() == HEADER_SIZE);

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

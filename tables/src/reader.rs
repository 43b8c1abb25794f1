//! Opening a table in place: every check happens once in [`Table::open`]; the accessors only read.

use core::fmt;

use zerocopy::little_endian::{F32, U32};
use zerocopy::FromBytes;

use crate::grid::Grid;
use crate::layout::{
    axis_fault, layout, RawHeader, AXIS_FLOOR, CHECKSUM_SIZE, FLAG_PER_VIEW, FORMAT_VERSION,
    HEADER_SIZE, MAGIC, MAX_AXIS_LEN, MAX_LODS,
};
use crate::meta::Metadata;
use crate::views::VIEW_COUNT;

/// Why a byte slice is not a valid table. Small and `Copy`, so no_std code can return it freely.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TableError {
    /// Fewer bytes than the magic and version, than the header, or than the header's `file_size`.
    Truncated,
    /// The first 8 bytes are not `FACETLOD`.
    BadMagic,
    /// A format version this reader does not read (the stored version). Only [`FORMAT_VERSION`] (2)
    /// is read: a version-1 table was written by an older facetlod and must be rebaked.
    UnsupportedVersion(u16),
    /// The header's `header_size` is not [`HEADER_SIZE`] (192 in version 2).
    BadHeaderSize,
    /// More bytes than the header's `file_size`.
    TrailingBytes,
    /// The xxh3-64 of the file does not match the stored checksum.
    ChecksumMismatch,
    /// Unknown bits in `flags`.
    UnknownFlags,
    /// Zero counts, sizes inconsistent with `file_size`, non-zero reserved or padding bytes.
    InvalidLayout,
    /// More than [`MAX_AXIS_LEN`] points on an axis or more than [`MAX_LODS`] LODs.
    OverLimit,
    /// A metadata field out of range ([`Metadata::invalid_field`], or a per-view table without all
    /// 24 views).
    InvalidMetadata,
    /// An axis value that is non-finite, out of its domain (L ≤ 0, d ≤ 0, D ≤ 1) or not strictly increasing.
    InvalidAxis,
}

impl fmt::Display for TableError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let cur = FORMAT_VERSION;
        match *self {
            Self::Truncated => f.write_str("facetlod table truncated"),
            Self::BadMagic => f.write_str("not a facetlod table (bad magic)"),
            Self::UnsupportedVersion(v @ 1..FORMAT_VERSION) => write!(
                f,
                "facetlod table format version {v} was written by an older facetlod (this reader \
                 reads version {cur} only): rebake it with this facetlod"
            ),
            Self::UnsupportedVersion(v) if v > cur => write!(
                f,
                "facetlod table format version {v} is newer than this reader (version {cur}): \
                 update facetlod, or rebake it with this facetlod"
            ),
            Self::UnsupportedVersion(v) => write!(
                f,
                "facetlod table format version {v} is not supported (this reader reads version {cur})"
            ),
            Self::BadHeaderSize => write!(
                f,
                "facetlod table header size is not {HEADER_SIZE} (format version {cur})"
            ),
            Self::TrailingBytes => f.write_str("facetlod table has bytes after its stated end"),
            Self::ChecksumMismatch => f.write_str("facetlod table checksum mismatch (corrupt file)"),
            Self::UnknownFlags => f.write_str("facetlod table has unknown flag bits"),
            Self::InvalidLayout => f.write_str("facetlod table sizes or padding are inconsistent"),
            Self::OverLimit => write!(
                f,
                "facetlod table has more than {MAX_AXIS_LEN} points on an axis or more than \
                 {MAX_LODS} LODs (the format's limits)"
            ),
            Self::InvalidMetadata => f.write_str("facetlod table metadata out of range"),
            Self::InvalidAxis => f.write_str(
                "facetlod table axis not finite, out of domain or not strictly increasing",
            ),
        }
    }
}

impl core::error::Error for TableError {}

/// One axis of the grid: 1 ..= [`MAX_AXIS_LEN`] strictly increasing finite values, read in place.
#[derive(Clone, Copy)]
pub struct Axis<'a>(&'a [F32]);

impl<'a> Axis<'a> {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.0.len()
    }
    /// Whether the axis has no points (never, in an opened table).
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    /// Point `i`, or `None` past the end.
    pub fn get(&self, i: usize) -> Option<f32> {
        self.0.get(i).map(|v| v.get())
    }
    /// The points in increasing order.
    pub fn iter(&self) -> impl Iterator<Item = f32> + 'a {
        self.0.iter().map(|v| v.get())
    }
}

impl fmt::Debug for Axis<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

/// A validated table, borrowed from its bytes, its metadata decoded once. `Copy`, no allocation.
#[derive(Clone, Copy)]
pub struct Table<'a> {
    bytes: &'a [u8],
    metadata: Metadata,
    hash: &'a [u8; 32],
    grid: Grid,
    per_view: bool,
    axes: [&'a [F32]; 3],
    triangles: &'a [U32],
    probabilities: usize,
}

impl fmt::Debug for Table<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut d = f.debug_struct("Table");
        d.field("bytes", &self.bytes.len())
            .field("grid", &self.grid);
        d.field("views", &self.view_count())
            .field("axes", &self.axes.map(Axis));
        d.field("metadata", &self.metadata).finish()
    }
}

impl<'a> Table<'a> {
    /// Validates `bytes` as a table and reads it in place (no copy, no allocation, no panic; any
    /// alignment, e.g. a `static` from `include_bytes!`). Checks, in the order of
    /// `docs/table-format.md`: magic and version (any other than [`FORMAT_VERSION`] is
    /// [`UnsupportedVersion`](TableError::UnsupportedVersion) whatever the length), header size,
    /// `file_size`, checksum, flags, counts (over the limits: [`OverLimit`](TableError::OverLimit)),
    /// layout, reserved bytes and padding, metadata, axes.
    pub fn open(bytes: &'a [u8]) -> Result<Self, TableError> {
        use TableError as E;
        // Magic and version from the 10 bytes every version shares: a version-1 table may be shorter
        // than this version's header and must still be reported as an old version.
        let Some((magic, [lo, hi, ..])) = bytes.split_first_chunk::<8>() else {
            return Err(E::Truncated);
        };
        if *magic != MAGIC {
            return Err(E::BadMagic);
        }
        match u16::from_le_bytes([*lo, *hi]) {
            FORMAT_VERSION => {}
            version => return Err(E::UnsupportedVersion(version)),
        }
        let (h, _) = RawHeader::ref_from_prefix(bytes).map_err(|_| E::Truncated)?;
        if usize::from(h.header_size.get()) != HEADER_SIZE {
            return Err(E::BadHeaderSize);
        }
        let size = h.file_size.get() as usize;
        if bytes.len() != size {
            return Err(if bytes.len() < size {
                E::Truncated
            } else {
                E::TrailingBytes
            });
        }
        let (body, sum) = bytes
            .split_last_chunk::<CHECKSUM_SIZE>()
            .filter(|(body, _)| body.len() >= HEADER_SIZE)
            .ok_or(E::InvalidLayout)?;
        if xxhash_rust::xxh3::xxh3_64(body) != u64::from_le_bytes(*sum) {
            return Err(E::ChecksumMismatch);
        }

        let flags = h.flags.get();
        if flags & !FLAG_PER_VIEW != 0 {
            return Err(E::UnknownFlags);
        }
        let per_view = flags & FLAG_PER_VIEW != 0;
        if h.view_count.get() != if per_view { VIEW_COUNT as u32 } else { 1 } {
            return Err(E::InvalidLayout);
        }
        let counts = [h.light_count, h.observer_count, h.camera_count, h.lod_count];
        let [lights, observers, cameras, lods] = counts.map(|n| n.get() as usize);
        if [lights, observers, cameras, lods].contains(&0) {
            return Err(E::InvalidLayout);
        }
        if lights.max(observers).max(cameras) > MAX_AXIS_LEN || lods > MAX_LODS {
            return Err(E::OverLimit);
        }
        let grid = Grid {
            lights,
            observers,
            cameras,
            lods,
        };
        let [probabilities, end, file_size] =
            layout(&grid, if per_view { 1 + VIEW_COUNT } else { 1 });
        let padding = bytes
            .get(end..file_size - CHECKSUM_SIZE)
            .filter(|_| file_size == size)
            .ok_or(E::InvalidLayout)?;
        if [
            &h.reserved[..],
            &h.reserved_light,
            &h.reserved_texture,
            padding,
        ]
        .iter()
        .any(|s| s.iter().any(|&b| b != 0))
        {
            return Err(E::InvalidLayout);
        }
        let metadata = h.metadata(per_view).ok_or(E::InvalidMetadata)?;

        let sections = bytes
            .get(HEADER_SIZE..probabilities)
            .ok_or(E::InvalidLayout)?;
        let (floats, triangles) = sections
            .split_at_checked(4 * (lights + observers + cameras))
            .ok_or(E::InvalidLayout)?;
        let floats = <[F32]>::ref_from_bytes(floats).map_err(|_| E::InvalidLayout)?;
        let (light, rest) = floats.split_at_checked(lights).ok_or(E::InvalidLayout)?;
        let (observer, camera) = rest.split_at_checked(observers).ok_or(E::InvalidLayout)?;
        let axes = [light, observer, camera];
        if axes
            .iter()
            .zip(AXIS_FLOOR)
            .any(|(a, floor)| axis_fault(a.iter().map(|v| v.get()), floor).is_some())
        {
            return Err(E::InvalidAxis);
        }
        Ok(Self {
            bytes,
            metadata,
            hash: &h.content_hash,
            grid,
            per_view,
            axes,
            triangles: <[U32]>::ref_from_bytes(triangles).map_err(|_| E::InvalidLayout)?,
            probabilities,
        })
    }

    /// The whole table, as passed to [`Table::open`].
    pub fn as_bytes(&self) -> &'a [u8] {
        self.bytes
    }
    /// The format version: [`FORMAT_VERSION`].
    pub fn version(&self) -> u16 {
        FORMAT_VERSION
    }
    /// The axis lengths and LOD count, with the index rule of the probability blocks.
    pub fn grid(&self) -> Grid {
        self.grid
    }
    /// Number of LODs (1 ..= [`MAX_LODS`]); LOD 0 is the finest.
    pub fn lod_count(&self) -> usize {
        self.grid.lods
    }
    /// The light axis L in cd/m² (each > 0).
    pub fn light_axis(&self) -> Axis<'a> {
        Axis(self.axes[0])
    }
    /// The observer-distance axis d in metres (each > 0).
    pub fn observer_axis(&self) -> Axis<'a> {
        Axis(self.axes[1])
    }
    /// The camera-distance axis D in bounding radii at the reference projection (each > 1).
    pub fn camera_axis(&self) -> Axis<'a> {
        Axis(self.axes[2])
    }
    /// Triangle count of LOD `lod`, or `None` past the last LOD.
    pub fn triangle_count(&self, lod: usize) -> Option<u32> {
        self.triangles.get(lod).map(|v| v.get())
    }
    /// Triangle counts of all LODs, finest first.
    pub fn triangle_counts(&self) -> impl Iterator<Item = u32> + 'a {
        self.triangles.iter().map(|v| v.get())
    }
    /// Whether the table keeps the 24 per-view blocks.
    pub fn has_per_view(&self) -> bool {
        self.per_view
    }
    /// Views kept: 24 with per-view data, else 1.
    pub fn view_count(&self) -> usize {
        if self.per_view {
            VIEW_COUNT
        } else {
            1
        }
    }
    /// The bake settings stored in the header.
    pub fn metadata(&self) -> Metadata {
        self.metadata
    }
    /// The bake's content hash of its inputs and settings (opaque 32 bytes).
    pub fn content_hash(&self) -> &'a [u8; 32] {
        self.hash
    }
    /// Byte offset of the probability section in [`as_bytes`](Self::as_bytes): the value at flat index
    /// `i` ([`Grid::index`]) of block `b` (0 the view aggregate, `1 + v` view `v`) is the
    /// little-endian u16 `q` at `probability_offset() + 2 · (b · grid().block_len() + i)`, P = q / 65535.
    pub fn probability_offset(&self) -> usize {
        self.probabilities
    }
    /// The probability `q / 65535` stored at a grid point: `view` `None` is the view aggregate,
    /// `Some(v)` view `v` of [`VIEW_DIRECTIONS`](crate::VIEW_DIRECTIONS). `None` out of range or for a
    /// view of a table without per-view data.
    pub fn probability(
        &self,
        view: Option<usize>,
        light: usize,
        obs: usize,
        cam: usize,
        lod: usize,
    ) -> Option<f32> {
        let block = match view {
            None => 0,
            Some(v) if v < VIEW_COUNT && self.per_view => 1 + v,
            Some(_) => return None,
        };
        let index = block * self.grid.block_len() + self.grid.index(light, obs, cam, lod)?;
        let q = self
            .bytes
            .get(self.probabilities + 2 * index..)?
            .first_chunk::<2>()?;
        Some(f32::from(u16::from_le_bytes(*q)) / 65535.0)
    }
}

//! Opening a table in place: every check happens once in [`Table::open`]; the accessors then only read.

use core::fmt;

use zerocopy::{FromBytes, IntoBytes};

use crate::grid::Grid;
use crate::layout::{
    checksum, sections, Floats, Halves, RawHeader, Sections, Words, CHECKSUM_SIZE, FLAG_PER_VIEW,
    FORMAT_VERSION, HEADER_SIZE, MAGIC, VERSION_PREFIX,
};
use crate::meta::{Aggregator, LightDirection, Metadata, Shading, ViewAggregation, ALL_VIEWS};
use crate::views::VIEW_COUNT;

/// Why a byte slice is not a valid table. Small and `Copy`, so no_std code can return it freely.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TableError {
    /// Fewer bytes than the magic and version, than the header, or than the header's `file_size`.
    Truncated,
    /// The first 8 bytes are not `FACETLOD`.
    BadMagic,
    /// A format version this reader does not read (the stored version). Only
    /// [`FORMAT_VERSION`] (2) is read: a version-1 table was written by an older facetlod and must
    /// be rebaked.
    UnsupportedVersion(u16),
    /// The header's `header_size` is not [`HEADER_SIZE`] (192 in version 2).
    BadHeaderSize,
    /// More bytes than the header's `file_size`.
    TrailingBytes,
    /// The xxh3-64 of the file does not match the stored checksum.
    ChecksumMismatch,
    /// Unknown bits in `flags`.
    UnknownFlags,
    /// Counts that are zero, over their limits, inconsistent with each other or with `file_size`,
    /// or non-zero reserved or padding bytes.
    InvalidLayout,
    /// A metadata field out of range (unknown enum value, non-positive or non-finite number, a
    /// headlight with a direction, an empty view mask, a per-view table without all 24 views…).
    InvalidMetadata,
    /// An axis value that is non-finite, out of its domain (L ≤ 0, d ≤ 0, D ≤ 1) or not strictly increasing.
    InvalidAxis,
}

impl fmt::Display for TableError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Truncated => f.write_str("facetlod table truncated"),
            Self::BadMagic => f.write_str("not a facetlod table (bad magic)"),
            Self::UnsupportedVersion(v) if *v >= 1 && *v < FORMAT_VERSION => write!(
                f,
                "facetlod table format version {v} was written by an older facetlod (this reader \
                 reads version {FORMAT_VERSION} only): rebake it with this facetlod"
            ),
            Self::UnsupportedVersion(v) if *v > FORMAT_VERSION => write!(
                f,
                "facetlod table format version {v} is newer than this reader (version \
                 {FORMAT_VERSION}): update facetlod, or rebake it with this facetlod"
            ),
            Self::UnsupportedVersion(v) => write!(
                f,
                "facetlod table format version {v} is not supported (this reader reads version \
                 {FORMAT_VERSION})"
            ),
            Self::BadHeaderSize => write!(
                f,
                "facetlod table header size is not {HEADER_SIZE} (format version {FORMAT_VERSION})"
            ),
            Self::TrailingBytes => f.write_str("facetlod table has bytes after its stated end"),
            Self::ChecksumMismatch => {
                f.write_str("facetlod table checksum mismatch (corrupt file)")
            }
            Self::UnknownFlags => f.write_str("facetlod table has unknown flag bits"),
            Self::InvalidLayout => f.write_str("facetlod table sizes or padding are inconsistent"),
            Self::InvalidMetadata => f.write_str("facetlod table metadata out of range"),
            Self::InvalidAxis => f.write_str(
                "facetlod table axis not finite, out of domain or not strictly increasing",
            ),
        }
    }
}

impl core::error::Error for TableError {}

/// One axis of the grid: strictly increasing, finite f32 values read in place.
#[derive(Clone, Copy)]
pub struct Axis<'a> {
    values: &'a Floats,
}

impl<'a> Axis<'a> {
    /// Number of points (≥ 1 in an opened table).
    pub fn len(&self) -> usize {
        self.values.len()
    }
    /// Whether the axis has no points (never true for an opened table).
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
    /// Point `i`, or `None` past the end.
    #[inline]
    pub fn get(&self, i: usize) -> Option<f32> {
        self.values.get(i).map(|v| v.get())
    }
    /// The points in increasing order.
    pub fn iter(&self) -> impl Iterator<Item = f32> + 'a {
        self.values.iter().map(|v| v.get())
    }
}

impl fmt::Debug for Axis<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

/// A validated table, borrowed from its bytes. `Copy`: two pointers' worth of slices, no allocation.
#[derive(Clone, Copy)]
pub struct Table<'a> {
    bytes: &'a [u8],
    header: &'a RawHeader,
    light: &'a Floats,
    observer: &'a Floats,
    camera: &'a Floats,
    triangles: &'a Words,
    probabilities: &'a Halves,
}

impl fmt::Debug for Table<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Table")
            .field("bytes", &self.bytes.len())
            .field("lods", &self.lod_count())
            .field("views", &self.view_count())
            .field("light", &self.light_axis())
            .field("observer", &self.observer_axis())
            .field("camera", &self.camera_axis())
            .field("metadata", &self.metadata())
            .finish()
    }
}

fn axis_ok(values: &Floats, lower_exclusive: f32) -> bool {
    let mut prev = lower_exclusive;
    for v in values {
        let v = v.get();
        // `is_finite` rejects NaN before the comparison.
        if !v.is_finite() || v <= prev {
            return false;
        }
        prev = v;
    }
    true
}

fn decode_metadata(h: &RawHeader) -> Option<Metadata> {
    let m = Metadata {
        fov_y_deg: h.fov_y_deg.get(),
        viewport_height_px: h.viewport_height_px.get(),
        pixel_pitch_m: h.pixel_pitch_m.get(),
        shading: Shading::from_u8(h.shading)?,
        alpha: h.alpha.get(),
        beta: h.beta.get(),
        aggregator: Aggregator::from_u8(h.aggregator)?,
        view_aggregation: ViewAggregation::from_u8(h.view_aggregation)?,
        samples_per_axis: h.samples_per_axis.get(),
        masking: match h.masking {
            0 => false,
            1 => true,
            _ => return None,
        },
        edge_samples: h.edge_samples.get(),
        refinement_rule: h.refinement_rule,
        light: LightDirection::from_raw(h.light_kind, h.light_direction.map(|c| c.get()))?,
        ambient: h.ambient.get(),
        background: h.background.get(),
        eccentricity_deg: h.eccentricity_deg.get(),
        pooling_sigma_deg: h.pooling_sigma_deg.get(),
        masking_exponent: h.masking_exponent.get(),
        view_mask: h.view_mask.get(),
        edge_span: h.edge_span.get(),
        edge_difference: h.edge_difference.get(),
        content_hash: h.content_hash,
    };
    // Per-view values exist for every view only when all 24 were rendered.
    let per_view = h.flags.get() & FLAG_PER_VIEW != 0;
    match m.invalid_field() {
        None if !per_view || m.view_mask == ALL_VIEWS => Some(m),
        _ => None,
    }
}

impl<'a> Table<'a> {
    /// Validates `bytes` as a table and reads it in place (no copy, no allocation, no panic).
    ///
    /// Checks, in order: magic and version present ([`TableError::Truncated`]), magic, version (any
    /// other than [`FORMAT_VERSION`], e.g. a version-1 table, is
    /// [`UnsupportedVersion`](TableError::UnsupportedVersion) whatever its length), whole header
    /// present (`Truncated`), header size, length against `file_size` (shorter: `Truncated`; longer:
    /// `TrailingBytes`), the xxh3-64 checksum, flags, counts, reserved bytes and padding, metadata,
    /// axes. Works on any alignment, e.g. a `static` from `include_bytes!`.
    pub fn open(bytes: &'a [u8]) -> Result<Self, TableError> {
        // Magic and version first, from the bytes every version shares: a version-1 table may be
        // shorter than this version's header and must still be reported as an old version.
        let prefix = bytes.get(..VERSION_PREFIX).ok_or(TableError::Truncated)?;
        if prefix.get(..MAGIC.len()) != Some(&MAGIC[..]) {
            return Err(TableError::BadMagic);
        }
        let version = match prefix.get(MAGIC.len()..VERSION_PREFIX) {
            Some(&[lo, hi]) => u16::from_le_bytes([lo, hi]),
            _ => return Err(TableError::Truncated),
        };
        if version != FORMAT_VERSION {
            return Err(TableError::UnsupportedVersion(version));
        }
        let (header, _) = RawHeader::ref_from_prefix(bytes).map_err(|_| TableError::Truncated)?;
        if usize::from(header.header_size.get()) != HEADER_SIZE {
            return Err(TableError::BadHeaderSize);
        }
        let size =
            usize::try_from(header.file_size.get()).map_err(|_| TableError::InvalidLayout)?;
        if bytes.len() < size {
            return Err(TableError::Truncated);
        }
        if bytes.len() > size {
            return Err(TableError::TrailingBytes);
        }
        let body_len = size
            .checked_sub(CHECKSUM_SIZE)
            .filter(|&n| n >= HEADER_SIZE)
            .ok_or(TableError::InvalidLayout)?;
        let (body, trailer) = bytes
            .split_at_checked(body_len)
            .ok_or(TableError::Truncated)?;
        let stored: [u8; CHECKSUM_SIZE] = trailer.try_into().map_err(|_| TableError::Truncated)?;
        if checksum(body) != u64::from_le_bytes(stored) {
            return Err(TableError::ChecksumMismatch);
        }

        let flags = header.flags.get();
        if flags & !FLAG_PER_VIEW != 0 {
            return Err(TableError::UnknownFlags);
        }
        let per_view = flags & FLAG_PER_VIEW != 0;
        let views = header.view_count.get();
        let blocks = match (per_view, views) {
            (false, 1) => 1,
            (true, 24) => 1 + VIEW_COUNT as u32,
            _ => return Err(TableError::InvalidLayout),
        };
        let s: Sections = sections(
            header.lod_count.get(),
            header.light_count.get(),
            header.observer_count.get(),
            header.camera_count.get(),
            blocks,
        )
        .ok_or(TableError::InvalidLayout)?;
        if s.file_size != size
            || header.reserved.iter().any(|&b| b != 0)
            || header.reserved_light.iter().any(|&b| b != 0)
        {
            return Err(TableError::InvalidLayout);
        }
        let section = |from: usize, to: usize| bytes.get(from..to).ok_or(TableError::InvalidLayout);
        let padding = section(s.checksum - s.padding, s.checksum)?;
        if padding.iter().any(|&b| b != 0) {
            return Err(TableError::InvalidLayout);
        }
        decode_metadata(header).ok_or(TableError::InvalidMetadata)?;

        let floats = |from, to| {
            section(from, to)
                .and_then(|b| Floats::ref_from_bytes(b).map_err(|_| TableError::InvalidLayout))
        };
        let light = floats(s.light, s.observer)?;
        let observer = floats(s.observer, s.camera)?;
        let camera = floats(s.camera, s.triangles)?;
        let triangles = Words::ref_from_bytes(section(s.triangles, s.probabilities)?)
            .map_err(|_| TableError::InvalidLayout)?;
        let probabilities = Halves::ref_from_bytes(section(
            s.probabilities,
            s.probabilities + 2 * s.probability_count,
        )?)
        .map_err(|_| TableError::InvalidLayout)?;
        // Domains: ln L needs L > 0; d is a distance, > 0; sqrt(D² − 1) needs D > 1 (SPEC §1, §4).
        if !(axis_ok(light, 0.0) && axis_ok(observer, 0.0) && axis_ok(camera, 1.0)) {
            return Err(TableError::InvalidAxis);
        }
        Ok(Self {
            bytes,
            header,
            light,
            observer,
            camera,
            triangles,
            probabilities,
        })
    }

    /// The whole table, as passed to [`Table::open`].
    pub fn as_bytes(&self) -> &'a [u8] {
        self.bytes
    }
    /// The format version (always [`FORMAT_VERSION`] for an opened table).
    pub fn version(&self) -> u16 {
        self.header.version.get()
    }
    /// The header flags ([`FLAG_PER_VIEW`]).
    pub fn flags(&self) -> u32 {
        self.header.flags.get()
    }
    /// Number of LODs (≥ 1); LOD 0 is the finest.
    #[inline]
    pub fn lod_count(&self) -> usize {
        self.triangles.len()
    }
    /// The light axis L in cd/m² (each > 0).
    #[inline]
    pub fn light_axis(&self) -> Axis<'a> {
        Axis { values: self.light }
    }
    /// The observer-distance axis d in metres (each > 0).
    #[inline]
    pub fn observer_axis(&self) -> Axis<'a> {
        Axis {
            values: self.observer,
        }
    }
    /// The camera-distance axis D in bounding radii at the reference projection (each > 1).
    #[inline]
    pub fn camera_axis(&self) -> Axis<'a> {
        Axis {
            values: self.camera,
        }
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
    #[inline]
    pub fn has_per_view(&self) -> bool {
        self.flags() & FLAG_PER_VIEW != 0
    }
    /// Views kept: 24 with per-view data, else 1.
    pub fn view_count(&self) -> usize {
        if self.has_per_view() {
            VIEW_COUNT
        } else {
            1
        }
    }
    /// The bake settings stored in the header.
    pub fn metadata(&self) -> Metadata {
        // Validated in `open`; the fallback is unreachable for an opened table.
        decode_metadata(self.header).unwrap_or_default()
    }
    /// The bake's content hash of its inputs and settings (opaque 32 bytes).
    pub fn content_hash(&self) -> &'a [u8; 32] {
        &self.header.content_hash
    }
    /// The axis lengths and LOD count, with the index rule of the probability blocks.
    #[inline]
    pub fn grid(&self) -> Grid {
        Grid {
            lights: self.light.len(),
            observers: self.observer.len(),
            cameras: self.camera.len(),
            lods: self.lod_count(),
        }
    }
    /// Grid cells per block: `n_light · n_obs · n_cam`.
    #[inline]
    pub fn cell_count(&self) -> usize {
        self.grid().cells()
    }
    /// u16 values per block: `cell_count() · lod_count()`.
    #[inline]
    pub fn block_len(&self) -> usize {
        self.grid().block_len()
    }
    /// Flat index of a value: `block · block_len() + ((light · n_obs + obs) · n_cam + cam) · n_lods + lod`,
    /// where block 0 is the view aggregate and block `1 + v` is view `v`. `None` when out of range.
    pub fn index(
        &self,
        block: usize,
        light: usize,
        obs: usize,
        cam: usize,
        lod: usize,
    ) -> Option<usize> {
        if block >= self.view_blocks() {
            return None;
        }
        let grid = self.grid();
        Some(block * grid.block_len() + grid.index(light, obs, cam, lod)?)
    }
    /// Number of probability blocks: 1 (aggregate) or 25 (aggregate + 24 views).
    #[inline]
    pub fn view_blocks(&self) -> usize {
        if self.has_per_view() {
            1 + VIEW_COUNT
        } else {
            1
        }
    }
    /// The stored u16 at a flat [`index`](Self::index), or `None` out of range.
    #[inline]
    pub fn raw(&self, flat_index: usize) -> Option<u16> {
        self.probabilities.get(flat_index).map(|v| v.get())
    }
    /// The bytes of `count` consecutive stored values from a flat [`index`](Self::index) on: `2 · count`
    /// bytes, each value a little-endian u16. `None` when the run leaves the table. With `count = lod_count()`
    /// and the flat index of a cell's LOD 0, this is one grid cell's values for all LODs.
    #[inline]
    pub fn raw_bytes(&self, flat_index: usize, count: usize) -> Option<&'a [u8]> {
        let end = flat_index.checked_add(count)?;
        self.probabilities
            .get(flat_index..end)
            .map(|v| v.as_bytes())
    }
    /// The stored u16 at a grid point: `view` `None` is the view aggregate, `Some(v)` view `v` of
    /// [`VIEW_DIRECTIONS`](crate::VIEW_DIRECTIONS) (`None` if the table has no per-view data).
    pub fn probability_u16(
        &self,
        view: Option<usize>,
        light: usize,
        obs: usize,
        cam: usize,
        lod: usize,
    ) -> Option<u16> {
        let block = match view {
            None => 0,
            Some(v) if v < VIEW_COUNT => v + 1,
            Some(_) => return None,
        };
        self.raw(self.index(block, light, obs, cam, lod)?)
    }
    /// The probability at a grid point, `u16 / 65535` (see [`probability_u16`](Self::probability_u16)).
    pub fn probability(
        &self,
        view: Option<usize>,
        light: usize,
        obs: usize,
        cam: usize,
        lod: usize,
    ) -> Option<f32> {
        self.probability_u16(view, light, obs, cam, lod)
            .map(|v| f32::from(v) / 65535.0)
    }
}

//! A bake's peak memory, estimated before it starts, and the number of views rendered at once
//! so that it stays within a limit (`docs/reliability.md`).
//!
//! Memory grows with the window's area: at camera distance D the window is N × N pixels
//! ([`camera::window_size`]). What is alive at the peak of one distance is
//! - every model with its BVH (≈ [`BYTES_PER_TRIANGLE`] per triangle) and its textures (one
//!   `f32` of luminance per texel, each texture counted once however many models share it),
//! - the metric plan: one CSF filter per cell, `4·S` bytes each, with `S = (P_w/2 + 1)·P_h`
//!   bins of the padded FFT size P_w × P_h,
//! - per worker thread: the FFT workspace and spectrum (`16·S + 8·(P_w/2 + 1)·N`), the contrast,
//!   pooling and response images and the prepared (and patched) reference, `42·N²`, and with
//!   masking one `4·N²` map per cell (36 with per-channel masking, whose bank also holds
//!   `54·S` bytes per cell in the plan),
//! - the renders of the views in flight: `views × models per view × 12·N²` (value, coverage and
//!   sample spread, `f32` each).
//!
//! The views in flight are the one thing the bake can trade for memory without changing a
//! single result (each view's values are reduced in view order whatever the chunking), so
//! [`plan`] picks, per distance, the most views (up to two per thread) that fit the limit, and
//! refuses a bake whose single-view peak is over it, with the estimate in the message.

use super::config::BakeSettings;
use super::Chain;
use crate::camera;
use facetlod_metric::SignalPlan;

/// Memory of a loaded model with its BVH and shading data, per triangle (measured on the
/// shared bunny: positions, normals, uvs, indices, BVH nodes, ray-tracing and shading
/// triangles; rounded up).
pub const BYTES_PER_TRIANGLE: u64 = 400;

/// Bytes per pixel of one render (value, coverage, span: three `f32` images).
const RENDER_BYTES_PER_PX: u64 = 12;

/// Bytes per pixel of one worker's metric images besides the FFT buffers (see the module docs).
const WORKER_BYTES_PER_PX: u64 = 42;

/// What the process holds besides the bake's buffers (code, allocator, the thread pool).
pub const BASE_BYTES: u64 = 32 << 20;

/// Added to every estimate, in percent: refinement buffers and the allocator's slack (the
/// estimate without it was within 1 % of the measured peak RSS of 720- and 1440-pixel bakes,
/// `docs/reliability.md`).
const OVERHEAD_PERCENT: u64 = 8;

fn with_overhead(bytes: u64) -> u64 {
    bytes + bytes / 100 * OVERHEAD_PERCENT
}

/// The estimate for one camera distance.
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceMemory {
    /// Camera distance D in bounding radii.
    pub distance: f64,
    /// Window side N in pixels.
    pub window: usize,
    /// Views rendered at once.
    pub views_at_once: usize,
    /// Estimated bytes besides the views in flight (models, plan, workers).
    pub fixed: u64,
    /// Estimated bytes of one view's renders.
    pub per_view: u64,
    /// Estimated peak bytes at this distance: `fixed + views_at_once × per_view`.
    pub peak: u64,
}

/// A bake's memory plan: the views in flight per distance and the estimated peak.
#[derive(Clone, Debug, PartialEq)]
pub struct MemoryPlan {
    /// Per camera distance, in the settings' order.
    pub distances: Vec<DistanceMemory>,
    /// The largest of their peaks.
    pub peak: u64,
}

impl MemoryPlan {
    /// Views in flight at camera distance index `ci` (two per thread when unplanned).
    pub fn views_at_once(&self, ci: usize) -> Option<usize> {
        self.distances.get(ci).map(|d| d.views_at_once)
    }
}

/// Why a bake does not fit its memory limit.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "needs about {} of memory (at D = {distance}, a {window}² px window, even one view at a \
     time), more than the limit of {}: lower --viewport-height or raise --max-memory",
    human(*.peak),
    human(*.limit)
)]
pub struct OverLimit {
    /// The smallest peak the bake can reach.
    pub peak: u64,
    /// The limit.
    pub limit: u64,
    /// Where the peak is.
    pub distance: f64,
    /// Its window side.
    pub window: usize,
}

/// Plans the views in flight per distance for `threads` workers: two per thread, fewer where
/// that would pass `limit` (None: no limit). `Err` when even one view at a time passes it.
pub fn plan(
    chain: &Chain,
    s: &BakeSettings,
    threads: usize,
    limit: Option<u64>,
) -> Result<MemoryPlan, OverLimit> {
    let threads = threads.max(1) as u64;
    let triangles: u64 = chain
        .lods
        .iter()
        .chain(chain.reference.iter())
        .map(|m| m.triangle_count() as u64)
        .sum();
    let models_fixed = BASE_BYTES + triangles * BYTES_PER_TRIANGLE + texture_bytes(chain);
    // Models rendered per view: the reference and every LOD but LOD 0 when it is the reference.
    let per_view = (chain.lods.len() + usize::from(chain.reference.is_some())) as u64;
    let cells = s.cells();
    let proj = s.projection();
    let max_views = 2 * threads;
    let mut distances = Vec::with_capacity(s.camera_distances.len());
    for &d in &s.camera_distances {
        let n = camera::window_size(&proj, d);
        let n2 = (n * n) as u64;
        // Invalid settings are reported by the bake itself; estimate without padding.
        let (pw, ph) = SignalPlan::padded_size_for(n, n, &cells).unwrap_or((n, n));
        let (pw, ph) = (pw as u64, ph as u64);
        let bins = (pw / 2 + 1) * ph;
        let channels = s.masking && s.masking_channels;
        // Per cell: the CSF weights, and with channel masking the bank's 6 radial and 6 angular
        // `f32` weights and 6 `i8` half-plane signs per bin.
        let plan_bytes = cells.len() as u64 * (4 + if channels { 54 } else { 0 }) * bins;
        let masking = match (s.masking, channels) {
            (false, _) => 0,
            (true, false) => cells.len() as u64 * 4 * n2,
            // One envelope map per channel and cell.
            (true, true) => {
                cells.len() as u64 * 4 * n2 * facetlod_metric::channels::CHANNELS as u64
            }
        };
        let worker = 16 * bins + 8 * (pw / 2 + 1) * n as u64 + WORKER_BYTES_PER_PX * n2 + masking;
        let per_view_bytes = with_overhead(per_view * RENDER_BYTES_PER_PX * n2);
        // With v views in flight, min(v, threads) workers hold metric buffers.
        let fixed_with =
            |views: u64| with_overhead(models_fixed + plan_bytes + views.min(threads) * worker);
        let peak_with = |views: u64| fixed_with(views) + views * per_view_bytes;
        let views = match limit {
            None => max_views,
            Some(limit) => (1..=max_views)
                .rev()
                .find(|&v| peak_with(v) <= limit)
                .ok_or(OverLimit {
                    peak: peak_with(1),
                    limit,
                    distance: d,
                    window: n,
                })?,
        };
        let fixed = fixed_with(views);
        distances.push(DistanceMemory {
            distance: d,
            window: n,
            views_at_once: views as usize,
            fixed,
            per_view: per_view_bytes,
            peak: peak_with(views),
        });
    }
    let peak = distances
        .iter()
        .map(|d| d.peak)
        .max()
        .unwrap_or(models_fixed);
    Ok(MemoryPlan { distances, peak })
}

/// Bytes of the chain's decoded textures, each counted once (LODs may share one `Arc`).
fn texture_bytes(chain: &Chain) -> u64 {
    let mut seen: Vec<*const crate::scene::Texture> = Vec::new();
    let mut bytes = 0u64;
    let textures = chain
        .lods
        .iter()
        .chain(chain.reference.iter())
        .flat_map(|m| m.materials.iter())
        .filter_map(|m| m.texture.as_ref());
    for t in textures {
        let ptr = std::sync::Arc::as_ptr(t);
        if !seen.contains(&ptr) {
            seen.push(ptr);
            bytes += 4 * t.texels.len() as u64;
        }
    }
    bytes
}

/// `bytes` in KiB, MiB, GiB or TiB with one decimal.
pub fn human(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// Parses a size: a number with an optional binary unit `K`, `M`, `G`, `T` (also written `KB`,
/// `KiB`, … ; case-insensitive, all powers of 1024), e.g. `2G`, `1.5GiB`, `512m`, `1048576`.
pub fn parse_size(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let value: f64 = number
        .parse()
        .map_err(|_| format!("{text:?} is not a size (e.g. 2G, 512M)"))?;
    let shift = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 0,
        "k" | "kb" | "kib" => 10,
        "m" | "mb" | "mib" => 20,
        "g" | "gb" | "gib" => 30,
        "t" | "tb" | "tib" => 40,
        _ => return Err(format!("{text:?}: unknown unit {unit:?} (K, M, G or T)")),
    };
    let bytes = value * (1u64 << shift) as f64;
    if !(bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("{text:?} is not a positive size"));
    }
    Ok(bytes as u64)
}

/// The memory this process may use: the smaller of the machine's RAM (`/proc/meminfo`) and the
/// cgroup's limit (`/sys/fs/cgroup/memory.max`, v2); None where neither can be read.
pub fn available_memory() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        let line = m.lines().find(|l| l.starts_with("MemTotal:"))?;
        let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kib * 1024)
    });
    let cgroup = std::fs::read_to_string("/sys/fs/cgroup/memory.max")
        .ok()
        .and_then(|s| s.trim().parse::<u64>().ok());
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// The default limit: three quarters of [`available_memory`] (None where it is unknown).
pub fn default_limit() -> Option<u64> {
    available_memory().map(|m| m / 4 * 3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::config::Preset;

    fn demo() -> Chain {
        super::super::load_chain(&super::super::ChainSource::Demo, &Default::default()).unwrap()
    }

    #[test]
    fn sizes_parse_with_binary_units() {
        assert_eq!(parse_size("2G"), Ok(2 << 30));
        assert_eq!(parse_size("1.5GiB"), Ok(3 << 29));
        assert_eq!(parse_size("512m"), Ok(512 << 20));
        assert_eq!(parse_size(" 4096 "), Ok(4096));
        assert_eq!(parse_size("64KB"), Ok(64 << 10));
        for bad in ["", "G", "-1G", "0", "2X", "1e3", "nan"] {
            assert!(parse_size(bad).is_err(), "{bad:?}");
        }
        assert_eq!(human(1536), "1.5 KiB");
        assert_eq!(human(3 << 30), "3.0 GiB");
    }

    #[test]
    fn the_estimate_grows_with_the_window_area_and_the_limit_trims_views() {
        let chain = demo();
        let mut s = Preset::Preview.settings();
        s.viewport_height = 1080;
        let free = plan(&chain, &s, 2, None).unwrap();
        assert!(free.distances.iter().all(|d| d.views_at_once == 4));
        // The nearest distance has the largest window and the peak.
        assert_eq!(free.peak, free.distances[0].peak);
        s.viewport_height *= 2;
        let big = plan(&chain, &s, 2, None).unwrap();
        let ratio = big.peak as f64 / free.peak as f64;
        // Four times the pixels; the fixed share (process, models) keeps it a little under 4.
        assert!((3.5..4.1).contains(&ratio), "{ratio}");
        // A limit between two and three views in flight: two, under the limit.
        let d0 = &big.distances[0];
        assert_eq!(d0.peak, d0.fixed + 4 * d0.per_view);
        let limit = d0.fixed + 2 * d0.per_view + d0.per_view / 2;
        let trimmed = plan(&chain, &s, 2, Some(limit)).unwrap();
        assert_eq!(trimmed.distances[0].views_at_once, 2);
        assert!(trimmed.peak <= limit);
        // One view at a time holds one worker's buffers: the smallest peak.
        let one = plan(&chain, &s, 2, Some(d0.fixed + d0.per_view)).unwrap();
        assert_eq!(one.distances[0].views_at_once, 1);
        let least = one.distances[0].peak;
        assert!(least < d0.fixed + d0.per_view);
        // Under it: refused, naming the distance and the estimate.
        let e = plan(&chain, &s, 2, Some(least - 1)).unwrap_err();
        assert!(e.to_string().contains("more than the limit"), "{e}");
        assert_eq!((e.distance, e.peak), (s.camera_distances[0], least));
    }
}

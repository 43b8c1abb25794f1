//! A bake's peak memory, estimated before it starts, and the number of views rendered at once
//! so that it stays within a limit (`docs/reliability.md`).
//!
//! Memory grows with the window's area: at camera distance D the window is N × N pixels
//! ([`camera::window_size`]). What is alive at the peak of one distance is
//! - every model with its BVH (≈ [`BYTES_PER_TRIANGLE`] per triangle) and its textures (one
//!   `f32` of luminance per texel, each texture counted once however many models share it),
//! - the metric plan: one CSF filter per cell, `4·S` bytes each, with `S = (P_w/2 + 1)·P_h`
//!   bins of the padded FFT size P_w × P_h,
//! - per worker thread: the spectrum and the inverse transform's rows (`8·S + 8·(P_w/2 + 1)·N`),
//!   the exponents, the pooling's column pass, the prepared reference (value and footprint,
//!   patched in place for each LOD) and the footprint, `14·N²`, and with masking the masker's
//!   image (`4·N²`) and one `4·N²` map per cell (36 with per-channel masking, whose bank also
//!   holds `54·S` bytes per cell in the plan),
//! - the renders of the views in flight: `views × models per view × 12·N²` (value, coverage and
//!   sample spread, `f32` each).
//!
//! The views in flight are the first thing the bake trades for memory without changing a
//! single result (each view's values are reduced in view order whatever the chunking), so
//! [`plan`] picks, per distance, the most views (up to two per thread) that fit the limit.
//! Where one view at a time is still over it (and masking is off), the distance is
//! *streamed* ([`Streamed`]): one view, one LOD's images at a time, and only the CSF filters
//! that fit stored — again the same bytes, for more time. A bake whose smallest peak is over
//! the limit is refused before any work, with the estimate in the message.
//!
//! A streamed distance holds, besides the models and `4·S` per stored filter, the larger of
//! - while the edge pixels are found: the reference's value and coverage, one base render and
//!   the edge seed, `21·N²`;
//! - per LOD: the prepared reference (`5·N²`), the LOD's refined images and the footprint's
//!   mask during its transform, or the footprint, the exponents and the pooling during its
//!   cells (`9·N²`), beside the spectrum and the rows (`8·S + 8·(P_w/2 + 1)·N`).

use crate::camera;
use crate::chain::Chain;
use crate::config::BakeSettings;
use facetlod_metric::SignalPlan;

/// Memory of a loaded model with its BVH and shading data, per triangle (measured on the
/// shared bunny: positions, normals, uvs, indices, BVH nodes, ray-tracing and shading
/// triangles; rounded up).
pub const BYTES_PER_TRIANGLE: u64 = 400;

/// Bytes per pixel of one render (value, coverage, span: three `f32` images).
const RENDER_BYTES_PER_PX: u64 = 12;

/// Bytes per pixel of one worker's metric images besides the FFT buffers (see the module docs):
/// exponents 4, pooling 4, reference 5 (`f32` value, coverage flag), footprint 1.
const WORKER_BYTES_PER_PX: u64 = 14;

/// What the process holds besides the bake's buffers (code, allocator, the thread pool).
pub const BASE_BYTES: u64 = 32 << 20;

/// Added to every estimate, in percent: refinement buffers and the allocator's slack (the
/// estimate without it was within 1 % of the measured peak RSS of 720- and 1440-pixel bakes,
/// `docs/reliability.md`).
const OVERHEAD_PERCENT: u64 = 8;

fn with_overhead(bytes: u64) -> u64 {
    bytes + bytes / 100 * OVERHEAD_PERCENT
}

/// How a distance too large for one view in flight runs ([`DistanceMemory::streamed`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Streamed {
    /// CSF filters stored (the first cells'); the others are evaluated at each use.
    pub stored_filters: usize,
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
    /// Estimated peak bytes at this distance: `fixed + views_at_once × per_view`, or the
    /// streamed peak.
    pub peak: u64,
    /// `Some` where the distance is streamed (one view and one LOD's images at a time).
    pub streamed: Option<Streamed>,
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
    "needs about {} of memory (at D = {distance}, a {window}² px window, even {}), more than \
     the limit of {}: lower --viewport-height or raise --max-memory",
    human(*.peak),
    if *.streamed { "one LOD at a time" } else { "one view at a time" },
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
    /// Whether the peak is the streamed one (one LOD's images at a time); else one view's.
    pub streamed: bool,
}

/// Plans the views in flight per distance for `threads` workers: two per thread (at most the
/// bake's views), fewer where that would pass `limit` (None: no limit), and where one view is
/// still over it a [`Streamed`] distance with the filters that fit. `Err` when even the
/// streamed way (with masking, one view at a time) passes it.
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
    // Two views per thread, but no more than the bake has.
    let max_views = (2 * threads).min(s.views.len().max(1) as u64);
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
        // The masker's image, and its maps: one per cell, or one envelope per channel and cell.
        let masking = match (s.masking, channels) {
            (false, _) => 0,
            (true, false) => 4 * n2 + cells.len() as u64 * 4 * n2,
            (true, true) => 4 * n2 + cells.len() as u64 * 4 * n2 * facetlod_metric::CHANNELS as u64,
        };
        let worker = 8 * bins + 8 * (pw / 2 + 1) * n as u64 + WORKER_BYTES_PER_PX * n2 + masking;
        let per_view_bytes = with_overhead(per_view * RENDER_BYTES_PER_PX * n2);
        // With v views in flight, min(v, threads) workers hold metric buffers.
        let fixed_with =
            |views: u64| with_overhead(models_fixed + plan_bytes + views.min(threads) * worker);
        let peak_with = |views: u64| fixed_with(views) + views * per_view_bytes;
        let views = limit.map_or(Some(max_views), |limit| {
            (1..=max_views).rev().find(|&v| peak_with(v) <= limit)
        });
        if let Some(views) = views {
            distances.push(DistanceMemory {
                distance: d,
                window: n,
                views_at_once: views as usize,
                fixed: fixed_with(views),
                per_view: per_view_bytes,
                peak: peak_with(views),
                streamed: None,
            });
            continue;
        }
        // Over the limit with one view in flight: streamed, with as many stored filters as fit
        // (masking needs the chain's refined reference before any LOD: not streamed).
        let limit = limit.unwrap_or(u64::MAX);
        // Finding the edge pixels: the reference's values, one render, the seed. Then per LOD:
        // the prepared reference (5), and the LOD's images with the footprint's mask (8 + 1)
        // during its transform or the footprint, exponents and pooling (1 + 4 + 4) during its
        // cells, beside the spectrum and the rows.
        let edges = 21 * n2;
        let metric = 14 * n2 + 8 * bins + 8 * (pw / 2 + 1) * n as u64;
        let base = edges.max(metric);
        let streamed_with = |stored: u64| with_overhead(models_fixed + 4 * bins * stored + base);
        let over = OverLimit {
            peak: if s.masking {
                peak_with(1)
            } else {
                streamed_with(0)
            },
            limit,
            distance: d,
            window: n,
            streamed: !s.masking,
        };
        if s.masking || streamed_with(0) > limit {
            return Err(over);
        }
        let stored = (0..=cells.len() as u64)
            .rev()
            .find(|&k| streamed_with(k) <= limit)
            .unwrap_or(0);
        distances.push(DistanceMemory {
            distance: d,
            window: n,
            views_at_once: 1,
            fixed: streamed_with(stored),
            per_view: 0,
            peak: streamed_with(stored),
            streamed: Some(Streamed {
                stored_filters: stored as usize,
            }),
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
    use crate::config::Preset;

    fn demo() -> Chain {
        crate::chain::load_chain(&crate::chain::ChainSource::Demo, &Default::default()).unwrap()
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

    /// The demo on a small grid: the nearest distance large enough to stream, two cells.
    fn small_grid() -> BakeSettings {
        let mut s = Preset::Preview.settings();
        s.viewport_height = 200;
        s.camera_distances = vec![2.0, 12.0];
        s.lights = vec![100.0];
        s.observer_distances = vec![0.5, 1.0];
        s.views = vec![0, 7, 13];
        s
    }

    #[test]
    fn a_streamed_distance_gives_the_same_bytes() {
        let chain = demo();
        let s = small_grid();
        let free = plan(&chain, &s, 2, None).unwrap();
        // Limits down from the one-view peak: the first that streams D = 2 with one of the two
        // filters stored (the other evaluated per use).
        let one_view = plan(&chain, &s, 2, Some(free.distances[0].fixed)).ok();
        assert!(one_view.is_none_or(|p| p.distances[0].streamed.is_some()));
        // (Steps of 16 KiB: a stored filter of this window is about 130 KiB.)
        let limit = (1..2000u64)
            .map(|k| free.peak - (k << 14))
            .find(|&l| {
                plan(&chain, &s, 2, Some(l))
                    .is_ok_and(|p| p.distances[0].streamed == Some(Streamed { stored_filters: 1 }))
            })
            .expect("a limit that streams with one stored filter");
        let streamed = plan(&chain, &s, 2, Some(limit)).unwrap();
        assert!(streamed.peak <= limit && streamed.peak < free.peak);
        let bake = |s: &BakeSettings, max_memory| {
            crate::bake::bake_chain_within(
                "demo",
                &chain,
                s,
                [0; 32],
                2,
                max_memory,
                &crate::bake::NoProgress,
            )
            .unwrap()
        };
        let (a, b) = (bake(&s, None), bake(&s, Some(limit)));
        assert_eq!(a.bytes, b.bytes);
        // The streamed way traced the LODs' base renders twice.
        assert!(b.rays > a.rays);
        // Exact coverage too: a pair's exact pixels, and the sampled pairs of a pixel whose
        // reference is exact, are the chain's.
        let exact = BakeSettings {
            coverage: crate::render::Coverage::Exact,
            ..s.clone()
        };
        let (c, d) = (bake(&exact, None), bake(&exact, Some(limit)));
        assert_eq!(c.bytes, d.bytes);
        assert_ne!(a.bytes, c.bytes);
    }

    #[test]
    fn an_8k_window_fits_2_gib_streamed_and_masking_is_refused() {
        let chain = demo();
        let mut s = Preset::Preview.settings();
        s.viewport_height = 8192;
        let gib2 = 2u64 << 30;
        let p = plan(&chain, &s, 2, Some(gib2)).unwrap();
        let d0 = &p.distances[0];
        assert_eq!(d0.window, 8192);
        assert!(d0.streamed.is_some() && p.peak <= gib2, "{}", human(p.peak));
        // Unlimited, the same window in flight needs several times the limit.
        assert!(plan(&chain, &s, 2, None).unwrap().distances[0].peak > 3 * gib2);
        s.masking = true;
        let e = plan(&chain, &s, 2, Some(gib2)).unwrap_err();
        assert!(e.peak > gib2);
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
        // Under it: streamed (one LOD's images at a time), down to a smaller peak.
        let streamed = plan(&chain, &s, 2, Some(least - 1)).unwrap();
        let d0 = &streamed.distances[0];
        assert!(d0.streamed.is_some() && d0.peak < least);
        // Under the streamed peak with no stored filter: refused, naming the distance and the
        // estimate; with masking (not streamed) under the one-view peak.
        let mut smallest = d0.peak;
        while let Ok(p) = plan(&chain, &s, 2, Some(smallest - 1)) {
            smallest = p.distances[0].peak;
        }
        let e = plan(&chain, &s, 2, Some(smallest - 1)).unwrap_err();
        assert!(e.to_string().contains("more than the limit"), "{e}");
        assert_eq!((e.distance, e.peak), (s.camera_distances[0], smallest));
        s.masking = true;
        let masked = plan(&chain, &s, 2, None).unwrap().distances[0].clone();
        let e = plan(&chain, &s, 2, Some(masked.per_view)).unwrap_err();
        assert_eq!(e.distance, s.camera_distances[0]);
    }
}

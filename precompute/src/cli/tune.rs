//! `facetlod tune TABLE --threshold T,..`: threshold tuning. For each threshold, the camera
//! distances at which each LOD switches in and out (what the runtime selects, sampled on a fine
//! log-spaced sweep of the table's camera axis and refined by bisection), the triangles drawn
//! averaged over the sweep compared with always drawing LOD 0, an optional plot of probability
//! against camera distance per LOD with the threshold lines, and `--budget N`: the smallest
//! threshold whose average triangle count stays ≤ N.

use std::path::PathBuf;

use clap::Args;
use facetlod_runtime::{Query, Selector};

use crate::figure::{LinePlot, Series};

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod tune bunny.facetlod --threshold 0.25
  facetlod tune bunny.facetlod --threshold 0.05,0.1,0.25,0.5 --light 300 --observer 0.7 --plot tune.png
  facetlod tune bunny.facetlod --budget 20000          # smallest threshold averaging ≤ 20000 triangles";

/// `facetlod tune`.
#[derive(Debug, Args)]
pub struct TuneArgs {
    /// The table file.
    pub table: PathBuf,
    /// Thresholds τ to tabulate (comma-separated).
    #[arg(
        long,
        short,
        value_name = "T,..",
        value_delimiter = ',',
        required_unless_present = "budget"
    )]
    pub threshold: Vec<f32>,
    /// Light level L in cd/m² (default 100: a typical SDR white).
    #[arg(long, value_name = "L", default_value_t = 100.0)]
    pub light: f32,
    /// Observer distance d in metres (default 0.5).
    #[arg(long, value_name = "M", default_value_t = 0.5)]
    pub observer: f32,
    /// Write a PNG plot of probability against camera distance per LOD, with the thresholds.
    #[arg(long, value_name = "PNG")]
    pub plot: Option<PathBuf>,
    /// Find the smallest threshold whose average triangle count over the sweep is ≤ N.
    #[arg(long, value_name = "N")]
    pub budget: Option<f64>,
    /// Camera distances in the sweep (log-spaced over the table's camera axis).
    #[arg(long, value_name = "N", default_value_t = 512)]
    pub steps: usize,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// One LOD's switch-in/out interval `[from, to)` in camera distance.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Interval {
    /// LOD.
    pub lod: usize,
    /// Camera distance where it switches in (the sweep's start for the first).
    pub from: f32,
    /// Camera distance where it switches out (the sweep's end for the last).
    pub to: f32,
}

/// The analysis of one threshold.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ThresholdReport {
    /// τ.
    pub threshold: f32,
    /// Selected-LOD intervals along the sweep, in order of distance.
    pub intervals: Vec<Interval>,
    /// Triangles averaged over the log-spaced sweep.
    pub average_triangles: f64,
    /// That as a fraction of LOD 0's count.
    pub fraction_of_lod0: f64,
}

struct Sweep<'a> {
    selector: Selector<'a>,
    light: f32,
    observer: f32,
    ds: Vec<f32>,
    tris: Vec<f64>,
}

impl Sweep<'_> {
    fn lod_at(&self, d: f32, t: f32) -> usize {
        self.selector
            .select(&Query::new(self.light, self.observer, d), t)
            .lod
    }

    /// Distance where the selection changes between `a` (LOD `la`) and `b`, by bisection in ln D.
    fn refine(&self, mut a: f32, mut b: f32, la: usize, t: f32) -> f32 {
        for _ in 0..40 {
            let m = (a * b).sqrt();
            if m <= a || m >= b {
                break;
            }
            if self.lod_at(m, t) == la {
                a = m;
            } else {
                b = m;
            }
        }
        b
    }

    fn analyse(&self, t: f32) -> ThresholdReport {
        let lods: Vec<usize> = self.ds.iter().map(|&d| self.lod_at(d, t)).collect();
        let mut intervals = Vec::new();
        let mut start = self.ds[0];
        for i in 1..lods.len() {
            if lods[i] != lods[i - 1] {
                let at = self.refine(self.ds[i - 1], self.ds[i], lods[i - 1], t);
                intervals.push(Interval {
                    lod: lods[i - 1],
                    from: start,
                    to: at,
                });
                start = at;
            }
        }
        let last = *self.ds.last().unwrap_or(&start);
        intervals.push(Interval {
            lod: *lods.last().unwrap_or(&0),
            from: start,
            to: last,
        });
        let average = lods.iter().map(|&l| self.tris[l]).sum::<f64>() / lods.len().max(1) as f64;
        ThresholdReport {
            threshold: t,
            intervals,
            average_triangles: average,
            fraction_of_lod0: if self.tris[0] > 0.0 {
                average / self.tris[0]
            } else {
                0.0
            },
        }
    }

    /// The smallest threshold (among the probabilities the sweep can select on) with an average
    /// triangle count ≤ `budget`; `None` when even τ = 1 exceeds it.
    fn budget(&self, budget: f64) -> Option<ThresholdReport> {
        let mut candidates: Vec<f32> = vec![0.0];
        for &d in &self.ds {
            let q = Query::new(self.light, self.observer, d);
            for lod in 0..self.selector.lod_count() {
                if let Some(e) = self.selector.probability(lod, &q) {
                    candidates.push(e.probability);
                }
            }
        }
        candidates.push(1.0);
        candidates.sort_by(f32::total_cmp);
        candidates.dedup();
        // The average is non-increasing in τ for a chain whose triangle counts fall with the LOD
        // index; bisect over the sorted candidates, then step back to the first that fits.
        let fits = |t: f32| self.analyse(t).average_triangles <= budget;
        if !fits(1.0) {
            return None;
        }
        let (mut lo, mut hi) = (0usize, candidates.len() - 1);
        if fits(candidates[0]) {
            return Some(self.analyse(candidates[0]));
        }
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if fits(candidates[mid]) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(self.analyse(candidates[hi]))
    }
}

fn print_report(r: &ThresholdReport, tris: &[f64]) {
    outln!("threshold τ = {}", r.threshold);
    for i in &r.intervals {
        outln!(
            "  LOD {:<3} ({:>9} triangles)  D {:>8.3} .. {:<8.3}",
            i.lod,
            tris[i.lod],
            i.from,
            i.to
        );
    }
    outln!(
        "  average triangles drawn over the sweep: {:.0} = {:.1} % of always drawing LOD 0 ({})",
        r.average_triangles,
        100.0 * r.fraction_of_lod0,
        tris[0]
    );
}

pub(super) fn run(a: TuneArgs) -> anyhow::Result<()> {
    if !(a.light.is_finite() && a.light > 0.0) {
        anyhow::bail!("--light {} must be > 0 cd/m²", a.light);
    }
    if !(a.observer.is_finite() && a.observer > 0.0) {
        anyhow::bail!("--observer {} must be > 0 m", a.observer);
    }
    if let Some(t) = a.threshold.iter().find(|t| !(0.0..=1.0).contains(*t)) {
        anyhow::bail!("--threshold {t} is not a probability in [0, 1]");
    }
    if a.steps < 2 {
        anyhow::bail!("--steps must be at least 2");
    }
    let bytes = super::read_table_file(&a.table)?;
    let selector =
        Selector::open(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", a.table.display()))?;
    let cam: Vec<f32> = selector.table().camera_axis().iter().collect();
    let (d0, d1) = (cam[0], cam[cam.len() - 1]);
    let ds: Vec<f32> = if d1 > d0 {
        (0..a.steps)
            .map(|i| {
                let t = i as f32 / (a.steps - 1) as f32;
                (d0.ln() + t * (d1.ln() - d0.ln())).exp().clamp(d0, d1)
            })
            .collect()
    } else {
        vec![d0; 2]
    };
    let tris: Vec<f64> = selector.table().triangle_counts().map(f64::from).collect();
    let sweep = Sweep {
        selector,
        light: a.light,
        observer: a.observer,
        ds,
        tris: tris.clone(),
    };
    let reports: Vec<ThresholdReport> = a.threshold.iter().map(|&t| sweep.analyse(t)).collect();
    let budget = a.budget.map(|b| (b, sweep.budget(b)));
    if a.json {
        let v = serde_json::json!({
            "light": a.light, "observer": a.observer,
            "sweep": { "from": d0, "to": d1, "steps": a.steps, "spacing": "log" },
            "triangles": tris,
            "thresholds": reports,
            "budget": budget.as_ref().map(|(b, r)| serde_json::json!({ "budget": b, "result": r })),
        });
        outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        outln!(
            "{}: L = {} cd/m², d = {} m, camera distance D from {d0} to {d1} bounding radii \
             ({} log-spaced steps)",
            a.table.display(),
            a.light,
            a.observer,
            a.steps
        );
        for r in &reports {
            print_report(r, &tris);
        }
        if let Some((b, r)) = &budget {
            match r {
                Some(r) => {
                    outln!("budget {b} triangles: smallest threshold that fits is τ = {}", r.threshold);
                    print_report(r, &tris);
                }
                None => outln!(
                    "budget {b} triangles: not reachable, even τ = 1 (always the coarsest LOD) draws more"
                ),
            }
        }
    }
    if let Some(path) = &a.plot {
        let mut plot = LinePlot {
            title: format!(
                "{}: L = {} cd/m², d = {} m",
                a.table.display(),
                a.light,
                a.observer
            ),
            x_label: "camera distance D (bounding radii)".into(),
            y_label: "probability of visibility".into(),
            x_log: true,
            y_range: Some((0.0, 1.0)),
            ..LinePlot::default()
        };
        for (lod, lod_tris) in tris.iter().enumerate() {
            let pts = sweep
                .ds
                .iter()
                .map(|&d| {
                    let p = sweep
                        .selector
                        .probability(lod, &Query::new(a.light, a.observer, d))
                        .map_or(f64::NAN, |e| f64::from(e.probability));
                    (f64::from(d), p)
                })
                .collect();
            plot.series
                .push(Series::line(format!("LOD {lod} ({lod_tris} tris)"), pts));
        }
        let mut lines: Vec<f32> = a.threshold.clone();
        if let Some((_, Some(r))) = &budget {
            lines.push(r.threshold);
        }
        for t in lines {
            plot.hlines.push((f64::from(t), format!("τ = {t}")));
        }
        plot.save_png(path)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        eprintln!("plot written to {}", path.display());
    }
    Ok(())
}

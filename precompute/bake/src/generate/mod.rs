//! Perceptual LOD generation: for each camera distance `D_k` at which a team wants LOD k to
//! switch in, the coarsest meshoptimizer simplification of LOD 0 whose probability of
//! visibility (Qu & Meyer's metric, the bake's renderer, all views at that one distance) at
//! `(L, d, D_k)` is at most `τ`.
//!
//! The search is a bisection on the logarithm of the target triangle count between a few
//! triangles and the previous LOD's count, each candidate simplified from LOD 0 by
//! [`crate::chain::simplify_to`] and scored by [`crate::engine::probabilities_until`] on a one-cell grid.
//! Visibility is not exactly monotone in the triangle count, so the coarsest candidate that met
//! `τ` is kept (not the last one), and the number of evaluations per LOD is bounded. A distance
//! at which nothing coarser than the previous LOD meets `τ` keeps the previous LOD there (and
//! says so): the chain never gets a coarse LOD that is visible where it was asked to switch in.
//!
//! ```no_run
//! use facetlod_bake::bake::{NoProgress, Preset};
//! use facetlod_bake::generate::{generate, LodsSettings};
//!
//! let model = facetlod_bake::procedural::cylinder(256, true);
//! let settings = LodsSettings::new(Preset::Preview.settings());
//! let generation = generate(&model, false, &settings, 0, &NoProgress).unwrap();
//! for line in generation.report_lines() {
//!     println!("{line}");
//! }
//! ```

pub mod pack;
#[cfg(test)]
mod tests;

use std::collections::HashMap;
use std::time::Instant;

use crate::chain::Chain;
use crate::chain::{simplify_to, Method, Simplified, SimplifyOptions};
use crate::config::BakeSettings;
use crate::engine;
use crate::error::BakeError;
use crate::progress::{NoProgress, Progress};
use crate::scene::Model;

/// Default target distances `D_k` (bounding radii at the reference projection): one octave
/// apart, from where a 1080p view shows the object about 135 px high down to about 8 px.
pub const DEFAULT_DISTANCES: [f64; 5] = [8.0, 16.0, 32.0, 64.0, 128.0];
/// Default light level L (cd/m²): the shared [`facetlod_runtime::viewing::DEFAULT_LIGHT`].
pub const DEFAULT_LIGHT: f64 = facetlod_runtime::viewing::DEFAULT_LIGHT as f64;
/// Default observer distance d (m): the shared [`facetlod_runtime::viewing::DEFAULT_OBSERVER_M`].
pub const DEFAULT_OBSERVER: f64 = facetlod_runtime::viewing::DEFAULT_OBSERVER_M as f64;
/// Default threshold τ on the probability of visibility: the shared
/// [`facetlod_runtime::viewing::DEFAULT_THRESHOLD`].
pub const DEFAULT_THRESHOLD: f64 = facetlod_runtime::viewing::DEFAULT_THRESHOLD as f64;
/// Default bound on the metric evaluations per LOD.
pub const DEFAULT_MAX_EVALUATIONS: usize = 12;
/// Default end of the search: the bracket of triangle counts is within 10 %.
pub const DEFAULT_TOLERANCE: f64 = 0.1;
/// The search at a distance ends when a candidate's probability is within this of τ (below it):
/// 0.02 is under the spread of the view aggregate between neighbouring candidates.
pub const PROBABILITY_TOLERANCE: f64 = 0.02;
/// The first guess an octave farther: triangles scale as `D^-1.5` (on the Stanford bunny the
/// generated chain's counts fall by `D^-0.8` to `D^-2` per octave).
const PRIOR_EXPONENT: f64 = 1.5;
/// The candidate switch distances of a `--budget` search: half-octave steps from 4 bounding
/// radii to `far`, at most `MAX_LODS − 1` of them.
pub fn budget_distances(far: f64) -> Vec<f64> {
    (0..facetlod_tables::MAX_LODS as i32 - 1)
        .map(|k| {
            // Octaves exactly; the half octaves rounded to 3 decimals (5.657, 11.314, …).
            let d = 4.0
                * 2f64.powi(k / 2)
                * if k % 2 == 1 {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                };
            (d * 1000.0).round() / 1000.0
        })
        .take_while(|&d| d <= far * (1.0 + 1e-9))
        .collect()
}

/// The coarsest target tried (meshopt keeps at least one triangle per material).
pub const MIN_TRIANGLES: usize = 4;

/// What [`generate`] searches for and how.
#[derive(Clone, Debug)]
pub struct LodsSettings {
    /// Target camera distances `D_k` (bounding radii), strictly increasing, > 1: LOD k should
    /// switch in at `D_k`.
    pub distances: Vec<f64>,
    /// Light level L (cd/m²).
    pub light: f64,
    /// Observer distance d (m).
    pub observer: f64,
    /// Threshold τ on the probability of visibility, in (0, 1).
    pub threshold: f64,
    /// Metric evaluations per LOD, at least 1.
    pub max_evaluations: usize,
    /// The search ends when the bracket's triangle counts are within this fraction.
    pub tolerance: f64,
    /// The search also ends when a candidate meets τ within this (default
    /// [`PROBABILITY_TOLERANCE`]); 0 turns that stop off.
    pub probability_tolerance: f64,
    /// Rendering and metric settings (projection, sampling, shading, metric); the grid axes are
    /// replaced by the one cell `(L, d, D_k)` per evaluation.
    pub bake: BakeSettings,
    /// meshoptimizer options.
    pub simplify: SimplifyOptions,
}

impl LodsSettings {
    /// The defaults ([`DEFAULT_DISTANCES`], L = 100 cd/m², d = 0.5 m, τ = 0.25) over `bake`'s
    /// rendering and metric.
    pub fn new(bake: BakeSettings) -> Self {
        Self {
            distances: DEFAULT_DISTANCES.to_vec(),
            light: DEFAULT_LIGHT,
            observer: DEFAULT_OBSERVER,
            threshold: DEFAULT_THRESHOLD,
            max_evaluations: DEFAULT_MAX_EVALUATIONS,
            tolerance: DEFAULT_TOLERANCE,
            probability_tolerance: PROBABILITY_TOLERANCE,
            bake,
            simplify: SimplifyOptions::default(),
        }
    }

    /// Checks every field; the message names it.
    pub fn validate(&self) -> Result<(), LodsError> {
        let bad = |what: &str| Err(LodsError::Settings(what.to_owned()));
        if self.distances.is_empty() {
            return bad("no target distances");
        }
        if self.distances.len() + 1 > facetlod_tables::MAX_LODS {
            return bad(&format!(
                "{} target distances: a table holds at most {} LODs (LOD 0 and {} more)",
                self.distances.len(),
                facetlod_tables::MAX_LODS,
                facetlod_tables::MAX_LODS - 1
            ));
        }
        if self.distances.iter().any(|d| !d.is_finite() || *d <= 1.0)
            || self.distances.windows(2).any(|w| w[1] <= w[0])
        {
            return bad(&format!(
                "target distances {:?} must be finite, > 1 bounding radius and strictly \
                 increasing",
                self.distances
            ));
        }
        if !(self.light.is_finite() && self.light > 0.0) {
            return bad(&format!("light level {} must be > 0", self.light));
        }
        if !(self.observer.is_finite() && self.observer > 0.0) {
            return bad(&format!("observer distance {} must be > 0", self.observer));
        }
        if !(self.threshold > 0.0 && self.threshold < 1.0) {
            return bad(&format!("threshold {} must be in (0, 1)", self.threshold));
        }
        if self.max_evaluations == 0 {
            return bad("max evaluations must be at least 1");
        }
        if !(self.tolerance > 0.0 && self.tolerance.is_finite()) {
            return bad(&format!("tolerance {} must be > 0", self.tolerance));
        }
        if !(0.0..1.0).contains(&self.probability_tolerance) {
            return bad(&format!(
                "probability tolerance {} must be in [0, 1)",
                self.probability_tolerance
            ));
        }
        Ok(())
    }

    /// The settings of the generated chain's table: [`Self::bake`] with the search's own cells
    /// (L, d and every `D_k`) added to its axes where missing, so that the table holds the
    /// values the search aimed at instead of an interpolation of them. Also the additions, in
    /// words (`"L = 100"`). An error when an axis would pass
    /// [`facetlod_tables::MAX_AXIS_LEN`] points.
    pub fn table_settings(&self) -> Result<(BakeSettings, Vec<String>), LodsError> {
        let mut s = self.bake.clone();
        let mut added = Vec::new();
        for (axis, name, values) in [
            (&mut s.lights, "L", vec![self.light]),
            (&mut s.observer_distances, "d", vec![self.observer]),
            (&mut s.camera_distances, "D", self.distances.clone()),
        ] {
            for v in values {
                // Equal to an axis point up to f32 rounding (the table stores f32) is on it.
                if !axis.iter().any(|&x| (x as f32) == (v as f32)) {
                    axis.push(v);
                    added.push(format!("{name} = {v}"));
                }
            }
            axis.sort_by(f64::total_cmp);
            if axis.len() > facetlod_tables::MAX_AXIS_LEN {
                return Err(LodsError::Settings(format!(
                    "the table's {name} axis would have {} points with the search's own; a \
                     table holds at most {}",
                    axis.len(),
                    facetlod_tables::MAX_AXIS_LEN
                )));
            }
        }
        Ok((s, added))
    }

    /// The bake settings of one evaluation: the one cell `(L, d, D)`.
    pub fn probe(&self, distance: f64) -> BakeSettings {
        BakeSettings {
            lights: vec![self.light],
            observer_distances: vec![self.observer],
            camera_distances: vec![distance],
            per_view: false,
            ..self.bake.clone()
        }
    }
}

/// Why LODs could not be generated.
#[derive(Debug, thiserror::Error)]
pub enum LodsError {
    /// A setting is out of range.
    #[error("lods: {0}")]
    Settings(String),
    /// LOD 0 cannot be used.
    #[error("lods: LOD 0 {name:?}: {reason}")]
    Model {
        /// The model's name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// Rendering or the metric failed.
    #[error(transparent)]
    Bake(#[from] BakeError),
}

/// One scored candidate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// The target triangle count asked of the simplifier.
    pub target: usize,
    /// The triangles it gave.
    pub triangles: usize,
    /// The probability of visibility at `(L, d, D_k)`, or a lower bound of it over τ.
    pub probability: f64,
    /// `probability` is a lower bound: the first views alone put the mean over τ, so the rest
    /// were not rendered.
    pub lower_bound: bool,
    /// The simplifier's rung.
    pub method: Method,
}

/// The search at one target distance.
#[derive(Clone, Debug)]
pub struct Step {
    /// The target distance `D_k`.
    pub distance: f64,
    /// The LOD found (the coarsest candidate with probability ≤ τ), or `None` when nothing
    /// coarser than the previous LOD met τ.
    pub lod: Option<Model>,
    /// Its evaluation (`None` with `lod`).
    pub chosen: Option<Evaluation>,
    /// Every candidate scored, in order.
    pub evaluations: Vec<Evaluation>,
    /// The previous LOD's triangles (the search's upper end).
    pub finer_triangles: usize,
    /// Wall time of the step (simplification and metric).
    pub seconds: f64,
}

/// The result of [`generate`].
#[derive(Clone, Debug)]
pub struct Generation {
    /// LOD 0 as given.
    pub lod0: Model,
    /// One step per target distance, in order.
    pub steps: Vec<Step>,
    /// The threshold searched for.
    pub threshold: f64,
    /// Wall time of the whole search.
    pub seconds: f64,
    /// Metric evaluations of steps [`Self::keep`] left out (they ran all the same).
    pub dropped_evaluations: usize,
}

impl Generation {
    /// The generated LODs 1.. (steps that found one), with their step.
    pub fn lods(&self) -> impl Iterator<Item = (&Model, &Step)> {
        self.steps
            .iter()
            .filter_map(|s| s.lod.as_ref().map(|m| (m, s)))
    }

    /// The chain LOD 0, LOD 1, … named `{stem}_LOD{k}`, ready for [`engine::bake_chain`].
    pub fn chain(&self, stem: &str) -> Chain {
        let mut lods = vec![self.lod0.clone()];
        lods.extend(self.lods().map(|(m, _)| m.clone()));
        let mut names = Vec::with_capacity(lods.len());
        for (k, m) in lods.iter_mut().enumerate() {
            m.name = format!("{stem}_LOD{k}");
            names.push(m.name.clone());
        }
        Chain {
            names,
            lods,
            reference: None,
            warnings: self.warnings(),
            notes: Vec::new(),
        }
    }

    /// The average triangles drawn over the camera distances `[near, far]` (uniform in ln D,
    /// `tune`'s definition) when each generated LOD is drawn from its target distance on: LOD 0
    /// before the first, LOD k on `[D_k, D_{k+1})`. `keep`: which generated LODs (indices into
    /// [`Self::lods`]) the chain keeps.
    pub fn average_triangles(&self, keep: &[usize], near: f64, far: f64) -> f64 {
        let lods: Vec<(f64, usize)> = self
            .lods()
            .map(|(m, s)| (s.distance, m.triangle_count()))
            .collect();
        let span = (far / near).ln();
        if span.is_nan() || span <= 0.0 {
            return self.lod0.triangle_count() as f64;
        }
        let mut switches: Vec<(f64, usize)> = keep
            .iter()
            .filter_map(|&i| lods.get(i).copied())
            .map(|(d, t)| (d.clamp(near, far), t))
            .collect();
        switches.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut total = 0.0;
        let (mut from, mut triangles) = (near, self.lod0.triangle_count());
        for (d, t) in switches {
            total += triangles as f64 * (d / from).ln();
            (from, triangles) = (d, t);
        }
        total += triangles as f64 * (far / from).ln();
        total / span
    }

    /// The chain with the fewest generated LODs whose [`Self::average_triangles`] over
    /// `[near, far]` is at most `budget` (ties: the lower average), as indices into
    /// [`Self::lods`] and that average; `None` when even every LOD together is over the budget.
    /// Each LOD still switches in only where it is invisible, so every switch stays under τ.
    pub fn cheapest_within(&self, budget: f64, near: f64, far: f64) -> Option<(Vec<usize>, f64)> {
        let n = self.lods().count().min(20);
        let mut best: Option<(Vec<usize>, f64)> = None;
        for mask in 0u32..(1 << n) {
            let keep: Vec<usize> = (0..n).filter(|i| mask >> i & 1 == 1).collect();
            let avg = self.average_triangles(&keep, near, far);
            if avg > budget {
                continue;
            }
            let better = best
                .as_ref()
                .is_none_or(|(k, a)| keep.len() < k.len() || (keep.len() == k.len() && avg < *a));
            if better {
                best = Some((keep, avg));
            }
        }
        best
    }

    /// The generation with only the generated LODs `keep` (indices into [`Self::lods`]); the
    /// other steps are left out.
    pub fn keep(&self, keep: &[usize]) -> Generation {
        let mut k = 0;
        let steps = self
            .steps
            .iter()
            .filter(|s| {
                if s.lod.is_none() {
                    return false;
                }
                k += 1;
                keep.contains(&(k - 1))
            })
            .cloned()
            .collect();
        let kept = Generation {
            steps,
            dropped_evaluations: 0,
            ..self.clone()
        };
        Generation {
            dropped_evaluations: self.evaluations() - kept.evaluations(),
            ..kept
        }
    }

    /// Total metric evaluations the search ran, those of steps [`Self::keep`] left out included.
    pub fn evaluations(&self) -> usize {
        self.steps
            .iter()
            .map(|s| s.evaluations.len())
            .sum::<usize>()
            + self.dropped_evaluations
    }

    /// One line per target distance whose search found no LOD: which LOD stays in use there.
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut kept = 0;
        for s in &self.steps {
            if s.lod.is_some() {
                kept += 1;
                continue;
            }
            out.push(unmet_warning(s, kept, self.threshold));
        }
        out
    }

    /// The report: one line per LOD (triangles, ratio, probability at its distance,
    /// evaluations, time) and the warnings.
    pub fn report_lines(&self) -> Vec<String> {
        let mut out = self.lod_lines();
        out.extend(self.warnings());
        out
    }

    /// [`Self::report_lines`] without the warnings: LOD 0's line, then one per generated LOD.
    pub fn lod_lines(&self) -> Vec<String> {
        let n0 = self.lod0.triangle_count().max(1);
        let mut out = vec![format!(
            "LOD 0: {} triangles (the model), reference",
            self.lod0.triangle_count()
        )];
        for (k, (m, s)) in self.lods().enumerate() {
            let e = s.chosen.unwrap_or(Evaluation {
                target: 0,
                triangles: m.triangle_count(),
                probability: f64::NAN,
                lower_bound: false,
                method: Method::Regular,
            });
            out.push(format!(
                "LOD {}: {} triangles ({:.4} of LOD 0, {}), P = {:.3} at D = {} (τ = {}), {} \
                 evaluations, {:.1} s",
                k + 1,
                m.triangle_count(),
                m.triangle_count() as f64 / n0 as f64,
                e.method.as_str(),
                e.probability,
                s.distance,
                self.threshold,
                s.evaluations.len(),
                s.seconds
            ));
        }
        out
    }
}

/// The warning of a step that found no LOD; `kept`: the LODs found before it (the one that
/// stays in use there).
fn unmet_warning(s: &Step, kept: usize, threshold: f64) -> String {
    let finest = s
        .evaluations
        .iter()
        .max_by_key(|e| e.triangles)
        .map(|e| {
            format!(
                " (the finest candidate tried, {} triangles, has P {} {:.3})",
                e.triangles,
                if e.lower_bound { ">" } else { "=" },
                e.probability
            )
        })
        .unwrap_or_default();
    format!(
        "D = {}: no simplification with fewer triangles than LOD {kept} ({}) has a probability \
         of visibility ≤ {threshold}{finest}; LOD {kept} stays in use there (no LOD was made for \
         this distance)",
        s.distance, s.finer_triangles
    )
}

/// Generates the LODs of `lod0` for `settings` with `jobs` threads (0 = one per core).
/// `recompute_normals`: LOD 0's normals were computed (SPEC §1), so each LOD's are computed
/// again on its geometry. `progress` gets one unit per evaluation (at most
/// `distances × max_evaluations`) and a note per LOD.
pub fn generate(
    lod0: &Model,
    recompute_normals: bool,
    settings: &LodsSettings,
    jobs: usize,
    progress: &dyn Progress,
) -> Result<Generation, LodsError> {
    settings.validate()?;
    if settings.bake.views.is_empty() {
        return Err(LodsError::Settings("no views".into()));
    }
    let model_error = |reason: String| LodsError::Model {
        name: lod0.name.clone(),
        reason,
    };
    lod0.check().map_err(|e| model_error(e.to_string()))?;
    if lod0.triangle_count() <= MIN_TRIANGLES {
        return Err(model_error(format!(
            "{} triangles: nothing to simplify",
            lod0.triangle_count()
        )));
    }
    engine::in_pool(jobs, || {
        let mut score = |candidate: &Model, distance: f64| -> Result<Scored, LodsError> {
            let chain = Chain {
                names: vec![
                    "LOD 0".into(),
                    format!("candidate {}", candidate.triangle_count()),
                ],
                lods: vec![lod0.clone(), candidate.clone()],
                reference: None,
                warnings: Vec::new(),
                notes: Vec::new(),
            };
            // A candidate certainly over τ stops after the views that prove it.
            let (values, lower_bound) = engine::probabilities_until(
                &lod0.name,
                &chain,
                &settings.probe(distance),
                Some(settings.threshold),
                &NoProgress,
            )?;
            // LOD fastest: the one cell's value of the candidate (LOD 1).
            Ok(Scored {
                probability: values.get(1).copied().unwrap_or(1.0),
                lower_bound,
            })
        };
        search_all(lod0, recompute_normals, settings, progress, &mut score)
    })?
}

/// A candidate's score.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Scored {
    probability: f64,
    /// `probability` is a lower bound above τ (the views scored sufficed to reject it).
    lower_bound: bool,
}

/// How a candidate is scored: its probability of visibility at camera distance `D`.
type Score<'a> = dyn FnMut(&Model, f64) -> Result<Scored, LodsError> + 'a;

fn search_all(
    lod0: &Model,
    recompute_normals: bool,
    settings: &LodsSettings,
    progress: &dyn Progress,
    score: &mut Score<'_>,
) -> Result<Generation, LodsError> {
    let start = Instant::now();
    let budget = (settings.distances.len() * settings.max_evaluations) as u64;
    progress.begin(&format!("lods {}", lod0.name), budget);
    let mut steps = Vec::with_capacity(settings.distances.len());
    let mut finer = lod0.triangle_count();
    let mut finer_probability = 0.0;
    let mut kept = 0;
    for (k, &distance) in settings.distances.iter().enumerate() {
        let at = At {
            distance,
            finer,
            finer_probability,
            previous_distance: steps
                .iter()
                .rev()
                .find(|s: &&Step| s.lod.is_some())
                .map(|s| s.distance),
            k,
        };
        let step = search(lod0, recompute_normals, settings, at, progress, score)?;
        // The evaluations a step did not need still count as done for the bar.
        progress.advance(
            (settings.max_evaluations - step.evaluations.len()) as u64,
            "",
        );
        match (&step.lod, &step.chosen) {
            (Some(m), Some(e)) => {
                // A success is progress, not a warning.
                progress.info(&format!(
                    "D = {distance}: {} triangles, P = {:.3} ({} evaluations)",
                    m.triangle_count(),
                    e.probability,
                    step.evaluations.len()
                ));
                finer = m.triangle_count();
                finer_probability = e.probability;
            }
            // The warning [`Generation::warnings`] gives again, in the same words.
            _ => progress.note(&unmet_warning(&step, kept, settings.threshold)),
        }
        kept += usize::from(step.lod.is_some());
        steps.push(step);
    }
    progress.end();
    Ok(Generation {
        lod0: lod0.clone(),
        steps,
        threshold: settings.threshold,
        seconds: start.elapsed().as_secs_f64(),
        dropped_evaluations: 0,
    })
}

/// A probability far enough from 0 and 1 for its logit to say where τ lies.
fn informative(p: f64) -> bool {
    (0.01..=0.99).contains(&p)
}

fn logit(p: f64) -> f64 {
    let p = p.clamp(1e-3, 1.0 - 1e-3);
    (p / (1.0 - p)).ln()
}

/// Where one distance's search starts: `D`, the previous LOD's triangles and probability (at its
/// own distance; 0 for LOD 0, the reference), the previous distance, and k − 1.
struct At {
    distance: f64,
    finer: usize,
    finer_probability: f64,
    previous_distance: Option<f64>,
    k: usize,
}

/// The search at one distance between [`MIN_TRIANGLES`] and the previous LOD's triangles
/// (exclusive): a bisection on ln T, with a regula-falsi step on logit P where both ends of the
/// bracket have been scored, that stops when the bracket is within the tolerance, when a
/// candidate meets τ within the probability tolerance, or after the evaluation budget.
fn search(
    lod0: &Model,
    recompute_normals: bool,
    settings: &LodsSettings,
    at: At,
    progress: &dyn Progress,
    score: &mut Score<'_>,
) -> Result<Step, LodsError> {
    let At {
        distance,
        finer,
        finer_probability,
        previous_distance: prior,
        k,
    } = at;
    let finer_probability = Some(finer_probability);
    let start = Instant::now();
    let mut evaluations: Vec<Evaluation> = Vec::new();
    // Scores by triangle count: two targets meshopt takes to one mesh are scored once.
    let mut scored: HashMap<usize, Scored> = HashMap::new();
    let mut best: Option<(Simplified, Evaluation)> = None;
    // The bracket in x = ln(target triangles): `hi` meets τ (the previous LOD), `lo` does not
    // (or is the floor), with their probabilities where scored.
    let (mut lo, mut hi) = ((MIN_TRIANGLES as f64).ln(), (finer as f64).ln());
    let (mut p_lo, mut p_hi) = (None::<f64>, finer_probability);
    let stop = (1.0 + settings.tolerance).ln();
    while evaluations.len() < settings.max_evaluations && hi - lo > stop {
        if best.as_ref().is_some_and(|(_, b)| {
            settings.threshold - b.probability <= settings.probability_tolerance
        }) {
            break;
        }
        let w = hi - lo;
        let mid = match (p_lo, p_hi, prior) {
            // Regula falsi on logit P against ln T, kept inside the bracket's middle 60 %.
            (Some(a), Some(b), _) if informative(a) && informative(b) => {
                let (ya, yb, yt) = (logit(a), logit(b), logit(settings.threshold));
                (lo + (ya - yt) / (ya - yb) * w).clamp(lo + 0.2 * w, hi - 0.2 * w)
            }
            // The first candidate below the previous LOD: the triangles an octave farther
            // needs if they scale as D^-PRIOR_EXPONENT.
            (None, _, Some(previous)) if evaluations.is_empty() => {
                (hi - PRIOR_EXPONENT * (distance / previous).ln()).clamp(lo + 0.1 * w, hi - 0.1 * w)
            }
            _ => 0.5 * (lo + hi),
        };
        let target = mid.exp().round() as usize;
        let sim = simplify_to(lod0, target, &settings.simplify, recompute_normals);
        let triangles = sim.model.triangle_count();
        if triangles >= finer {
            // Not coarser than the previous LOD: look lower.
            hi = mid;
            continue;
        }
        let Scored {
            probability,
            lower_bound,
        } = match scored.get(&triangles) {
            Some(&p) => p,
            None => {
                let p = score(&sim.model, distance)?;
                scored.insert(triangles, p);
                evaluations.push(Evaluation {
                    target,
                    triangles,
                    probability: p.probability,
                    lower_bound: p.lower_bound,
                    method: sim.method,
                });
                progress.advance(
                    1,
                    &format!(
                        "LOD {} (D = {distance}): {triangles} triangles, P {} {:.3}",
                        k + 1,
                        if p.lower_bound { ">" } else { "=" },
                        p.probability
                    ),
                );
                p
            }
        };
        if probability <= settings.threshold {
            if best.as_ref().is_none_or(|(_, b)| triangles < b.triangles) {
                let e = Evaluation {
                    target,
                    triangles,
                    probability,
                    lower_bound,
                    method: sim.method,
                };
                best = Some((sim, e));
            }
            hi = mid;
            p_hi = Some(probability);
        } else {
            lo = mid;
            // A lower bound says only "over τ": no regula-falsi step from it.
            p_lo = (!lower_bound).then_some(probability);
        }
    }
    let (lod, chosen) = match best {
        Some((s, e)) => (Some(s.model), Some(e)),
        None => (None, None),
    };
    Ok(Step {
        distance,
        lod,
        chosen,
        evaluations,
        finer_triangles: finer,
        seconds: start.elapsed().as_secs_f64(),
    })
}

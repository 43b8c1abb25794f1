//! Qu & Meyer §4, second application: the lowest texture contrast that hides an LOD's
//! faceting. The faceting signal tells which texture can mask it: they use Perlin noise, whose
//! frequency is easy to control, match its frequency to the signal's and predict the texture's
//! lower-bound contrast with a contrast-masking function (Watson 1987; SPEC §2.7: threshold
//! elevation `max(1, |c_m|)^0.7`).
//!
//! [`lower_bound`] does that for one LOD at one camera distance:
//! 1. renders the faceting signal over the views and measures its dominant spatial frequency
//!    and orientation ([`signal_spectrum`]: the peak of the CSF-weighted energy spectrum,
//!    refined by the energy centroid within a quarter octave of it);
//! 2. converts that frequency to the solid noise's frequency on the object
//!    (cycles per bounding radius at the distance, [`to_object`]);
//! 3. bisects on the noise contrast `a` for the lowest value whose probability, with masking on,
//!    is ≤ τ, and puts the closed-form prediction of the masking rule beside it ([`predict`]).
//!
//! Masking is per channel by default ([`MaskingModel::Channels`], the metric's `channels` stage:
//! a log-Gabor bank, masking by the masker's envelope within each channel, probability
//! summation across them), because the paper's premise is that masking is selective in
//! frequency and orientation. SPEC §2.7's single channel ([`MaskingModel::Pointwise`]) does not
//! mask a noise texture's faceting at all: it divides by the masker's filtered contrast at the
//! same pixel, whose zero crossings leave the facets fully visible. `docs/metric.md` ("Masking
//! by texture") shows both.
//!
//! ```no_run
//! use facetlod_bake::bake::{BakeSettings, Chain, NoProgress};
//! use facetlod_bake::hiding::{lower_bound, HidingSettings};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let chain: Chain = unimplemented!();
//! let settings = HidingSettings::new(6.0, BakeSettings::default()); // at D = 6 radii
//! let r = lower_bound(&chain, &settings, 0, &NoProgress)?;
//! println!("a* = {:?} at {:.2} cycles per radius", r.a_star, r.noise_frequency);
//! # Ok(()) }
//! ```

use crate::chain::Chain;
use crate::config::BakeSettings;
use crate::engine;
use crate::error::BakeError;
use crate::image::Image;
use crate::metric::spectrum::half_angle;
use crate::metric::{Csf, CsfParams, BAND_CENTRES_CPD, ORIENTATIONS};
use crate::progress::{NoProgress, Progress};
use crate::render::noise::PerlinTexture;
use crate::scene::Model;
use crate::score::Scorer;

/// Why [`lower_bound`] cannot answer.
#[derive(Debug, thiserror::Error)]
pub enum HidingError {
    /// Rendering, the metric or the chain.
    #[error(transparent)]
    Bake(#[from] BakeError),
    /// The LOD's faceting signal has no energy to match a noise to (the LOD renders like the
    /// reference at this distance).
    #[error(
        "the LOD's faceting signal at D = {distance} has no energy in any view: nothing to \
         match a noise to (give a frequency)"
    )]
    NoSignal {
        /// The camera distance.
        distance: f64,
    },
    /// A setting out of range.
    #[error("{name} = {value} is out of range: {rule}")]
    Invalid {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        rule: &'static str,
    },
}

pub use crate::metric::spectrum::{signal_spectrum, SignalSpectrum};

/// Which masking model [`lower_bound`] scores with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MaskingModel {
    /// The metric's channel decomposition (`metric::channels`; the default here).
    #[default]
    Channels,
    /// SPEC §2.7's single channel, pointwise.
    Pointwise,
}

/// What [`lower_bound`] searches.
#[derive(Clone, Debug)]
pub struct HidingSettings {
    /// Camera distance D (bounding radii).
    pub distance: f64,
    /// Light level L (cd/m²).
    pub light: f64,
    /// Observer distance d (m).
    pub observer: f64,
    /// Threshold τ.
    pub threshold: f64,
    /// The noise frequency in cycles per bounding radius; `None`: matched to the signal's.
    pub frequency: Option<f64>,
    /// Lattice seed.
    pub seed: u32,
    /// Anisotropic stretch of the noise (see [`PerlinTexture::stretch`]).
    pub stretch: [f32; 3],
    /// The search ends when the bracket on `a` is this narrow.
    pub tolerance: f64,
    /// The masking model.
    pub model: MaskingModel,
    /// Rendering and metric settings (views, projection, sampling, metric); masking is turned
    /// on and the grid replaced by the one cell.
    pub bake: BakeSettings,
}

impl HidingSettings {
    /// Defaults at distance `distance`: L = 100 cd/m², d = 0.6 m, τ = 0.25, matched frequency,
    /// isotropic noise, `a` to within 0.01, per-channel masking.
    pub fn new(distance: f64, bake: BakeSettings) -> Self {
        Self {
            distance,
            light: 100.0,
            observer: 0.6,
            threshold: 0.25,
            frequency: None,
            seed: 0,
            stretch: [0.0; 3],
            tolerance: 0.01,
            model: MaskingModel::Channels,
            bake,
        }
    }

    /// Checks the numbers (the bake settings are checked where they come from).
    pub fn validate(&self) -> Result<(), HidingError> {
        let check = |name, value: f64, ok: bool, rule| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(HidingError::Invalid { name, value, rule })
            }
        };
        check(
            "distance",
            self.distance,
            self.distance > 1.0,
            "> 1 bounding radius",
        )?;
        check("light", self.light, self.light > 0.0, "> 0 cd/m²")?;
        check("observer", self.observer, self.observer > 0.0, "> 0 m")?;
        check(
            "threshold",
            self.threshold,
            (0.0..1.0).contains(&self.threshold),
            "in [0, 1)",
        )?;
        check(
            "tolerance",
            self.tolerance,
            self.tolerance > 0.0 && self.tolerance <= 0.5,
            "in (0, 0.5]",
        )?;
        if let Some(f) = self.frequency {
            check("frequency", f, f > 0.0, "> 0 cycles per bounding radius")?;
        }
        Ok(())
    }

    /// The one-cell settings with masking on (in the model's form) and the noise at contrast
    /// `a` (none at `None`).
    pub fn probe(&self, frequency: f64, contrast: Option<f64>) -> BakeSettings {
        BakeSettings {
            lights: vec![self.light],
            observer_distances: vec![self.observer],
            camera_distances: vec![self.distance],
            masking: true,
            masking_channels: self.model == MaskingModel::Channels,
            per_view: false,
            texture: contrast.map(|a| PerlinTexture {
                frequency: frequency as f32,
                contrast: a as f32,
                seed: self.seed,
                stretch: self.stretch,
            }),
            ..self.bake.clone()
        }
    }
}

/// The result of [`lower_bound`].
#[derive(Clone, Debug)]
pub struct HidingResult {
    /// The faceting signal's spectrum per rendered view (`None` where it has no energy).
    pub per_view: Vec<(usize, Option<SignalSpectrum>)>,
    /// Energy-weighted over the views (frequency: geometric mean; orientation: doubled-angle
    /// mean in image coordinates).
    pub overall: SignalSpectrum,
    /// The noise frequency used, in cycles per bounding radius on the object.
    pub noise_frequency: f64,
    /// The signal's dominant frequency converted the same way (cycles per bounding radius).
    pub signal_frequency: f64,
    /// The object's radius in pixels and the pixels per degree of the conversion.
    pub radius_px: f64,
    /// Pixels per degree at the observer distance.
    pub pixels_per_degree: f64,
    /// Probability with masking on and no texture (a = 0).
    pub p0: f64,
    /// The lowest contrast with probability ≤ τ (to the tolerance), or `None` when even a = 1
    /// does not hide the faceting.
    pub a_star: Option<f64>,
    /// Probability at `a_star` (at a = 1 when `a_star` is `None`).
    pub p_star: f64,
    /// Every `(a, P)` evaluated, in order.
    pub evaluations: Vec<(f64, f64)>,
    /// The closed-form prediction of the masking rule (see [`predict`]), with `c1` the noise's
    /// threshold-unit contrast at a = 1 in the signal's channel, its median weighted by the
    /// signal's energy, in the view with the most signal. It assumes the whole signal sits at
    /// that contrast, so it is a first guess for the bisection, not a bound.
    pub predicted: Option<f64>,
}

/// The frequency in cycles per degree of `cycles_per_radius` on an object whose bounding
/// radius spans `radius_px` pixels, seen with `ppd` pixels per degree (the inverse of
/// [`to_object`]). On the object's silhouette-facing middle; foreshortening raises it elsewhere.
pub fn to_degrees(cycles_per_radius: f64, radius_px: f64, ppd: f64) -> f64 {
    cycles_per_radius * ppd / radius_px
}

/// Cycles per degree to cycles per bounding radius (the object's radius spans `radius_px`).
pub fn to_object(cycles_per_degree: f64, radius_px: f64, ppd: f64) -> f64 {
    cycles_per_degree * radius_px / ppd
}

/// The closed-form masking rule (SPEC §2.7 applied to the pooled response): with `p0` the
/// probability without the texture, the psychometric function `P = 1 − exp(−(R/α)^β)` gives
/// the response `R_0`; a masker of threshold-unit contrast `a · c1` divides it by
/// `max(1, a·c1)^e`, so `P ≤ τ` needs `a ≥ (R_0 / R_τ)^(1/e) / c1`. `c1`: the noise's contrast
/// in threshold units at a = 1 where the signal is (see [`HidingResult::predicted`]).
pub fn predict(p0: f64, threshold: f64, alpha: f64, beta: f64, c1: f64, exponent: f64) -> f64 {
    let response = |p: f64| alpha * (-(1.0 - p.clamp(0.0, 1.0 - 1e-12)).ln()).powf(1.0 / beta);
    let (r0, rt) = (response(p0), response(threshold));
    if r0 <= rt {
        return 0.0;
    }
    (r0 / rt).powf(1.0 / exponent) / c1.max(f64::MIN_POSITIVE)
}

/// The lowest noise contrast that hides LOD `chain.lods[1]`'s faceting against the reference
/// (LOD 0) at `settings`' cell, with `jobs` threads (0 = one per core).
pub fn lower_bound(
    chain: &Chain,
    settings: &HidingSettings,
    jobs: usize,
    progress: &dyn Progress,
) -> Result<HidingResult, HidingError> {
    settings.validate()?;
    engine::in_pool(jobs, || lower_bound_in_pool(chain, settings, progress))?
}

fn lower_bound_in_pool(
    chain: &Chain,
    settings: &HidingSettings,
    progress: &dyn Progress,
) -> Result<HidingResult, HidingError> {
    let s = &settings.bake;
    let ppd = s
        .viewing(settings.light, settings.observer)
        .pixels_per_degree();
    let (per_view, overall) = measure(chain, settings)?;
    let overall = overall.ok_or(HidingError::NoSignal {
        distance: settings.distance,
    })?;
    let radius_px = s.projection().projected_radius_px(settings.distance);
    let signal_frequency = to_object(overall.cycles_per_degree, radius_px, ppd);
    let noise_frequency = settings.frequency.unwrap_or(signal_frequency);
    let mut evaluations = Vec::new();
    let mut score = |a: Option<f64>| -> Result<f64, BakeError> {
        let probe = settings.probe(noise_frequency, a);
        let v = engine::probabilities("mask", chain, &probe, &NoProgress)?;
        let p = v.get(1).copied().unwrap_or(1.0);
        let a = a.unwrap_or(0.0);
        evaluations.push((a, p));
        progress.advance(1, &format!("a = {a:.4}: P = {p:.3}"));
        Ok(p)
    };
    progress.begin(
        "contrast",
        2 + (1.0 / settings.tolerance).log2().ceil() as u64,
    );
    let p0 = score(None)?;
    let tau = settings.threshold;
    let (a_star, p_star) = if p0 <= tau {
        (Some(0.0), p0)
    } else {
        let p1 = score(Some(1.0))?;
        if p1 > tau {
            (None, p1)
        } else {
            let (mut lo, mut hi, mut p_hi) = (0.0, 1.0, p1);
            while hi - lo > settings.tolerance {
                let mid = 0.5 * (lo + hi);
                let p = score(Some(mid))?;
                if p <= tau {
                    (hi, p_hi) = (mid, p);
                } else {
                    lo = mid;
                }
            }
            (Some(hi), p_hi)
        }
    };
    progress.end();
    let predicted =
        noise_contrast_at_signal(chain, settings, noise_frequency, &per_view, &overall)?.map(
            |c1| {
                predict(
                    p0,
                    tau,
                    s.alpha,
                    s.beta,
                    c1,
                    crate::metric::DEFAULT_MASKING_EXPONENT,
                )
            },
        );
    Ok(HidingResult {
        per_view,
        overall,
        noise_frequency,
        signal_frequency,
        radius_px,
        pixels_per_degree: ppd,
        p0,
        a_star,
        p_star,
        evaluations,
        predicted,
    })
}

/// The view whose faceting signal has the most energy (`None` when none has any).
pub fn strongest_view(per_view: &[(usize, Option<SignalSpectrum>)]) -> Option<usize> {
    per_view
        .iter()
        .filter_map(|(k, v)| v.map(|v| (*k, v.energy)))
        .max_by(|x, y| x.1.total_cmp(&y.1))
        .map(|(k, _)| k)
}

/// The reference and the LOD of a chain for [`lower_bound`] and [`pictures`].
fn pair(chain: &Chain) -> Result<(&Model, &Model), BakeError> {
    match (chain.reference(), chain.lods.get(1)) {
        (Some(r), Some(l)) => Ok((r, l)),
        _ => Err(BakeError::EmptyChain {
            name: "mask".into(),
        }),
    }
}

/// The faceting signal's spectrum in each view of the settings at the distance, and their
/// energy-weighted combination (step 1 of [`lower_bound`]): the difference of the renderer's
/// values inside either footprint, at the bake's base sampling.
#[allow(clippy::type_complexity)]
pub fn measure(
    chain: &Chain,
    settings: &HidingSettings,
) -> Result<(Vec<(usize, Option<SignalSpectrum>)>, Option<SignalSpectrum>), BakeError> {
    let (reference, lod) = pair(chain)?;
    let s = &settings.bake;
    let ppd = s
        .viewing(settings.light, settings.observer)
        .pixels_per_degree();
    let window = crate::camera::window_size(&s.projection(), settings.distance);
    let csf = Csf::new(&CsfParams {
        adaptation_luminance: settings.light,
        image_area_deg2: (window as f64 / ppd).powi(2),
        distance_m: settings.observer,
        eccentricity_deg: s.eccentricity,
    });
    let scorer = Scorer::pair("mask", reference, "LOD", lod, s)?;
    let mut per_view = Vec::with_capacity(s.views.len());
    for &k in &s.views {
        let cam = scorer.camera(k, settings.distance)?;
        let a = scorer.render(0, &cam)?;
        let b = scorer.render(1, &cam)?;
        let diff: Vec<f32> = a
            .value
            .data()
            .iter()
            .zip(b.value.data())
            .zip(a.coverage.data().iter().zip(b.coverage.data()))
            .map(|((&x, &y), (&ca, &cb))| if ca > 0.0 || cb > 0.0 { x - y } else { 0.0 })
            .collect();
        per_view.push((k, signal_spectrum(&diff, cam.window, ppd, &csf)));
    }
    let overall = combine(per_view.iter().filter_map(|(_, s)| *s));
    Ok((per_view, overall))
}

/// The energy-weighted combination of per-view spectra.
fn combine(views: impl Iterator<Item = SignalSpectrum>) -> Option<SignalSpectrum> {
    let (mut e, mut l, mut c2, mut s2) = (0.0, 0.0, 0.0, 0.0);
    for v in views {
        e += v.energy;
        l += v.energy * v.cycles_per_degree.ln();
        let t = 2.0 * v.orientation_deg.to_radians();
        c2 += v.energy * v.anisotropy * t.cos();
        s2 += v.energy * v.anisotropy * t.sin();
    }
    (e > 0.0).then(|| SignalSpectrum {
        cycles_per_degree: (l / e).exp(),
        orientation_deg: half_angle(s2, c2),
        anisotropy: c2.hypot(s2) / e,
        energy: e,
    })
}

/// The channel of the metric's bank nearest a frequency and orientation (band by log
/// distance, orientation on the 180° circle).
pub fn nearest_channel(cycles_per_degree: f64, orientation_deg: f64) -> usize {
    let band = (0..BAND_CENTRES_CPD.len())
        .min_by(|&a, &b| {
            let d = |i: usize| (cycles_per_degree / BAND_CENTRES_CPD[i]).ln().abs();
            d(a).total_cmp(&d(b))
        })
        .unwrap_or(0);
    let step = 180.0 / ORIENTATIONS as f64;
    let o = (orientation_deg.rem_euclid(180.0) / step).round() as usize % ORIENTATIONS;
    band * ORIENTATIONS + o
}

/// `c1` of [`predict`]: the masker's threshold-unit contrast `max(1, m)` with the noise at
/// a = 1, its median over the pixels weighted by the faceting signal's energy there (where the
/// facets are is where the masking counts), in the view whose signal has the most energy; per
/// channel, in the channel nearest the signal's dominant frequency and orientation.
fn noise_contrast_at_signal(
    chain: &Chain,
    settings: &HidingSettings,
    frequency: f64,
    per_view: &[(usize, Option<SignalSpectrum>)],
    signal: &SignalSpectrum,
) -> Result<Option<f64>, BakeError> {
    let (reference, lod) = pair(chain)?;
    let s = settings.probe(frequency, Some(1.0));
    let Some(k) = strongest_view(per_view) else {
        return Ok(None);
    };
    let scorer = Scorer::pair("mask", reference, "LOD", lod, &s)?;
    let cam = scorer.camera(k, settings.distance)?;
    let (r, l) = (scorer.render(0, &cam)?, scorer.render(1, &cam)?);
    let viewing = s.viewing(settings.light, settings.observer);
    let plan = scorer.plan(settings.distance, &[viewing], usize::MAX)?;
    let mut scratch = plan.scratch();
    let prepared = plan
        .prepare_reference(&r.value, &r.coverage, &mut scratch)
        .map_err(crate::score::metric_error("reference", settings.distance))?;
    let Some(map) = prepared.masking_map(0) else {
        return Ok(None);
    };
    let factors = match map.bank() {
        Some(_) => map.channel_factors(nearest_channel(
            signal.cycles_per_degree,
            signal.orientation_deg,
        )),
        None => Some(map.factors()),
    };
    let Some(f) = factors else {
        return Ok(None);
    };
    let exponent = crate::metric::DEFAULT_MASKING_EXPONENT as f32;
    // (contrast, weight = the signal's energy at the pixel), sorted by contrast.
    let mut c: Vec<(f32, f64)> = f
        .iter()
        .zip(r.value.data().iter().zip(l.value.data()))
        .map(|(&x, (&a, &b))| {
            let m = x.max(f32::MIN_POSITIVE).powf(-1.0 / exponent);
            (m, f64::from(a - b).powi(2))
        })
        .filter(|&(_, w)| w > 0.0)
        .collect();
    let total: f64 = c.iter().map(|p| p.1).sum();
    if total.is_nan() || total <= 0.0 {
        return Ok(None);
    }
    c.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut acc = 0.0;
    Ok(c.iter()
        .find(|p| {
            acc += p.1;
            acc >= 0.5 * total
        })
        .map(|p| f64::from(p.0)))
}

/// One view's pictures at one contrast, as the bake measures it (converged sampling, the
/// metric with masking in the settings' model).
#[derive(Clone, Debug)]
pub struct HidingPictures {
    /// The reference's value `v` (with the texture).
    pub reference: Image,
    /// The LOD's value `v`.
    pub lod: Image,
    /// The faceting signal `C`.
    pub signal: Image,
    /// The visibility map `P(x)`.
    pub visibility: Image,
    /// The pooled visibility map (its maximum is the view's `detect` value).
    pub pooled_visibility: Image,
    /// The view's probability under the settings' aggregator.
    pub probability: f64,
}

/// The pictures of view `view` with the noise at contrast `contrast` (`None`: no texture) at
/// frequency `frequency` (cycles per bounding radius).
pub fn pictures(
    chain: &Chain,
    settings: &HidingSettings,
    view: usize,
    frequency: f64,
    contrast: Option<f64>,
) -> Result<HidingPictures, BakeError> {
    let (reference, lod) = pair(chain)?;
    let s = settings.probe(frequency, contrast);
    let viewing = s.viewing(settings.light, settings.observer);
    let scored = Scorer::pair("mask", reference, "LOD", lod, &s)?.score(
        view,
        settings.distance,
        &[viewing],
        true,
    )?;
    let maps = scored.maps.expect("scored with maps");
    let lod = maps.lods.into_iter().next().expect("one LOD");
    let ev = lod.cells.into_iter().next().expect("one cell");
    Ok(HidingPictures {
        signal: lod.signal,
        probability: ev.probabilities.get(s.aggregator),
        reference: maps.reference.value,
        lod: lod.render.value,
        visibility: ev.visibility,
        pooled_visibility: ev.pooled_visibility,
    })
}

#[cfg(test)]
mod tests;

//! Camera paths with the runtime's answers along them, for checking an engine's LOD rule against
//! the runtime: an out-and-back walk and seeded random jumps, in world units, each frame with
//! [`Selector::select`] at τ and [`Hysteresis::select`] at (τ, margin). The engine checks
//! (`tests/engines/`, this module's tests) drive the engines' own code along them.

use facetlod_runtime::{Hysteresis, Query, Selector};

use super::SwitchPlan;

/// How a path moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PathKind {
    /// From inside the bounding sphere out past the table's far end, then back, in small steps.
    OutAndBack,
    /// Random distances over the same range (a camera cut or teleport every frame).
    Jumps,
}

/// One camera path and the runtime's LOD at each frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CameraPath {
    /// How it moves.
    pub kind: PathKind,
    /// World distance from the camera to the bounding-sphere centre, per frame.
    pub distance: Vec<f32>,
    /// [`Selector::select`] at τ.
    pub select: Vec<usize>,
    /// [`Hysteresis::select`] at (τ, margin), fresh state at frame 0.
    pub hysteresis: Vec<usize>,
}

/// Frames closer than this (relative) to a switch distance are left out: there the rounding of
/// a file's decimal text may fall either side.
pub const SWITCH_GAP: f32 = 1e-4;

/// An out-and-back path of `steps` frames each way and `jumps` random frames (seed `seed`) for
/// `plan` over `selector`'s table, in world units for the plan's radius (1 without one).
pub fn camera_paths(
    selector: &Selector<'_>,
    plan: &SwitchPlan,
    steps: usize,
    jumps: usize,
    seed: u64,
) -> Vec<CameraPath> {
    let r = plan.settings.radius.unwrap_or(1.0);
    let far = plan.camera_axis.last().copied().unwrap_or(2.0).max(2.0);
    let (near, far) = ((0.5 * r).ln(), (1.25 * far * r).ln());
    let switches: Vec<f32> = plan.levels[1..]
        .iter()
        .flat_map(|l| [r * l.begin, r * l.begin_hysteresis])
        .collect();
    let clear = |d: &f32| switches.iter().all(|&s| (d / s - 1.0).abs() >= SWITCH_GAP);
    let out: Vec<f32> = (0..steps)
        .map(|i| (near + (far - near) * i as f32 / (steps.max(2) - 1) as f32).exp())
        .filter(clear)
        .collect();
    let mut walk = out.clone();
    walk.extend(out.iter().rev());
    let mut state = seed.wrapping_mul(2) | 1;
    let mut unit = || {
        // xorshift64*: a seeded generator without a dependency.
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32 / (1u64 << 24) as f32
    };
    let jumps: Vec<f32> = (0..jumps)
        .map(|_| (near + (far - near) * unit()).exp())
        .filter(clear)
        .collect();
    [(PathKind::OutAndBack, walk), (PathKind::Jumps, jumps)]
        .into_iter()
        .map(|(kind, distance)| path(selector, plan, kind, distance))
        .collect()
}

/// The runtime's answers along `distance`.
fn path(
    selector: &Selector<'_>,
    plan: &SwitchPlan,
    kind: PathKind,
    distance: Vec<f32>,
) -> CameraPath {
    let s = &plan.settings;
    let projection = plan.projection(selector);
    let r = s.radius.unwrap_or(1.0);
    let mut state = Hysteresis::new();
    let (mut select, mut hysteresis) = (Vec::new(), Vec::new());
    for &d in &distance {
        let q = Query::new(
            s.light,
            s.observer,
            projection.reference_distance_world(d, r),
        );
        select.push(selector.select(&q, s.threshold).lod);
        hysteresis.push(state.select(selector, &q, s.threshold, s.margin).lod);
    }
    CameraPath {
        kind,
        distance,
        select,
        hysteresis,
    }
}

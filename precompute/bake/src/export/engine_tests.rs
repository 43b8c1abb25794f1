//! The engines' LOD rules, written from their sources, driven along the camera paths of
//! [`super::paths`] for a grid of thresholds and margins: exactly one LOD drawn per frame (Bevy:
//! one, or two adjacent ones cross-fading), never coarser than the runtime's `select`, equal to
//! it where the engine has no hysteresis, and equal to the runtime's `Hysteresis` on the
//! out-and-back path where the export kept the bands whole. three.js and Babylon.js also run
//! for real in `tests/engines/` (`.ci/run`).

use facetlod_runtime::Selector;
use serde_json::Value;

use super::paths::{camera_paths, CameraPath, PathKind};
use super::tests::{fixed_settings, fixed_table};
use super::*;

/// Every (τ, margin) of the grid, with the fixed table's plan.
fn grid() -> Vec<(Vec<u8>, SwitchPlan)> {
    let bytes = fixed_table();
    let mut out = Vec::new();
    for threshold in [0.05f32, 0.1, 0.25, 0.5] {
        for margin in [0.0f32, 0.05, 0.15, 0.2] {
            let selector = Selector::open(&bytes).unwrap();
            let settings = ExportSettings {
                threshold,
                margin,
                ..fixed_settings()
            };
            let plan = SwitchPlan::new(&selector, &settings).unwrap();
            out.push((bytes.clone(), plan));
        }
    }
    out
}

fn paths_of(bytes: &[u8], plan: &SwitchPlan) -> Vec<CameraPath> {
    camera_paths(&Selector::open(bytes).unwrap(), plan, 2500, 1500, 11)
}

/// The value after `key = ` in a `.tscn` node block (0 when absent: Godot's "disabled").
fn tscn_value(block: &str, key: &str) -> f32 {
    block
        .lines()
        .find_map(|l| {
            l.strip_prefix(key)?
                .trim()
                .strip_prefix('=')?
                .trim()
                .parse()
                .ok()
        })
        .unwrap_or(0.0)
}

/// Godot 4 `RendererSceneCull::_visibility_range_check` (servers/rendering/
/// renderer_scene_cull.cpp), fade mode disabled: offsets are `-begin_margin`/`+end_margin` for a
/// node visible in this viewport and the negated ones for a hidden node; hidden when
/// `range_end > 0 && dist > range_end + end_offset` or
/// `range_begin > 0 && dist < range_begin + begin_offset`. A new instance starts hidden
/// (`viewport_state` 0).
#[derive(Clone, Copy)]
struct GodotNode {
    begin: f32,
    begin_margin: f32,
    end: f32,
    end_margin: f32,
    visible: bool,
}

impl GodotNode {
    fn check(&mut self, dist: f32) {
        let (mut b, mut e) = (-self.begin_margin, self.end_margin);
        if !self.visible {
            (b, e) = (-b, -e);
        }
        self.visible = !((self.end > 0.0 && dist > self.end + e)
            || (self.begin > 0.0 && dist < self.begin + b));
    }
}

fn godot_nodes(plan: &SwitchPlan) -> Vec<GodotNode> {
    let text = render(Format::Godot, plan, "fixed").unwrap()[0]
        .text()
        .into_owned();
    // A complete scene: the header, a root without a parent, the LOD nodes under it.
    assert!(text.starts_with("[gd_scene format=3]\n"), "{text}");
    let blocks: Vec<&str> = text.split("\n[node ").skip(1).collect();
    assert!(blocks[0].starts_with("name=\"fixed\" type=\"Node3D\"]"));
    assert_eq!(blocks.len(), plan.levels.len() + 1);
    blocks[1..]
        .iter()
        .map(|b| {
            assert!(b.contains("type=\"MeshInstance3D\" parent=\".\"]"));
            GodotNode {
                begin: tscn_value(b, "visibility_range_begin "),
                begin_margin: tscn_value(b, "visibility_range_begin_margin "),
                end: tscn_value(b, "visibility_range_end "),
                end_margin: tscn_value(b, "visibility_range_end_margin "),
                visible: false,
            }
        })
        .collect()
}

/// The table LOD drawn: the one visible level, panicking on none or two.
fn one(plan: &SwitchPlan, visible: impl Iterator<Item = bool>, what: &str) -> usize {
    let on: Vec<usize> = visible
        .enumerate()
        .filter_map(|(k, v)| v.then_some(k))
        .collect();
    assert_eq!(on.len(), 1, "{what}: levels drawn {on:?}");
    plan.levels[on[0]].lod
}

#[test]
fn godot_draws_exactly_the_runtimes_lod_from_any_start() {
    for (bytes, plan) in grid() {
        let template = godot_nodes(&plan);
        for path in paths_of(&bytes, &plan) {
            let mut nodes = template.clone();
            for (i, &d) in path.distance.iter().enumerate() {
                nodes.iter_mut().for_each(|n| n.check(d));
                let what = format!("Godot, {:?} frame {i}, {d}", path.kind);
                let lod = one(&plan, nodes.iter().map(|n| n.visible), &what);
                assert_eq!(lod, path.select[i], "{what}");
                // Every start position: new instances (all hidden) placed at this distance.
                let mut fresh = template.clone();
                fresh.iter_mut().for_each(|n| n.check(d));
                assert_eq!(one(&plan, fresh.iter().map(|n| n.visible), &what), lod);
            }
        }
    }
}

/// three.js `LOD.update` (src/objects/LOD.js, r187): level 0 shown; for `i ≥ 1`, `levelDistance
/// = levels[i].distance`, lowered by `levelDistance * hysteresis` while `levels[i].object` is
/// visible; the level wins when `distance >= levelDistance`, else the loop stops; levels after
/// the winner are hidden. Objects start visible (`Object3D.visible = true`).
fn threejs_update(levels: &[(f64, f64)], visible: &mut [bool], distance: f64) -> usize {
    visible[0] = true;
    let mut i = 1;
    while i < levels.len() {
        let (d, h) = levels[i];
        let level_distance = if visible[i] { d - d * h } else { d };
        if distance >= level_distance {
            visible[i - 1] = false;
            visible[i] = true;
            i += 1;
        } else {
            break;
        }
    }
    visible[i..].iter_mut().for_each(|v| *v = false);
    i - 1
}

#[test]
fn threejs_never_skips_a_level_and_follows_the_runtimes_hysteresis() {
    let mut exact = 0;
    for (bytes, plan) in grid() {
        let j: Value = serde_json::from_str(&threejs::write(&plan, "fixed").unwrap()).unwrap();
        let levels: Vec<(f64, f64)> = j["levels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| {
                let f = |k: &str| l[k].as_f64().unwrap_or_else(|| panic!("{k} null: {l}"));
                (f("distance"), f("hysteresis"))
            })
            .collect();
        exact += usize::from(plan.clipped.is_empty());
        for path in paths_of(&bytes, &plan) {
            let mut visible = vec![true; levels.len()];
            let mut last = None;
            for (i, &d) in path.distance.iter().enumerate() {
                let k = threejs_update(&levels, &mut visible, f64::from(d));
                let what = format!(
                    "three.js τ {} m {}, {:?} frame {i}, {d}",
                    plan.settings.threshold, plan.settings.margin, path.kind
                );
                let lod = one(&plan, visible.iter().copied(), &what);
                assert_eq!(lod, plan.levels[k].lod);
                assert!(lod <= path.select[i], "{what}: coarser than select");
                if path.kind == PathKind::OutAndBack {
                    if let Some(prev) = last {
                        assert!(
                            k.abs_diff(prev) <= 1,
                            "{what}: skipped from level {prev} to {k}"
                        );
                    }
                    if plan.clipped.is_empty() {
                        assert_eq!(lod, path.hysteresis[i], "{what}");
                    }
                }
                last = Some(k);
            }
        }
    }
    assert!(exact >= 6, "only {exact} plans kept their bands whole");
}

/// Bevy's `VisibilityRange` (bevy_camera/src/visibility/range.rs): an entity is drawn for
/// `start_margin.start <= d < end_margin.end`, fading in across `start_margin` and out across
/// `end_margin` (a dithered cross-fade).
fn bevy_weight(start: [f64; 2], end: [f64; 2], d: f64) -> f64 {
    if d < start[0] || d >= end[1] {
        return 0.0;
    }
    let ramp = |a: f64, b: f64| {
        if b > a {
            ((d - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            1.0
        }
    };
    let fade_in = if d < start[1] {
        ramp(start[0], start[1])
    } else {
        1.0
    };
    let fade_out = if d >= end[0] {
        1.0 - ramp(end[0], end[1])
    } else {
        1.0
    };
    fade_in.min(fade_out)
}

#[test]
fn bevy_draws_one_lod_or_cross_fades_two_adjacent_ones() {
    for (bytes, plan) in grid() {
        let out = render(Format::Bevy, &plan, "fixed").unwrap();
        let j: Value = serde_json::from_slice(&out[1].bytes).unwrap();
        let pair = |v: &Value| {
            let f = |x: &Value| x.as_f64().unwrap_or(f64::INFINITY);
            [f(&v[0]), f(&v[1])]
        };
        let ranges: Vec<([f64; 2], [f64; 2])> = j["levels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| (pair(&l["start_margin"]), pair(&l["end_margin"])))
            .collect();
        for path in paths_of(&bytes, &plan) {
            for (i, &d) in path.distance.iter().enumerate() {
                let w: Vec<f64> = ranges
                    .iter()
                    .map(|&(s, e)| bevy_weight(s, e, f64::from(d)))
                    .collect();
                let on: Vec<usize> = (0..w.len()).filter(|&k| w[k] > 0.0).collect();
                let what = format!("Bevy {:?} frame {i}, {d}: weights {w:?}", path.kind);
                assert!(!on.is_empty() && on.len() <= 2, "{what}");
                if on.len() == 2 {
                    assert_eq!(on[1], on[0] + 1, "{what}");
                }
                // Total weight 1 (within f32 decimal rounding of the band ends).
                assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-4, "{what}");
                let coarsest = plan.levels[*on.last().unwrap()].lod;
                assert!(coarsest <= path.select[i], "{what}: coarser than select");
            }
        }
    }
}

#[test]
fn bands_are_finite_and_end_before_the_next_switch() {
    for (_, plan) in grid() {
        for (k, l) in plan.levels.iter().enumerate().skip(1) {
            assert!(l.begin_hysteresis.is_finite() && l.begin_hysteresis >= l.begin);
            // On the table's axis, where the cap is taken (the target camera's distances are a
            // monotone map of it, so the order holds there too).
            if let Some(next) = plan.levels.get(k + 1) {
                let mid = (l.begin_table * next.begin_table).sqrt();
                assert!(l.begin_hysteresis_table <= mid && l.begin_hysteresis < next.begin);
            }
        }
        // τ ≤ margin: never acceptable at τ − margin, so every band is cut, with a note each.
        if plan.settings.threshold <= plan.settings.margin && plan.levels.len() > 1 {
            assert!(!plan.clipped.is_empty());
            assert!(plan
                .notes(Format::Threejs)
                .iter()
                .any(|n| n.contains("cut")));
        }
    }
}

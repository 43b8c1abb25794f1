//! Unit tests of the renderer: traversal vs obvhs, sampling, shading rules, errors.

use std::sync::Arc;

use glam::{DVec3, Vec2, Vec3, Vec3A};

use super::analytic::{self, Sphere};
use super::*;
use crate::camera::{view_directions, Camera, Projection};
use crate::procedural;
use crate::scene::{Attribute, Bounds, Model, ModelError, Texture};

use crate::test_util::Rng;

fn camera_for(model: &Model, view: Vec3, d: f64) -> Camera {
    Camera::new(&Bounds::of_model(model), view, d, &Projection::default()).unwrap()
}

#[test]
fn packets_agree_with_obvhs_single_ray_traversal() {
    let mut rng = Rng(7);
    for model in [procedural::icosphere(3), procedural::cylinder(24, true)] {
        let r = Renderer::new(&model).unwrap();
        for view in view_directions().iter().step_by(5) {
            let cam = camera_for(&model, *view, 3.0);
            let o = Vec3A::from(cam.position);
            let mut p = packet::Packet::empty(o);
            let half = cam.window as f64 / 2.0;
            for lane in 0..packet::LANES {
                let (x, y) = (
                    (rng.next_f32() as f64 * 2.0 - 1.0) * half,
                    (rng.next_f32() as f64 * 2.0 - 1.0) * half,
                );
                p.set(lane, cam.ray_direction(x, y).into());
            }
            let mut out = [Hit::MISS; packet::LANES];
            packet::trace(&r, &p, &mut out);
            for (lane, h) in out.iter().enumerate() {
                let single = r.trace_single(o, p.dir(lane));
                // The packet test closes edge cracks (tolerance 1e-6): on these random rays
                // it must agree with obvhs on hit or miss.
                assert_eq!(
                    h.slot == u32::MAX,
                    single.slot == u32::MAX,
                    "{}",
                    model.name
                );
                if h.slot != u32::MAX {
                    // Same closest distance; the slot may differ only on an exact tie.
                    assert!((h.t - single.t).abs() <= 1e-5 * single.t.abs());
                    if h.slot != single.slot {
                        assert_eq!(h.t, single.t);
                    }
                }
            }
        }
    }
}

/// The refinement's per-pixel path (the triangles a pixel's frustum may reach, then each
/// packet against them only) must give every lane exactly the hit of the full traversal: the same
/// slot, `t` and barycentrics, bit for bit, for points anywhere in the pixel square, its
/// borders included, at near and far distances (where the gathering gives up past
/// `MAX_CANDIDATES` triangles and the traversal takes over).
/// Asserts that two packets' hits are the same, bit for bit, lane by lane; returns the hits.
fn same_hits(a: &[Hit; packet::LANES], b: &[Hit; packet::LANES], what: &str) -> usize {
    for (lane, (a, b)) in a.iter().zip(b).enumerate() {
        assert_eq!(
            (a.slot, a.t.to_bits(), a.u.to_bits(), a.v.to_bits()),
            (b.slot, b.t.to_bits(), b.u.to_bits(), b.v.to_bits()),
            "{what} lane {lane}"
        );
    }
    a.iter().filter(|h| h.slot != u32::MAX).count()
}

/// The packet's hits by the traversal and by the candidate list `candidates`.
fn traversal_and_candidates(
    r: &Renderer,
    candidates: &[packet::Candidate],
    p: &packet::Packet,
) -> ([Hit; packet::LANES], [Hit; packet::LANES]) {
    let (mut a, mut b) = ([Hit::MISS; packet::LANES], [Hit::MISS; packet::LANES]);
    packet::trace(r, p, &mut a);
    packet::trace_candidates(r, candidates, &packet::ScreenBounds::ALL, p, &mut b);
    (a, b)
}

/// The frame of `cam` with the default settings.
fn default_frame(cam: &Camera) -> Frame {
    let settings = RenderSettings::default();
    let light = light_direction(&settings, cam).unwrap();
    Frame::new(cam, &settings, light, 0)
}

/// A random pixel `(i, j)` of the window's upper middle quarter of rows below the centre (where
/// the silhouettes of the test objects pass), with its corner in image coordinates.
fn pixel_below_centre(ctx: &Frame, rng: &mut Rng) -> ((usize, usize), (f64, f64)) {
    let n = ctx.window;
    let i = (rng.next_u64() % n as u64) as usize;
    let j = n / 2 + (rng.next_u64() % (n as u64 / 4 + 1)) as usize;
    let j = j.min(n - 1);
    ((i, j), (i as f64 - ctx.half, j as f64 - ctx.half))
}

/// A packet of rays through the square `[x0, x0 + size] × [y0, y0 + size]`: lanes 0–7 on its
/// top and bottom borders (corners included), lanes 8–15 at random points inside. `size` is a
/// side, or `(width, height)` with [`border_and_inside_rect`].
fn border_and_inside(ctx: &Frame, corner: (f64, f64), size: f64, rng: &mut Rng) -> packet::Packet {
    border_and_inside_rect(ctx, corner, (size, size), rng)
}

/// [`border_and_inside`] for the rectangle `[x0, x0 + w] × [y0, y0 + h]`.
fn border_and_inside_rect(
    ctx: &Frame,
    (x0, y0): (f64, f64),
    (w, h): (f64, f64),
    rng: &mut Rng,
) -> packet::Packet {
    let mut p = packet::Packet::empty(ctx.origin);
    for lane in 0..packet::LANES {
        let (x, y) = if lane < 8 {
            ((lane % 4) as f64 / 3.0, (lane / 4) as f64)
        } else {
            (f64::from(rng.next_f32()), f64::from(rng.next_f32()))
        };
        p.set(lane, ctx.direction(x0 + x * w, y0 + y * h));
    }
    p
}

#[test]
fn a_tiles_candidates_give_each_pixels_hits_bit_for_bit() {
    // The refinement's tile path (one traversal per 4 × 4 tile, each pixel filtering the tile's
    // list) against each pixel's own gathering: the same closest hit, bit for bit, for points
    // on every pixel's border and inside it, where both gatherings complete.
    let mut rng = Rng(12);
    let (mut pixels, mut hits, mut tested, mut skipped) = (0, 0, 0, 0);
    let (mut listed, mut outside) = (0, 0);
    for model in [procedural::icosphere(5), procedural::cylinder(256, true)] {
        let r = Renderer::new(&model).unwrap();
        for view in view_directions().iter().step_by(5) {
            for d in [2.0, 6.0] {
                let cam = camera_for(&model, *view, d);
                let settings = RenderSettings::default();
                let light = light_direction(&settings, &cam).unwrap();
                let ctx = Frame::new(&cam, &settings, light, 0);
                let n = cam.window;
                for _ in 0..12 {
                    let (ti, tj) = (
                        (rng.next_u64() % (n as u64 / 4)) as usize,
                        (n / 8 + (rng.next_u64() % (n as u64 / 8)) as usize).min(n / 4 - 1),
                    );
                    let corner = |t: usize| (t * 4) as f64 - ctx.half;
                    let tile = ctx.square_frustum(corner(ti), corner(tj), 4.0);
                    let (mut slots, mut bounds) = (Vec::new(), Vec::new());
                    if !packet::tile_triangles(&r, &tile, &mut slots) {
                        continue;
                    }
                    let reach = |t: usize| corner(t).abs().max((corner(t) + 4.0).abs());
                    let (screen, reach) = (ctx.screen(), (reach(ti), reach(tj)));
                    packet::screen_bounds(&r, &screen, &slots, reach, &mut bounds);
                    let mut prepared = Vec::new();
                    packet::prepare(&r, ctx.origin, &slots, &mut prepared);
                    let everything = vec![packet::ScreenBounds::ALL; slots.len()];
                    for (i, j) in (0..16).map(|k| (ti * 4 + k % 4, tj * 4 + k / 4)) {
                        let (px, py) = (i as f64 - ctx.half, j as f64 - ctx.half);
                        let f = ctx.pixel_frustum(px, py);
                        let (mut own, mut from_tile, mut unbounded) =
                            (Vec::new(), Vec::new(), Vec::new());
                        let tile = (&prepared[..], &bounds[..]);
                        let complete = packet::pixel_triangles_in(
                            &f,
                            (&prepared, &everything),
                            (px, py),
                            &mut unbounded,
                        );
                        // The screen bounds only skip what the plane test culls: the same list.
                        assert_eq!(
                            packet::pixel_triangles_in(&f, tile, (px, py), &mut from_tile),
                            complete
                        );
                        let entries = |c: &[packet::Candidate]| {
                            c.iter().map(|c| (c.tenter, c.slot)).collect::<Vec<_>>()
                        };
                        assert_eq!(
                            entries(&from_tile),
                            entries(&unbounded),
                            "{} D {d} pixel ({i}, {j})",
                            model.name
                        );
                        tested += slots.len();
                        skipped += slots.len()
                            - bounds
                                .iter()
                                .filter(|b| b.meets(px as f32, py as f32))
                                .count();
                        if !(packet::pixel_triangles(&r, &f, &mut own) && complete) {
                            continue;
                        }
                        pixels += 1;
                        let p = border_and_inside(&ctx, (px, py), 1.0, &mut rng);
                        let (mut a, mut b) =
                            ([Hit::MISS; packet::LANES], [Hit::MISS; packet::LANES]);
                        let all = packet::ScreenBounds::ALL;
                        packet::trace_candidates(&r, &own, &all, &p, &mut a);
                        packet::trace_candidates(&r, &from_tile, &all, &p, &mut b);
                        let what = format!("{} D {d} pixel ({i}, {j})", model.name);
                        hits += same_hits(&a, &b, &what);
                        // A packet inside one cell of the pixel (the refinement's cuts: 2 × 2,
                        // 4 × 2, 4 × 4), its border included, against the list filtered by the
                        // cell's rectangle (widened by 1e-3 px, as `PixelPoints::cell_rect`).
                        for (nx, ny) in [(2u32, 2u32), (4, 2), (4, 4)] {
                            let (cx, cy) = (rng.next_u64() % nx as u64, rng.next_u64() % ny as u64);
                            let (w, h) = (1.0 / f64::from(nx), 1.0 / f64::from(ny));
                            let (x0, y0) = (px + cx as f64 * w, py + cy as f64 * h);
                            let p = border_and_inside_rect(&ctx, (x0, y0), (w, h), &mut rng);
                            let within = packet::ScreenBounds::rect(
                                [(x0 - 1e-3) as f32, (x0 + w + 1e-3) as f32],
                                [(y0 - 1e-3) as f32, (y0 + h + 1e-3) as f32],
                            );
                            packet::trace_candidates(&r, &from_tile, &all, &p, &mut a);
                            packet::trace_candidates(&r, &from_tile, &within, &p, &mut b);
                            hits += same_hits(&a, &b, &format!("{what} cell {cx}, {cy}"));
                            listed += from_tile.len();
                            outside += from_tile
                                .iter()
                                .filter(|c| !c.bounds.overlaps(&within))
                                .count();
                        }
                    }
                }
            }
        }
    }
    assert!(pixels > 500 && hits > 2_000, "{pixels} pixels, {hits} hits");
    // The equality above is not vacuous: the bounds skip part of the tiles' triangles (18 %
    // here, where the triangles span several pixels; 85 % of the bunny's at D = 40).
    assert!(skipped * 10 > tested, "skipped {skipped} of {tested}");
    // Likewise the cells' rectangles skip part of the pixels' lists (6.6 % here, where most
    // triangles are larger than a pixel).
    assert!(outside * 30 > listed, "outside {outside} of {listed}");
}

#[test]
fn pixel_candidates_give_the_traversals_hits_bit_for_bit() {
    let mut rng = Rng(11);
    let (mut gathered, mut given_up, mut hits) = (0, 0, 0);
    for model in [
        procedural::icosphere(5),
        procedural::cylinder(256, true),
        procedural::uv_sphere(40, 80),
    ] {
        let r = Renderer::new(&model).unwrap();
        for (vi, view) in view_directions().iter().enumerate().step_by(3) {
            // At D = 256 a pixel of the icosphere reaches more than MAX_CANDIDATES triangles.
            for d in [2.0, 6.0, 64.0, 256.0] {
                let ctx = default_frame(&camera_for(&model, *view, d));
                for _ in 0..40 {
                    // Mostly pixels near the silhouette, where the refinement runs.
                    let ((i, j), (px, py)) = pixel_below_centre(&ctx, &mut rng);
                    let mut candidates = Vec::new();
                    let frustum = ctx.pixel_frustum(px, py);
                    if !packet::pixel_triangles(&r, &frustum, &mut candidates) {
                        given_up += 1;
                        continue;
                    }
                    gathered += 1;
                    for k in 0..4 {
                        let mut p = packet::Packet::empty(ctx.origin);
                        for lane in 0..packet::LANES {
                            // The first packet holds the square's corners and border points.
                            let (x, y) = if k == 0 {
                                ((lane % 4) as f64 / 3.0, (lane / 4) as f64 / 3.0)
                            } else {
                                (f64::from(rng.next_f32()), f64::from(rng.next_f32()))
                            };
                            p.set(lane, ctx.direction(px + x, py + y));
                        }
                        let (a, b) = traversal_and_candidates(&r, &candidates, &p);
                        let what = format!("{} view {vi} D {d} pixel ({i}, {j})", model.name);
                        hits += same_hits(&a, &b, &what);
                    }
                }
            }
        }
    }
    // Both paths of the refinement were exercised, on hits and misses.
    assert!(
        gathered > 500 && given_up > 10 && hits > 5_000,
        "{gathered} {given_up} {hits}"
    );
}

/// The AVX2 twins of the packet kernels (eight lanes per group, chosen at run time) give every
/// lane the portable kernels' hit (four lanes per group), bit for bit: full traversals and
/// candidate lists, on hits, misses, edges and ties, near and far.
#[test]
fn the_avx2_kernels_are_the_portable_ones_bit_for_bit() {
    #[cfg(target_arch = "x86_64")]
    if !std::arch::is_x86_feature_detected!("avx2") {
        eprintln!("note: no AVX2 on this CPU; the kernels' twins are the same code here");
    }
    let mut rng = Rng(23);
    let (mut traced, mut listed) = (0, 0);
    for model in [procedural::icosphere(5), procedural::cylinder(256, true)] {
        let r = Renderer::new(&model).unwrap();
        for (vi, view) in view_directions().iter().enumerate().step_by(4) {
            for d in [2.0, 6.0, 64.0] {
                let ctx = default_frame(&camera_for(&model, *view, d));
                for _ in 0..30 {
                    let ((i, j), (px, py)) = pixel_below_centre(&ctx, &mut rng);
                    let what = format!("{} view {vi} D {d} pixel ({i}, {j})", model.name);
                    // A packet over a few pixels (a base packet) and one inside the pixel.
                    for size in [3.0, 1.0] {
                        let p = border_and_inside(&ctx, (px, py), size, &mut rng);
                        let (mut a, mut b) =
                            ([Hit::MISS; packet::LANES], [Hit::MISS; packet::LANES]);
                        packet::trace(&r, &p, &mut a);
                        packet::trace_in::<glam::Vec4>((), &r, &p, &mut b);
                        traced += same_hits(&a, &b, &what);
                    }
                    let mut candidates = Vec::new();
                    if packet::pixel_triangles(&r, &ctx.pixel_frustum(px, py), &mut candidates) {
                        let p = border_and_inside(&ctx, (px, py), 1.0, &mut rng);
                        let (mut a, mut b) =
                            ([Hit::MISS; packet::LANES], [Hit::MISS; packet::LANES]);
                        packet::trace_candidates(
                            &r,
                            &candidates,
                            &packet::ScreenBounds::ALL,
                            &p,
                            &mut a,
                        );
                        packet::trace_candidates_in::<glam::Vec4>(
                            (),
                            &r,
                            &candidates,
                            &packet::ScreenBounds::ALL,
                            &p,
                            &mut b,
                        );
                        listed += same_hits(&a, &b, &what);
                    }
                }
            }
        }
    }
    assert!(traced > 2_000 && listed > 1_000, "{traced} {listed}");
}

#[test]
fn barycentrics_weight_vertices_one_and_two() {
    let model = procedural::icosphere(1);
    let r = Renderer::new(&model).unwrap();
    let cam = camera_for(&model, Vec3::new(0.3, 0.2, 1.0), 4.0);
    let o = Vec3A::from(cam.position);
    let mut p = packet::Packet::empty(o);
    for lane in 0..packet::LANES {
        let x = (lane % 4) as f64 * 20.0 - 30.0;
        let y = (lane / 4) as f64 * 20.0 - 30.0;
        p.set(lane, cam.ray_direction(x, y).into());
    }
    let mut out = [Hit::MISS; packet::LANES];
    packet::trace(&r, &p, &mut out);
    for (lane, h) in out.iter().enumerate() {
        assert_ne!(h.slot, u32::MAX);
        let t = model.triangles[r.source_triangle(h.slot as usize).unwrap() as usize];
        let [p0, p1, p2] = t.map(|i| model.positions[i as usize]);
        let bary = (1.0 - h.u - h.v) * p0 + h.u * p1 + h.v * p2;
        let along = Vec3::from(o) + h.t * Vec3::from(p.dir(lane));
        assert!(bary.distance(along) < 1e-5, "{bary} vs {along}");
    }
}

#[test]
fn coverage_of_a_sphere_is_its_projected_disc() {
    // The silhouette of a sphere seen from D radii projects to a circle of radius r_px
    // (SPEC §1), so the coverage sums to π·r_px². A 64 × 128 UV sphere is inscribed in the
    // unit sphere: its silhouette radius is smaller by at most 1 − cos(π/128) (≈ 3e-4), area
    // by twice that; the ±0.3 % tolerance adds the pixel-boundary sampling error
    // (≈ perimeter / (area · s · N) ≈ 0.1 % at s = 2, r_px = 118).
    let model = procedural::uv_sphere(64, 128);
    let r = Renderer::new(&model).unwrap();
    let d = 8.0;
    let cam = camera_for(&model, Vec3::new(0.2, 0.9, 0.4), d);
    let out = r.render(&cam, &RenderSettings::default()).unwrap();
    let covered: f64 = out.coverage.data().iter().map(|&c| f64::from(c)).sum();
    let r_px = Projection::default().projected_radius_px(d);
    let disc = std::f64::consts::PI * r_px * r_px;
    assert!((covered / disc - 1.0).abs() < 3e-3, "{covered} vs {disc}");
    assert_eq!(out.rays, (cam.window * cam.window * 4) as u64);
    assert_eq!(out.hits as f64, covered * 4.0);
    // Corners are background.
    assert_eq!(out.value.get(0, 0), Some(0.18));
    assert_eq!(out.coverage.get(0, 0), Some(0.0));
}

#[test]
fn phong_sphere_matches_analytic_lambert_away_from_the_silhouette() {
    // Paper check (Qu & Meyer §2.3: Phong shading "almost equivalent to the ideal signal").
    // Away from the silhouette (exact normal within 60° of the view ray) the Phong render of a
    // 48 × 96 UV sphere is compared with the exact sphere at the same samples. Errors come
    // from (a) hitting the inscribed facet instead of the sphere, a radial offset up to
    // 1 − cos(π/96) ≈ 5e-4 that moves the hit point sideways by at most that × tan 60°, and
    // (b) interpolating normals across a facet of angular size h = π/48, error ≈ h²/8 ≈ 5e-4
    // rad; both change n·l by ≲ 1e-3. We allow 3e-3 max and 5e-4 mean (measured: see
    // docs/rendering.md).
    let model = procedural::uv_sphere(48, 96);
    let r = Renderer::new(&model).unwrap();
    let settings = RenderSettings {
        light: Light::Object([0.3, 0.8, 0.5]),
        ..RenderSettings::default()
    };
    let cam = camera_for(&model, Vec3::new(1.0, 0.4, 0.7), 6.0);
    let n = cam.window;
    let got = r.render(&cam, &settings).unwrap();
    let sphere = Sphere {
        center: DVec3::ZERO,
        radius: 1.0,
    };
    let want = analytic::render(&sphere, &cam, &settings, 0..n, 0..n).unwrap();
    let (mut max_err, mut sum, mut count) = (0.0f32, 0.0f64, 0usize);
    let o = cam.position.as_dvec3();
    for j in 0..n {
        for i in 0..n {
            let x = i as f64 + 0.5 - n as f64 / 2.0;
            let y = j as f64 + 0.5 - n as f64 / 2.0;
            let d = cam.ray_direction(x, y).as_dvec3().normalize();
            use analytic::Surface;
            let Some((_, nrm)) = sphere.hit(o, d) else {
                continue;
            };
            if -nrm.dot(d) < 0.5 || got.coverage.get(i, j) != Some(1.0) {
                continue;
            }
            let e = (got.value.get(i, j).unwrap() - want.value.get(i, j).unwrap()).abs();
            max_err = max_err.max(e);
            sum += f64::from(e);
            count += 1;
        }
    }
    let mean = sum / count as f64;
    assert!(count > 10_000);
    assert!(max_err < 3e-3 && mean < 5e-4, "max {max_err}, mean {mean}");
}

/// The base render by bins ([`raster`]) is, bit for bit, the render that tests every sample
/// against every triangle (the bounds, and the edges of the wider triangles, only skip
/// samples a triangle cannot be hit at: both fixtures have triangles with edges), and on these
/// models, views and distances also the traversal's (which can differ only where a hit within
/// the edge tolerance lies outside its leaf box); `s` = 3 takes the path that keeps samples.
#[test]
fn bins_give_every_triangles_hits_and_the_traversals_images() {
    let region = |r: &Renderer, cam: &Camera, s: &RenderSettings, v: Visibility| {
        let n = cam.window;
        r.render_region_with(cam, s, 0..n, 0..n, Some(v)).unwrap()
    };
    let mut hits = 0;
    for (model, distances) in [
        (procedural::icosphere(2), &[2.0, 5.0][..]),
        (procedural::cylinder(24, true), &[2.0, 5.0][..]),
    ] {
        let r = Renderer::new(&model).unwrap();
        for (vi, view) in view_directions().iter().enumerate().step_by(5) {
            for &d in distances {
                let mut cam = camera_for(&model, *view, d);
                // Small windows keep the every-triangle render quick in a debug build.
                cam.window = cam.window.min(48);
                for samples_per_axis in [1, 2, 3] {
                    let s = RenderSettings {
                        samples_per_axis,
                        ..RenderSettings::default()
                    };
                    let bins = region(&r, &cam, &s, Visibility::Bins);
                    let what = format!("{} view {vi} D {d} s {samples_per_axis}", model.name);
                    assert_eq!(bins, region(&r, &cam, &s, Visibility::Everything), "{what}");
                    assert_eq!(bins, region(&r, &cam, &s, Visibility::Traverse), "{what}");
                    hits += bins.hits;
                }
            }
        }
    }
    // Larger models and windows against the traversal only.
    for model in [procedural::icosphere(5), procedural::uv_sphere(40, 80)] {
        let r = Renderer::new(&model).unwrap();
        for view in view_directions().iter().step_by(7) {
            for d in [2.0, 3.0, 8.0] {
                let cam = camera_for(&model, *view, d);
                let s = RenderSettings::default();
                let bins = region(&r, &cam, &s, Visibility::Bins);
                assert_eq!(bins, region(&r, &cam, &s, Visibility::Traverse));
                hits += bins.hits;
            }
        }
    }
    assert!(hits > 1_000_000, "{hits}");
}

#[test]
fn results_do_not_depend_on_the_thread_count_or_the_region() {
    let model = procedural::icosphere(3);
    let r = Renderer::new(&model).unwrap();
    let cam = camera_for(&model, view_directions()[3], 12.0);
    let settings = RenderSettings {
        shading: Shading::Flat,
        samples_per_axis: 3,
        ..RenderSettings::default()
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| r.render(&cam, &settings).unwrap())
    };
    let one = run(1);
    let two = run(2);
    let three = run(3);
    assert_eq!(one, two);
    assert_eq!(one, three);
    // A region is the same pixels as the full window.
    let n = cam.window;
    for v in [Visibility::Bins, Visibility::Traverse] {
        let part = r
            .render_region_with(&cam, &settings, 5..n - 7, 9..n - 3, Some(v))
            .unwrap();
        for j in 0..part.value.height() {
            for i in 0..part.value.width() {
                assert_eq!(part.value.get(i, j), one.value.get(i + 5, j + 9));
                assert_eq!(part.coverage.get(i, j), one.coverage.get(i + 5, j + 9));
            }
        }
    }
}

fn single_triangle() -> Model {
    Model {
        name: "tri".into(),
        positions: vec![
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ],
        normals: vec![Vec3::Z; 3],
        uvs: vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.5, 1.0),
        ],
        triangles: vec![[0, 1, 2]],
        ..Model::default()
    }
}

#[test]
fn faces_are_two_sided_and_lights_follow_their_frames() {
    let m = single_triangle();
    let r = Renderer::new(&m).unwrap();
    let b = Bounds::of_model(&m);
    let p = Projection::default();
    let light = Light::Object([0.0, 0.6, 0.8]);
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        let settings = RenderSettings {
            shading,
            light,
            samples_per_axis: 1,
            ambient: 0.1,
            ..RenderSettings::default()
        };
        let front = Camera::new(&b, Vec3::Z, 20.0, &p).unwrap();
        let back = Camera::new(&b, -Vec3::Z, 20.0, &p).unwrap();
        let c = front.window / 2;
        let vf = r
            .render(&front, &settings)
            .unwrap()
            .value
            .get(c, c)
            .unwrap();
        let vb = r.render(&back, &settings).unwrap().value.get(c, c).unwrap();
        // Front: n = +Z, n·l = 0.8. Back: the normal is flipped to −Z, n·l = −0.8 → 0.
        assert!((vf - 0.9).abs() < 1e-6, "{shading:?}: {vf}");
        assert!((vb - 0.1).abs() < 1e-6, "{shading:?}: {vb}");
        // The headlight lights both sides fully; so does its camera-space spelling.
        for light in [Light::Headlight, Light::Camera([0.0, 0.0, 2.0])] {
            let s = RenderSettings { light, ..settings };
            for cam in [&front, &back] {
                let v = r.render(cam, &s).unwrap().value.get(c, c).unwrap();
                assert!((v - 1.1).abs() < 1e-5, "{shading:?} {light:?}: {v}");
            }
        }
    }
    // A zero light vector is an error, not a NaN image.
    let bad = RenderSettings {
        light: Light::Object([0.0; 3]),
        ..RenderSettings::default()
    };
    let cam = Camera::new(&b, Vec3::Z, 20.0, &p).unwrap();
    assert!(matches!(
        r.render(&cam, &bad),
        Err(RenderError::BadLight { .. })
    ));
    let bad = RenderSettings {
        samples_per_axis: 0,
        ..RenderSettings::default()
    };
    assert!(r.render(&cam, &bad).is_err());
}

#[test]
fn textures_multiply_the_base_luminance_bilinearly() {
    // In a render, a = base luminance × texture(uv).
    let mut m = single_triangle();
    m.materials = vec![Material {
        base_luminance: 0.5,
        texture: Some(Arc::new(Texture::new(2, 1, vec![0.4, 0.8]))),
    }];
    let r = Renderer::new(&m).unwrap();
    let cam = Camera::new(&Bounds::of_model(&m), Vec3::Z, 20.0, &Projection::default()).unwrap();
    let c = cam.window / 2;
    let v = r
        .render(&cam, &RenderSettings::default())
        .unwrap()
        .value
        .get(c, c)
        .unwrap();
    // The centre pixel's samples sit at uv ≈ (0.5, 0.5): midway between the two texel
    // centres (u = 0.25, 0.75), so the texture term is 0.6 and a = 0.5 × 0.6. (Their centroid
    // is half a pixel, 0.015 object units, right of the principal point: u = (1 + x)/2 on this
    // triangle moves by 0.008, the texture term by 0.006, v by 0.003; hence 5e-3.)
    assert!((v - 0.3).abs() < 5e-3, "{v}");
}

#[test]
fn bad_models_are_errors_naming_the_part() {
    let good = single_triangle();
    let mut m = good.clone();
    m.triangles[0][2] = 7;
    let e = Renderer::new(&m).err().unwrap();
    assert!(matches!(
        e,
        RenderError::Model {
            source: ModelError::IndexOutOfRange { index: 7, .. },
            ..
        }
    ));
    assert!(e.to_string().contains("'tri'"));
    let mut m = good.clone();
    m.positions[1].y = f32::NAN;
    assert!(matches!(
        Renderer::new(&m),
        Err(RenderError::Model {
            source: ModelError::NonFinite { vertex: 1, .. },
            ..
        })
    ));
    let mut m = good.clone();
    m.normals.pop();
    assert!(matches!(
        Renderer::new(&m),
        Err(RenderError::Model {
            source: ModelError::AttributeLength {
                attribute: Attribute::Normals,
                ..
            },
            ..
        })
    ));
    let mut m = good.clone();
    m.triangle_materials = vec![3];
    assert!(matches!(
        Renderer::new(&m),
        Err(RenderError::Model {
            source: ModelError::MaterialOutOfRange { material: 3, .. },
            ..
        })
    ));
    let mut m = good.clone();
    m.positions[2] = m.positions[0];
    assert!(matches!(
        Renderer::new(&m),
        Err(RenderError::NoTriangles { dropped: 1, .. })
    ));
    let mut m = good.clone();
    m.materials = vec![Material {
        base_luminance: 1.0,
        texture: Some(Arc::new(Texture::new(2, 2, vec![1.0]))),
    }];
    assert!(matches!(
        Renderer::new(&m),
        Err(RenderError::BadTexture { .. })
    ));
    // Degenerate triangles are dropped and counted, the rest render.
    let mut m = good;
    m.triangles.push([0, 0, 1]);
    let r = Renderer::new(&m).unwrap();
    assert_eq!((r.triangle_count(), r.dropped_triangles()), (1, 1));
}

#[test]
fn settings_errors_say_what_they_said_as_strings() {
    // The typed variants replaced `Settings(String)`; their messages are the old strings.
    let old = |s: String| format!("render settings: {s}");
    let light = Light::Object([0.0; 3]);
    let cases = [
        (
            RenderError::BadLight { light },
            old(format!(
                "light direction {light:?} must be finite and non-zero"
            )),
        ),
        (
            RenderError::SamplesOutOfRange {
                samples: 65,
                max: MAX_SAMPLES_PER_AXIS,
            },
            old(format!(
                "samples_per_axis = {} must be in 1..={MAX_SAMPLES_PER_AXIS}",
                65
            )),
        ),
        (
            RenderError::NonFiniteShading {
                background: f32::NAN,
                ambient: 0.5,
            },
            old(format!(
                "background ({}) and ambient ({}) must be finite",
                f32::NAN,
                0.5f32
            )),
        ),
        (
            RenderError::NonFiniteLuminance {
                model: "tri".into(),
                material: 2,
            },
            old(format!(
                "model '{}': material {} has a non-finite base luminance",
                "tri", 2
            )),
        ),
        (
            RenderError::EdgeSamplesOutOfRange {
                samples: 0,
                max: MAX_EDGE_SAMPLES,
            },
            old(format!(
                "edge samples = {} must be in 1..={MAX_EDGE_SAMPLES}",
                0
            )),
        ),
        (
            RenderError::RenderSizeMismatch {
                width: 3,
                height: 4,
                window: 5,
            },
            old(format!(
                "refinement of a {}×{} render with a {n}×{n} camera window",
                3,
                4,
                n = 5
            )),
        ),
        (
            RenderError::PixelOutsideWindow {
                pixel: 30,
                window: 5,
            },
            old(format!("pixel {} is outside the {n}×{n} window", 30, n = 5)),
        ),
        (
            RenderError::RendererCountMismatch {
                renderers: 2,
                renders: 3,
            },
            old(format!("{} renderers for {} renders", 2, 3)),
        ),
    ];
    for (e, message) in cases {
        assert_eq!(e.to_string(), message);
    }
    // Where each comes from.
    let s = RenderSettings {
        samples_per_axis: MAX_SAMPLES_PER_AXIS + 1,
        ..RenderSettings::default()
    };
    assert_eq!(
        s.validate(),
        Err(RenderError::SamplesOutOfRange {
            samples: MAX_SAMPLES_PER_AXIS + 1,
            max: MAX_SAMPLES_PER_AXIS
        })
    );
    let s = RenderSettings {
        ambient: f32::INFINITY,
        ..RenderSettings::default()
    };
    assert!(matches!(
        s.validate(),
        Err(RenderError::NonFiniteShading { .. })
    ));
    let mut m = single_triangle();
    m.materials = vec![Material {
        base_luminance: f32::NAN,
        texture: None,
    }];
    assert_eq!(
        Renderer::new(&m).err(),
        Some(RenderError::NonFiniteLuminance {
            model: "tri".into(),
            material: 0
        })
    );
}

#[test]
fn sub_pixel_frusta_keep_every_hit() {
    // The side planes come from the camera's basis, not from crossing corner directions a
    // pixel's angle apart: with those, half-pixel frusta at D = 64 culled front triangles (7
    // rays of this test lost their hit). Every candidate list of a half- or quarter-pixel
    // frustum gives the traversal's hits, bit for bit, near and far.
    let mut rng = Rng(11);
    let (mut gathered, mut hits) = (0, 0);
    for model in [procedural::icosphere(5), procedural::uv_sphere(40, 80)] {
        let r = Renderer::new(&model).unwrap();
        for (vi, view) in view_directions().iter().enumerate().step_by(3) {
            for d in [2.0, 64.0] {
                let ctx = default_frame(&camera_for(&model, *view, d));
                for _ in 0..40 {
                    let ((i, j), (px, py)) = pixel_below_centre(&ctx, &mut rng);
                    for size in [0.5, 0.25] {
                        let (qx, qy) = (f64::from(rng.next_f32()) * 0.5, 0.25);
                        let frustum = ctx.square_frustum(px + qx, py + qy, size);
                        let mut candidates = Vec::new();
                        if !packet::pixel_triangles(&r, &frustum, &mut candidates) {
                            continue;
                        }
                        gathered += 1;
                        let p = border_and_inside(&ctx, (px + qx, py + qy), size, &mut rng);
                        let (a, b) = traversal_and_candidates(&r, &candidates, &p);
                        let what = format!(
                            "{} view {vi} D {d} pixel ({i}, {j}) size {size}",
                            model.name
                        );
                        hits += same_hits(&a, &b, &what);
                    }
                }
            }
        }
    }
    assert!(gathered > 300 && hits > 2_000, "{gathered} {hits}");
}

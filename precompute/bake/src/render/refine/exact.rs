//! Exact box filtering of one edge pixel for one model (SPEC §1's analytic form): the mean of
//! the shaded value over the pixel square, without point samples.
//!
//! Catmull, "A hidden-surface algorithm with anti-aliasing", SIGGRAPH 1978: the polygons
//! reaching a pixel are clipped to its square and the visible parts of each weighted by their
//! exact area. Here the triangles are taken nearest first (by their nearest corner); each
//! claims the parts of the pixel still uncovered that it covers (convex pieces, cut along its
//! edges), and the pass stops once nothing is uncovered, so the hidden far side of a model
//! costs nothing. A claim holds when no later triangle reaching the piece can be in front of
//! the claimant there (inverse depth is affine on the image plane, so the piece's corners
//! decide); a piece where one can (interpenetration, or the depth order of overlapping
//! triangles differs from that of their nearest corners) is resolved by Warnock's subdivision
//! (1969) with exact splits: a convex region is owned by a triangle that covers it and lies in
//! front of every other there; otherwise it is cut along an edge of a triangle that crosses it,
//! or along the line where two covering triangles' depths cross, and both halves are resolved.
//! What no triangle covers is background. Each owned piece's shading is integrated with a
//! degree-2 quadrature rule on a fan of triangles, or at its centroid when it is small (Phong
//! and Gouraud are smooth inside a fragment, flat is constant): the value at a quadrature point
//! is [`Renderer::shade`] of the point's hit on the owner's plane.
//!
//! A pixel that needs more triangles, regions or polygon corners than the fixed budgets here
//! is reported as [`None`], and the caller samples it instead.

use glam::{DVec2, DVec3, Vec3A};

use crate::render::{packet, Frame, Hit, Renderer};

/// Most triangles overlapping one pixel that the exact rule resolves (more: sampled).
const MAX_TRIANGLES: usize = 256;
/// Most regions one pixel is cut into (more: sampled).
const MAX_REGIONS: usize = 192;
/// Most uncovered pieces at once in the nearest-first pass (more: sampled).
const MAX_PIECES: usize = 128;
/// Pieces smaller than this (px²) are dropped: slivers of rounding along shared edges.
const MIN_AREA: f64 = 1e-12;
/// Pieces smaller than this (px²) are integrated at their centroid (one shading value).
const SMALL_AREA: f64 = 1.0 / 16.0;
/// Most corners of a region: the square's 4 and one per cut on the way down.
const MAX_CORNERS: usize = 12;
/// Distances (pixels) below which a point counts as on a line: far below any area that
/// matters (a sliver 1e-9 px wide), far above f64 rounding of coordinates of order 1.
const EPS: f64 = 1e-9;
/// Region edges shorter than this (pixels) are no separating axes.
const SHORT_EDGE: f64 = 1e-7;
/// Relative tolerance of depth comparisons (ties between coplanar triangles).
const DEPTH_EPS: f64 = 1e-9;

/// A line `a·x + b·y + c = 0` with `(a, b)` of unit length: `dist` is a signed distance.
#[derive(Clone, Copy, Debug)]
struct Line {
    a: f64,
    b: f64,
    c: f64,
}

impl Line {
    #[inline]
    fn dist(&self, p: DVec2) -> f64 {
        self.a * p.x + self.b * p.y + self.c
    }

    /// The line through `p` and `q` with positive distances on the left of `p → q` (for a
    /// positively oriented polygon, its inside); `None` for coincident points.
    fn through(p: DVec2, q: DVec2) -> Option<Line> {
        let d = q - p;
        let len = d.length();
        (len > 0.0).then(|| {
            let (a, b) = (-d.y / len, d.x / len);
            Line {
                a,
                b,
                c: -(a * p.x + b * p.y),
            }
        })
    }

    /// `a·x + b·y + c` scaled to a unit normal; `None` where `(a, b)` vanishes.
    fn normalised(a: f64, b: f64, c: f64) -> Option<Line> {
        let len = a.hypot(b);
        (len > 0.0 && len.is_finite()).then(|| Line {
            a: a / len,
            b: b / len,
            c: c / len,
        })
    }
}

/// A convex region of the pixel, positively oriented, in pixel-local coordinates, with its
/// box.
#[derive(Clone, Copy)]
struct Region {
    corners: [DVec2; MAX_CORNERS],
    len: usize,
    lo: DVec2,
    hi: DVec2,
}

impl Region {
    fn square() -> Self {
        let mut corners = [DVec2::ZERO; MAX_CORNERS];
        corners[..4].copy_from_slice(&[
            DVec2::new(0.0, 0.0),
            DVec2::new(0.0, 1.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(1.0, 0.0),
        ]);
        let mut r = Self {
            corners,
            len: 4,
            lo: DVec2::ZERO,
            hi: DVec2::ONE,
        };
        if r.signed_area() < 0.0 {
            r.corners[..4].reverse();
        }
        r
    }

    fn points(&self) -> &[DVec2] {
        &self.corners[..self.len]
    }

    fn signed_area(&self) -> f64 {
        let p = self.points();
        let mut s = 0.0;
        for k in 0..p.len() {
            let (a, b) = (p[k], p[(k + 1) % p.len()]);
            s += a.x * b.y - a.y * b.x;
        }
        0.5 * s
    }

    fn bbox(&self) -> (DVec2, DVec2) {
        (self.lo, self.hi)
    }

    /// Sets the box from the corners.
    fn boxed(mut self) -> Self {
        let p = self.points();
        let Some(&first) = p.first() else {
            return self;
        };
        (self.lo, self.hi) = p
            .iter()
            .fold((first, first), |(lo, hi), &q| (lo.min(q), hi.max(q)));
        self
    }

    fn centroid(&self) -> DVec2 {
        let p = self.points();
        p.iter().copied().sum::<DVec2>() / p.len() as f64
    }

    /// The range of `line`'s distances over the corners.
    fn extent(&self, line: &Line) -> (f64, f64) {
        self.points()
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &p| {
                let d = line.dist(p);
                (lo.min(d), hi.max(d))
            })
    }

    /// The parts of the region with `line`'s distance ≥ 0 and ≤ 0 (Sutherland–Hodgman);
    /// `None` when a part would need more than [`MAX_CORNERS`] corners.
    fn split(&self, line: &Line) -> Option<(Region, Region)> {
        let mut pos = Region {
            corners: [DVec2::ZERO; MAX_CORNERS],
            len: 0,
            lo: DVec2::ZERO,
            hi: DVec2::ZERO,
        };
        let mut neg = pos;
        let p = self.points();
        for k in 0..p.len() {
            let (a, b) = (p[k], p[(k + 1) % p.len()]);
            let (da, db) = (line.dist(a), line.dist(b));
            if da >= 0.0 {
                pos.push(a)?;
            }
            if da <= 0.0 {
                neg.push(a)?;
            }
            if (da > 0.0 && db < 0.0) || (da < 0.0 && db > 0.0) {
                let x = a + (b - a) * (da / (da - db));
                pos.push(x)?;
                neg.push(x)?;
            }
        }
        Some((pos.boxed(), neg.boxed()))
    }

    fn push(&mut self, p: DVec2) -> Option<()> {
        (self.len < MAX_CORNERS).then(|| {
            self.corners[self.len] = p;
            self.len += 1;
        })
    }
}

/// A candidate triangle projected onto the pixel: its inside as three lines and its inverse
/// depth `w = a·x + b·y + c` (affine on the image plane; larger is nearer).
#[derive(Clone, Copy, Debug)]
struct Flat {
    slot: u32,
    edges: [Line; 3],
    corners: [DVec2; 3],
    depth: [f64; 3],
    /// The box of the corners.
    lo: DVec2,
    hi: DVec2,
    /// The largest inverse depth over the triangle (at a corner): its nearest point.
    nearest: f64,
}

impl Flat {
    #[inline]
    fn w(&self, p: DVec2) -> f64 {
        self.depth[0] * p.x + self.depth[1] * p.y + self.depth[2]
    }

    /// Whether the triangle and `region` overlap in more than a sliver (separating axes:
    /// the triangle's edges and the region's).
    fn overlaps(&self, region: &Region) -> bool {
        let (lo, hi) = region.bbox();
        if self.lo.x >= hi.x - EPS
            || self.lo.y >= hi.y - EPS
            || self.hi.x <= lo.x + EPS
            || self.hi.y <= lo.y + EPS
        {
            return false;
        }
        if self.edges.iter().any(|e| region.extent(e).1 <= EPS) {
            return false;
        }
        // A region edge `a → b` separates when every corner c has `(b − a) × (c − a)`, its
        // distance times |b − a|, at most EPS · |b − a| (compared squared: no root).
        let p = region.points();
        !(0..p.len()).any(|k| {
            let (a, b) = (p[k], p[(k + 1) % p.len()]);
            let d = b - a;
            let reach = EPS * EPS * d.length_squared();
            // An edge shorter than this (a cut just beside a corner) has no reliable direction;
            // leaving an axis out only keeps a triangle that the cuts then find outside.
            d.length_squared() > SHORT_EDGE * SHORT_EDGE
                && self.corners.iter().all(|&c| {
                    let x = d.perp_dot(c - a);
                    x <= 0.0 || x * x <= reach
                })
        })
    }

    fn covers(&self, region: &Region) -> bool {
        self.edges.iter().all(|e| region.extent(e).0 >= -EPS)
    }
}

/// Per-worker buffers of the exact rule.
#[derive(Default)]
pub(super) struct ExactScratch {
    flats: Vec<Flat>,
    /// The triangles nearest first: (nearest, slot, index into `flats`).
    order: Vec<(f64, u32, u16)>,
    sorted: Vec<Flat>,
    /// The active triangles of the regions on the way down, each region's a slice.
    arena: Vec<u16>,
    /// The pixel's uncovered pieces, and the next triangle's.
    uncovered: Vec<Region>,
    next: Vec<Region>,
}

/// What one region resolved to, summed over the pixel.
#[derive(Default)]
struct Sums {
    value: f64,
    coverage: f64,
    regions: usize,
}

/// The box-filtered `(value, coverage)` of pixel square `[px, px + 1] × [py, py + 1]` for
/// model `r` from its candidate triangles `candidates` (a complete list: every triangle a ray
/// of the pixel can hit), or `None` where the pixel is past the rule's budgets.
pub(super) fn exact_pixel(
    r: &Renderer,
    ctx: &Frame,
    candidates: &[packet::Candidate],
    (px, py): (f64, f64),
    scratch: &mut ExactScratch,
) -> Option<(f64, f64)> {
    project(r, ctx, candidates, (px, py), &mut scratch.flats)?;
    // Nearest first (ties to the lower slot).
    scratch.order.clear();
    let flats = scratch.flats.iter().enumerate();
    scratch
        .order
        .extend(flats.map(|(k, f)| (f.nearest, f.slot, k as u16)));
    scratch
        .order
        .sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    scratch.sorted.clear();
    let (flats, order) = (&scratch.flats, &scratch.order);
    scratch
        .sorted
        .extend(order.iter().map(|o| flats[o.2 as usize]));
    std::mem::swap(&mut scratch.flats, &mut scratch.sorted);
    let mut sums = Sums::default();
    scratch.uncovered.clear();
    scratch.uncovered.push(Region::square());
    for t in 0..scratch.flats.len() {
        if scratch.uncovered.is_empty() {
            break;
        }
        claim_pieces(r, ctx, (px, py), scratch, t, &mut sums)?;
    }
    let background = (1.0 - sums.coverage).max(0.0);
    let value = sums.value + background * f64::from(ctx.settings.background);
    Some((value, sums.coverage.min(1.0)))
}

/// Triangle `t` (in nearest-first order) claims the uncovered pieces it covers: each piece
/// it reaches is cut along its edges into the part inside it, which it claims
/// ([`claim`]), and the parts outside, which stay uncovered.
fn claim_pieces(
    r: &Renderer,
    ctx: &Frame,
    pixel: (f64, f64),
    scratch: &mut ExactScratch,
    t: usize,
    sums: &mut Sums,
) -> Option<()> {
    let f = scratch.flats[t];
    let mut next = std::mem::take(&mut scratch.next);
    next.clear();
    let mut uncovered = std::mem::take(&mut scratch.uncovered);
    for piece in uncovered.drain(..) {
        if !f.overlaps(&piece) {
            next.push(piece);
            continue;
        }
        let mut rest = piece;
        let mut inside = true;
        for e in &f.edges {
            let (lo, hi) = rest.extent(e);
            if lo >= -EPS {
                continue;
            }
            if hi <= EPS {
                inside = false;
                break;
            }
            let (a, b) = rest.split(e)?;
            if b.signed_area() > MIN_AREA {
                next.push(b);
            }
            rest = a;
        }
        if !inside {
            next.push(rest);
        } else if rest.signed_area() > MIN_AREA {
            claim(r, ctx, pixel, scratch, t, &rest, sums)?;
        }
    }
    scratch.uncovered = next;
    scratch.next = uncovered;
    (scratch.uncovered.len() <= MAX_PIECES).then_some(())
}

/// Triangle `t` (nearest-first order) claims `piece`, which it covers: the piece is its where
/// no later triangle reaching it comes in front; otherwise Warnock's subdivision resolves the
/// piece among `t` and the later triangles that may.
fn claim(
    r: &Renderer,
    ctx: &Frame,
    pixel: (f64, f64),
    scratch: &mut ExactScratch,
    t: usize,
    piece: &Region,
    sums: &mut Sums,
) -> Option<()> {
    let f = scratch.flats[t];
    let nearest_here = piece
        .points()
        .iter()
        .map(|&p| f.w(p))
        .fold(f64::INFINITY, f64::min);
    let reach = nearest_here - DEPTH_EPS * nearest_here.abs();
    // The later triangles that may be in front somewhere in the piece: nearer than its
    // farthest point, reaching the piece, in front of its plane at a corner.
    let in_front = |g: &Flat| {
        g.overlaps(piece)
            && piece
                .points()
                .iter()
                .any(|&p| g.w(p) > f.w(p) + DEPTH_EPS * f.w(p).abs())
    };
    let later = &scratch.flats[t + 1..];
    let contested = later.iter().take_while(|g| g.nearest > reach).any(in_front);
    if !contested {
        integrate(r, ctx, pixel, &f, piece, sums);
        return count_region(sums);
    }
    let start = scratch.arena.len();
    scratch.arena.push(t as u16);
    for (k, g) in later
        .iter()
        .enumerate()
        .take_while(|(_, g)| g.nearest > reach)
    {
        if g.overlaps(piece) {
            scratch.arena.push((t + 1 + k) as u16);
        }
    }
    let active = start..scratch.arena.len();
    let resolved = resolve(r, ctx, pixel, scratch, piece, active, sums);
    scratch.arena.truncate(start);
    resolved
}

/// Projects the candidates that reach the pixel square onto it (pixel-local coordinates),
/// into `out`; `None` past [`MAX_TRIANGLES`].
fn project(
    r: &Renderer,
    ctx: &Frame,
    candidates: &[packet::Candidate],
    (px, py): (f64, f64),
    out: &mut Vec<Flat>,
) -> Option<()> {
    out.clear();
    let o = ctx.origin.as_dvec3();
    let (right, up, fwd) = (
        ctx.right.as_dvec3(),
        ctx.up.as_dvec3(),
        ctx.forward.as_dvec3(),
    );
    let (rr, uu) = (right.length_squared(), up.length_squared());
    for c in candidates {
        let v = corners_of(r, c.slot);
        let mut p = [DVec2::ZERO; 3];
        for (p, &v) in p.iter_mut().zip(&v) {
            let q = v - o;
            let s = q.dot(fwd);
            *p = DVec2::new(q.dot(right) / (rr * s) - px, -q.dot(up) / (uu * s) - py);
        }
        let lo = p[0].min(p[1]).min(p[2]);
        let hi = p[0].max(p[1]).max(p[2]);
        if lo.x >= 1.0 - EPS || lo.y >= 1.0 - EPS || hi.x <= EPS || hi.y <= EPS {
            continue;
        }
        let area = (p[1] - p[0]).perp_dot(p[2] - p[0]);
        // A triangle seen edge-on covers no area.
        if !area.is_finite() || area.abs() < 1e-14 {
            continue;
        }
        if area < 0.0 {
            p.swap(1, 2);
        }
        let edges = [
            Line::through(p[0], p[1])?,
            Line::through(p[1], p[2])?,
            Line::through(p[2], p[0])?,
        ];
        // The plane n·q = d through the triangle: along the ray q = s·dir(x, y), s = d / n·dir,
        // so w = 1/s = n·dir(x, y) / d is affine in (x, y).
        let n = (v[1] - v[0]).cross(v[2] - v[0]);
        let d = n.dot(v[0] - o);
        if d == 0.0 || !d.is_finite() {
            continue;
        }
        let (a, b) = (n.dot(right) / d, -n.dot(up) / d);
        let depth = [a, b, n.dot(fwd) / d + a * px + b * py];
        if out.len() == MAX_TRIANGLES {
            return None;
        }
        let w = |q: DVec2| depth[0] * q.x + depth[1] * q.y + depth[2];
        out.push(Flat {
            slot: c.slot,
            edges,
            corners: p,
            depth,
            lo,
            hi,
            nearest: w(p[0]).max(w(p[1])).max(w(p[2])),
        });
    }
    Some(())
}

/// The triangle in BVH slot `slot` of `r` (obvhs's layout: `e1 = v0 − v1`, `e2 = v2 − v0`).
fn corners_of(r: &Renderer, slot: u32) -> [DVec3; 3] {
    let t = &r.rt[slot as usize];
    [t.v0, t.v0 - t.e1, t.v0 + t.e2].map(|v| v.as_dvec3())
}

/// Resolves `region` with the active triangles `scratch.arena[active]` into `sums`.
fn resolve(
    r: &Renderer,
    ctx: &Frame,
    pixel: (f64, f64),
    scratch: &mut ExactScratch,
    region: &Region,
    active: std::ops::Range<usize>,
    sums: &mut Sums,
) -> Option<()> {
    let start = scratch.arena.len();
    for k in active {
        let t = scratch.arena[k];
        if scratch.flats[t as usize].overlaps(region) {
            scratch.arena.push(t);
        }
    }
    let here = start..scratch.arena.len();
    let cut = match choose(&scratch.flats, &scratch.arena[here.clone()], region) {
        // The background's share is what the triangles leave ([`exact_pixel`]).
        Choice::Background => count_region(sums),
        Choice::Owner(t) => {
            let owner = scratch.flats[t as usize];
            integrate(r, ctx, pixel, &owner, region, sums);
            count_region(sums)
        }
        Choice::Cut(line) => region.split(&line).and_then(|(a, b)| {
            resolve(r, ctx, pixel, scratch, &a, here.clone(), sums)?;
            resolve(r, ctx, pixel, scratch, &b, here.clone(), sums)
        }),
        Choice::GiveUp => None,
    };
    scratch.arena.truncate(start);
    cut
}

/// Counts a resolved region against [`MAX_REGIONS`].
fn count_region(sums: &mut Sums) -> Option<()> {
    sums.regions += 1;
    (sums.regions <= MAX_REGIONS).then_some(())
}

enum Choice {
    Background,
    Owner(u16),
    Cut(Line),
    GiveUp,
}

/// What a region with the overlapping triangles `active` is: background, one triangle's, or
/// to be cut along a line that crosses it.
fn choose(flats: &[Flat], active: &[u16], region: &Region) -> Choice {
    if active.is_empty() {
        return Choice::Background;
    }
    // The nearest covering triangle at the centroid (ties to the lower slot, as rays do).
    let c = region.centroid();
    let mut owner: Option<(u16, f64)> = None;
    for &t in active {
        let f = &flats[t as usize];
        if !f.covers(region) {
            continue;
        }
        let w = f.w(c);
        let better = owner.is_none_or(|(o, wo)| {
            w > wo * (1.0 + DEPTH_EPS)
                || (w >= wo * (1.0 - DEPTH_EPS) && f.slot < flats[o as usize].slot)
        });
        if better {
            owner = Some((t, w));
        }
    }
    let Some((t, _)) = owner else {
        // No triangle covers the region: cut along an edge of one that crosses it.
        return edge_cut(&flats[active[0] as usize], region);
    };
    let f = &flats[t as usize];
    for &u in active.iter().filter(|&&u| u != t) {
        let g = &flats[u as usize];
        let behind = region.points().iter().any(|&p| {
            let (wf, wg) = (f.w(p), g.w(p));
            wg > wf + DEPTH_EPS * wf.abs()
        });
        if !behind {
            continue;
        }
        if !g.covers(region) {
            return edge_cut(g, region);
        }
        // Both cover the region and their depths cross inside it.
        let line = Line::normalised(
            f.depth[0] - g.depth[0],
            f.depth[1] - g.depth[1],
            f.depth[2] - g.depth[2],
        );
        return match line {
            Some(l) if crosses(region, &l) => Choice::Cut(l),
            _ => Choice::GiveUp,
        };
    }
    Choice::Owner(t)
}

fn crosses(region: &Region, line: &Line) -> bool {
    let (lo, hi) = region.extent(line);
    lo < -EPS && hi > EPS
}

/// A cut along an edge of `f` (overlapping `region` without covering it) that crosses it.
fn edge_cut(f: &Flat, region: &Region) -> Choice {
    f.edges
        .iter()
        .find(|e| crosses(region, e))
        .map_or(Choice::GiveUp, |&e| Choice::Cut(e))
}

/// Degree-2 rule on a triangle (Strang & Fix): barycentric points `(2/3, 1/6, 1/6)` and
/// their permutations, weight 1/3 each.
const QUADRATURE: [[f64; 3]; 3] = [
    [2.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0],
    [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0],
    [1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0],
];

/// Adds the integral of `owner`'s shading over `region` (and its area) to `sums`.
fn integrate(
    r: &Renderer,
    ctx: &Frame,
    (px, py): (f64, f64),
    owner: &Flat,
    region: &Region,
    sums: &mut Sums,
) {
    let p = region.points();
    let v = corners_of(r, owner.slot);
    let o = ctx.origin.as_dvec3();
    let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
    let value = |q: DVec2| {
        let dir = ctx.direction(px + q.x, py + q.y);
        let hit = plane_hit(owner.slot, o, dir, v[0], e1, e2);
        f64::from(r.shade(ctx, &hit, dir))
    };
    let area = region.signed_area();
    if area < SMALL_AREA {
        // The centroid rule: exact for shading linear over the piece.
        let mut c = DVec2::ZERO;
        for k in 1..p.len().saturating_sub(1) {
            let a = 0.5 * (p[k] - p[0]).perp_dot(p[k + 1] - p[0]);
            c += a * (p[0] + p[k] + p[k + 1]) / 3.0;
        }
        if area > 0.0 {
            sums.value += area * value(c / area);
            sums.coverage += area;
        }
        return;
    }
    for k in 1..p.len().saturating_sub(1) {
        let tri = [p[0], p[k], p[k + 1]];
        let area = 0.5 * (tri[1] - tri[0]).perp_dot(tri[2] - tri[0]);
        if area <= 0.0 {
            continue;
        }
        let sum: f64 = QUADRATURE
            .iter()
            .map(|b| value(tri[0] * b[0] + tri[1] * b[1] + tri[2] * b[2]))
            .sum();
        sums.value += area * sum / QUADRATURE.len() as f64;
        sums.coverage += area;
    }
}

/// The hit of the ray `o + t·dir` on the plane of triangle `v0 + u·e1 + v·e2` (Möller &
/// Trumbore 1997 without the bounds tests), its weights clamped into the triangle.
fn plane_hit(slot: u32, o: DVec3, dir: Vec3A, v0: DVec3, e1: DVec3, e2: DVec3) -> Hit {
    let d = dir.as_dvec3();
    let pvec = d.cross(e2);
    let det = e1.dot(pvec);
    let tvec = o - v0;
    let qvec = tvec.cross(e1);
    let inv = 1.0 / det;
    let (mut u, mut v) = (tvec.dot(pvec) * inv, d.dot(qvec) * inv);
    u = u.clamp(0.0, 1.0);
    v = v.clamp(0.0, 1.0 - u);
    Hit {
        slot,
        t: (e2.dot(qvec) * inv) as f32,
        u: u as f32,
        v: v as f32,
    }
}

#[cfg(test)]
mod tests {
    use super::super::*;
    use crate::camera::{Camera, Projection};
    use crate::procedural;
    use crate::render::{RenderSettings, Shading};
    use crate::scene::{Bounds, Model};

    fn view(model: &Model, reference: &Model, d: f64, view: usize) -> (Renderer, Camera) {
        let bounds = Bounds::of_model(reference);
        let proj = Projection {
            fov_y_deg: 60.0,
            viewport_height: 360,
        };
        let dir = crate::camera::view_directions()[view];
        let cam = Camera::new(&bounds, dir, d, &proj).unwrap();
        (Renderer::new(model).unwrap(), cam)
    }

    /// Refines a chain with `sampling`: its renders and stats.
    fn refined(
        models: &[&Renderer],
        cam: &Camera,
        s: &RenderSettings,
        sampling: EdgeSampling,
    ) -> (Vec<Render>, Refinement) {
        let mut renders: Vec<Render> = models.iter().map(|r| r.render(cam, s).unwrap()).collect();
        let key = PixelKey::new(1, 2.0);
        let r = refine_chain(models, &mut renders, cam, s, key, sampling).unwrap();
        (renders, r.stats)
    }

    /// The mean and largest per-pixel difference of the two chains' renders, over all models.
    fn differences(a: &[Render], b: &[Render]) -> (f64, f64, usize) {
        let (mut sum, mut worst, mut n) = (0.0, 0.0f64, 0);
        for (x, y) in a.iter().zip(b) {
            for (p, q) in x.value.data().iter().zip(y.value.data()) {
                let d = f64::from((p - q).abs());
                if d > 0.0 {
                    sum += d;
                    worst = worst.max(d);
                    n += 1;
                }
            }
        }
        (sum / n.max(1) as f64, worst, n)
    }

    #[test]
    fn exact_pixels_match_dense_sampling() {
        // Cylinders with caps (silhouettes, rims, hidden back faces) from an oblique view,
        // in each shading model, near and far: the exact rule against 4,096 points per edge
        // pixel on every pair. Those points err by about an edge's contrast over
        // 4096^0.75 ≈ 0.002 (a QMC net at a discontinuity), and the 2×2 base still holds the
        // interior, so the bounds below are that error's scale, far under what the faceting
        // signal weighs (a 0.025 step).
        let reference = procedural::cylinder(256, true);
        let lod = procedural::cylinder(12, true);
        for shading in [Shading::Phong, Shading::Gouraud, Shading::Flat] {
            for d in [1.6, 12.0] {
                let (r0, cam) = view(&reference, &reference, d, 3);
                let (r1, _) = view(&lod, &reference, d, 3);
                let s = RenderSettings {
                    shading,
                    ..RenderSettings::default()
                };
                let exact = EdgeSampling {
                    coverage: Coverage::Exact,
                    ..EdgeSampling::new(512)
                };
                let (a, stats) = refined(&[&r0, &r1], &cam, &s, exact);
                let (b, _) = refined(&[&r0, &r1], &cam, &s, EdgeSampling::exhaustive(4096));
                let (mean, worst, n) = differences(&a, &b);
                eprintln!(
                    "{shading:?} D {d}: {} of {} pixels exact, {n} differ, mean {mean:.5}, worst {worst:.5}",
                    stats.exact_pixels, stats.pixels
                );
                assert!(stats.exact_pixels * 10 >= stats.pixels * 9, "{stats:?}");
                assert!(mean < 1e-3, "{shading:?} D {d}: mean {mean}");
                assert!(worst < 0.02, "{shading:?} D {d}: worst {worst}");
            }
        }
    }
}

#[cfg(test)]
mod bunny_tests {
    use super::*;
    use crate::camera::{Camera, Projection};
    use crate::render::refine::{edge_pixels, PixelKey};
    use crate::render::RenderSettings;
    use crate::scene::Bounds;

    #[test]
    fn the_bunnys_exact_coverage_has_no_holes() {
        // The shared bunny (69,451 triangles, about one per pixel at a 189-px window: many
        // cuts beside corners, where a 2026-12-22 version lost half a pixel to a separating
        // axis with no direction): the exact coverage of every edge pixel against 1,024
        // points, on 6 views. Points err by about 1/1024^0.75 ≈ 0.006 of an edge's share.
        let Some(path) = crate::test_util::shared_model("stanford-bunny.glb") else {
            return;
        };
        let model = crate::scene::load(&path).unwrap().model;
        let r = Renderer::new(&model).unwrap();
        let bounds = Bounds::of_model(&model);
        let proj = Projection::default();
        let r_px = (189.0 - 16.0) / 2.2;
        let d = (1.0f64 + (proj.focal_px() / r_px).powi(2)).sqrt();
        let s = RenderSettings::default();
        let (mut worst, mut exact, mut total) = (0.0f64, 0, 0);
        let mut scratch = ExactScratch::default();
        let mut candidates = Vec::new();
        for v in (0..24).step_by(4) {
            let cam = Camera::new(&bounds, crate::camera::view_directions()[v], d, &proj).unwrap();
            let base = r.render(&cam, &s).unwrap();
            let pixels = edge_pixels(&[&base]);
            let mut sampled = base.clone();
            let key = PixelKey::new(v, d);
            r.render_pixels(&cam, &s, key, 1024, &pixels, &mut sampled)
                .unwrap();
            let ctx = r.frame(&cam, &s, &base, &pixels).unwrap();
            for &p in &pixels {
                let (i, j) = (p as usize % ctx.window, p as usize / ctx.window);
                let corner = (i as f64 - ctx.half, j as f64 - ctx.half);
                total += 1;
                if !packet::pixel_triangles(
                    &r,
                    &ctx.pixel_frustum(corner.0, corner.1),
                    &mut candidates,
                ) {
                    continue;
                }
                if let Some((_, c)) = exact_pixel(&r, &ctx, &candidates, corner, &mut scratch) {
                    exact += 1;
                    worst = worst.max((c - f64::from(sampled.coverage.data()[p as usize])).abs());
                }
            }
        }
        eprintln!(
            "bunny: {exact} of {total} edge pixels exact, largest coverage difference {worst:.4}"
        );
        assert!(exact * 10 >= total * 9, "{exact} of {total}");
        assert!(worst < 0.03, "largest coverage difference {worst}");
    }
}

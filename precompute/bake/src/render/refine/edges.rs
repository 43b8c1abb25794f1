//! The edge pixels of a view (step 2 of the module docs of `refine`).

use rayon::prelude::*;

use crate::render::Render;

/// Edge rule: a pixel whose base sample values span more than this is an edge pixel (SPEC §1).
pub const EDGE_SPAN: f32 = 0.05;

/// The edge pixels of one view of a chain (step 2 of the module docs), as sorted indices
/// `j · N + i` into the window. `renders[0]` is the reference, the rest its LODs (a model
/// listed twice does no harm); all have the window's size.
pub fn edge_pixels(renders: &[&Render]) -> Vec<u32> {
    let Some(first) = renders.first() else {
        return Vec::new();
    };
    let (w, h) = (first.value.width(), first.value.height());
    let n = w * h;
    if renders
        .iter()
        .any(|r| r.value.len() != n || r.coverage.len() != n || r.span.len() != n)
    {
        return Vec::new();
    }
    let mut seed = vec![false; n];
    for r in renders {
        seed_edges(r, &mut seed);
    }
    dilate_edges(&seed, w, h)
}

/// Marks in `seed` (one flag per pixel of `render`'s window, row-major) the pixels of `render`
/// that step 2's rule flags before the dilation: base samples that disagree on hit/miss or
/// whose values span more than [`EDGE_SPAN`]. Flags already set stay set, so one seed
/// gathers a chain's models one render at a time ([`dilate_edges`] then gives
/// [`edge_pixels`]). A seed of another size is left as it is.
pub fn seed_edges(render: &Render, seed: &mut [bool]) {
    let w = render.value.width();
    let n = seed.len();
    if render.coverage.len() != n || render.span.len() != n {
        return;
    }
    let (coverage, span) = (render.coverage.data(), render.span.data());
    seed.par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(j, row)| {
            for (i, flag) in row.iter_mut().enumerate() {
                let p = j * w + i;
                let c = coverage[p];
                *flag |= (c > 0.0 && c < 1.0) || span[p] > EDGE_SPAN;
            }
        });
}

/// The pixels of a `w × h` seed ([`seed_edges`]) dilated by their 8 neighbours, as sorted
/// indices `j · w + i`: the edge pixels.
pub fn dilate_edges(seed: &[bool], w: usize, h: usize) -> Vec<u32> {
    let mut out = Vec::new();
    if seed.len() != w * h {
        return out;
    }
    for j in 0..h {
        let (j0, j1) = (j.saturating_sub(1), (j + 1).min(h - 1));
        for i in 0..w {
            let (i0, i1) = (i.saturating_sub(1), (i + 1).min(w - 1));
            let hit = (j0..=j1).any(|y| seed[y * w + i0..=y * w + i1].iter().any(|&f| f));
            if hit {
                out.push((j * w + i) as u32);
            }
        }
    }
    out
}

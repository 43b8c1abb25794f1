//! The candidate triangles of an edge pixel: gathered once per tile of pixels and model, then
//! cut down to each pixel's frustum.

use crate::render::{packet, Frame, Renderer};

/// Side of the square tiles of pixels whose triangles [`refine_chain`] gathers once for all
/// the tile's edge pixels ([`packet::tile_triangles`]).
pub(super) const TILE: usize = 4;

/// The row-major index of the tile holding pixel `(i, j)` of an `n`-pixel-wide window.
pub(super) fn tile_of((i, j): (usize, usize), n: usize) -> usize {
    (j / TILE) * n.div_ceil(TILE) + i / TILE
}

/// One model's triangles of the last tile gathered ([`packet::tile_triangles`]).
#[derive(Clone, Default)]
pub(super) struct TileTriangles {
    /// `tile + 1` of the tile they are for (0: none yet).
    pub(super) key: usize,
    /// Whether the gathering completed (else each pixel gathers its own).
    pub(super) complete: bool,
    pub(super) slots: Vec<u32>,
    /// Each slot's reach on the image plane ([`packet::screen_bounds`]).
    pub(super) bounds: Vec<packet::ScreenBounds>,
    /// Each slot's pixel-independent test values ([`packet::prepare`]).
    pub(super) prepared: Vec<packet::Prepared>,
}

/// Each model's candidate triangles of edge pixel `(i, j)` into `candidates` (`gathered[m]`:
/// whether model m's list is complete, else it traces the BVH): from its tile's list
/// (`tiles[m]`, gathered again when the tile changes) where that completed, else by the
/// pixel's own traversal. `(frustum, pixel)`: the pixel's frustum and corner.
pub(super) fn gather_candidates(
    renderers: &[&Renderer],
    ctx: &Frame,
    (i, j): (usize, usize),
    (frustum, (px, py)): (&packet::PixelFrustum, (f64, f64)),
    tiles: &mut [TileTriangles],
    candidates: &mut [Vec<packet::Candidate>],
    gathered: &mut [bool],
) {
    let tile_key = 1 + tile_of((i, j), ctx.window);
    let corner = |t: usize| (t / TILE * TILE) as f64 - ctx.half;
    // The largest |x| and |y| of the tile's pixel edges.
    let reach = |t: usize| corner(t).abs().max((corner(t) + TILE as f64).abs());
    let mut tile_frustum = None;
    let mut screen = None;
    for (((r, c), g), tile) in renderers
        .iter()
        .zip(candidates.iter_mut())
        .zip(gathered.iter_mut())
        .zip(tiles.iter_mut())
    {
        if tile.key != tile_key {
            tile.key = tile_key;
            let f = tile_frustum
                .get_or_insert_with(|| ctx.square_frustum(corner(i), corner(j), TILE as f64));
            tile.complete = packet::tile_triangles(r, f, &mut tile.slots);
            if tile.complete {
                let screen = screen.get_or_insert_with(|| ctx.screen());
                let reach = (reach(i), reach(j));
                packet::screen_bounds(r, screen, &tile.slots, reach, &mut tile.bounds);
                packet::prepare(r, ctx.origin, &tile.slots, &mut tile.prepared);
            }
        }
        *g = if tile.complete {
            let tile = (&tile.prepared[..], &tile.bounds[..]);
            packet::pixel_triangles_in(frustum, tile, (px, py), c)
        } else {
            packet::pixel_triangles(r, frustum, c)
        };
    }
}

//! The 24 view directions of SPEC §1: the vertices of a rhombicuboctahedron, all sign and cyclic
//! permutations of (1, 1, 1+√2), normalised. Their order here is THE canonical order of per-view blocks
//! in a table and of the renderer's cameras (see `docs/table-format.md`, "View order").

/// Number of per-view blocks a table with per-view data keeps (SPEC §1).
pub const VIEW_COUNT: usize = 24;

/// `1 / |(1, 1, 1+√2)|` (SPEC §1).
const S: f32 = 0.357_406_74;
/// `(1+√2) / |(1, 1, 1+√2)|` (SPEC §1).
const B: f32 = 0.862_856_2;

/// The 24 unit view directions, pointing from the object's centre towards the camera, in object space.
///
/// Order: index `k · 8 + s`, where `k` (0, 1, 2) is the axis carrying the large component (x, y, z) and the
/// sign bits of `s` negate x (bit 0), y (bit 1) and z (bit 2). So view 0 is `(B, S, S)`, view 1 is
/// `(−B, S, S)`, view 8 is `(S, B, S)` and view 23 is `(−S, −S, −B)` with `S = 1/|(1,1,1+√2)|`,
/// `B = (1+√2)/|(1,1,1+√2)|`.
// Indexing in a const initialiser is checked at compile time; it cannot panic at run time.
#[allow(clippy::indexing_slicing)]
pub const VIEW_DIRECTIONS: [[f32; 3]; VIEW_COUNT] = {
    let mut out = [[0.0f32; 3]; VIEW_COUNT];
    let mut k = 0;
    while k < 3 {
        let mut s = 0;
        while s < 8 {
            let mut v = [S, S, S];
            v[k] = B;
            let mut axis = 0;
            while axis < 3 {
                if (s >> axis) & 1 == 1 {
                    v[axis] = -v[axis];
                }
                axis += 1;
            }
            out[k * 8 + s] = v;
            s += 1;
        }
        k += 1;
    }
    out
};

/// The 24 unit view directions in canonical order (a copy of [`VIEW_DIRECTIONS`]).
pub fn view_directions() -> [[f32; 3]; VIEW_COUNT] {
    VIEW_DIRECTIONS
}

#[cfg(test)]
#[allow(clippy::indexing_slicing, clippy::needless_range_loop)]
mod tests {
    use super::*;

    /// The constants against an independent f64 computation; tolerance: f32 rounding (≤ 6e-8).
    #[test]
    fn directions_are_the_normalised_rhombicuboctahedron_vertices() {
        let a = 1.0 + 2.0f64.sqrt();
        let n = (2.0 + a * a).sqrt();
        for (i, v) in VIEW_DIRECTIONS.iter().enumerate() {
            let k = i / 8;
            let s = i % 8;
            for axis in 0..3 {
                let mag = if axis == k { a / n } else { 1.0 / n };
                let sign = if (s >> axis) & 1 == 1 { -1.0 } else { 1.0 };
                assert!(
                    (f64::from(v[axis]) - sign * mag).abs() < 6e-8,
                    "view {i} axis {axis}"
                );
            }
            let len: f64 = v.iter().map(|c| f64::from(*c).powi(2)).sum();
            assert!((len - 1.0).abs() < 2e-7);
        }
        // All 24 distinct: the smallest angle between two vertices is well above zero.
        for i in 0..VIEW_COUNT {
            for j in 0..i {
                let d: f32 = (0..3)
                    .map(|a| VIEW_DIRECTIONS[i][a] * VIEW_DIRECTIONS[j][a])
                    .sum();
                assert!(d < 0.9, "views {i} and {j} too close");
            }
        }
        assert_eq!(view_directions(), VIEW_DIRECTIONS);
    }
}

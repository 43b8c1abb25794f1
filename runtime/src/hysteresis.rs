//! Hysteresis (SPEC §4): switch to a coarser LOD only when its probability is ≤ τ − margin, and back to a
//! finer one as soon as the current one exceeds τ.

use crate::selector::{
    below, highest_or_zero, nan_selection, select_with, Query, Selection, Selector,
};

/// Per-object selection state: 4 bytes, `Copy`, no allocation. Start with [`Hysteresis::new`].
///
/// `margin` is in probability units (the same units as the threshold τ): after the object moved to a
/// finer LOD because the current one exceeded τ, a coarser LOD is taken again only once its probability
/// has dropped to τ − margin or below. A query whose probabilities jitter by less than `margin` around a
/// switch point therefore switches at most once.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Hysteresis {
    lod: u16,
    valid: bool,
}

impl Hysteresis {
    /// No LOD chosen yet: the first [`select`](Self::select) makes a plain selection.
    pub const fn new() -> Self {
        Self {
            lod: 0,
            valid: false,
        }
    }

    /// The LOD chosen last, if any.
    pub fn current(&self) -> Option<usize> {
        self.valid.then_some(usize::from(self.lod))
    }

    /// Forgets the chosen LOD (e.g. when the object is teleported or the table changes).
    pub fn reset(&mut self) {
        *self = Self::new();
    }

    fn set(&mut self, s: Selection) -> Selection {
        self.lod = u16::try_from(s.lod).unwrap_or(u16::MAX);
        self.valid = true;
        s
    }

    /// Selects with hysteresis and remembers the result.
    ///
    /// * No state yet: [`Selector::select`] with `threshold`.
    /// * Current LOD's probability > `threshold` (or `threshold` NaN): the coarsest finer LOD with
    ///   probability ≤ `threshold`, else LOD 0.
    /// * Otherwise: the coarsest coarser LOD with probability ≤ `threshold − margin` if there is one,
    ///   else stay.
    ///
    /// `margin` NaN or negative counts as 0 (plain selection, except that it never moves to a finer LOD
    /// that is not needed). A NaN query coordinate selects LOD 0. A stored LOD past the table's last (a
    /// state used with another table) counts as the last.
    pub fn select(
        &mut self,
        selector: &Selector<'_>,
        query: &Query,
        threshold: f32,
        margin: f32,
    ) -> Selection {
        let Some(c) = selector.corners(query) else {
            return self.set(nan_selection());
        };
        let table = selector.table();
        if !self.valid {
            return self.set(select_with(table, &c, threshold));
        }
        let margin = if margin > 0.0 { margin } else { 0.0 };
        let cur = usize::from(self.lod).min(table.lod_count().saturating_sub(1));
        if let Some((p, bits)) = selector.lanes(&c) {
            // The rules below on all LODs' probabilities at once (cur < LANES ≤ 32 here).
            let p_cur = p.get(cur).copied().unwrap_or(1.0);
            let lod = if p_cur <= threshold {
                // Coarsest coarser LOD with p ≤ τ − margin, else stay.
                let coarser = below(&p, bits, threshold - margin) & !((2u32 << cur) - 1);
                if coarser == 0 {
                    cur
                } else {
                    highest_or_zero(coarser)
                }
            } else {
                // Exceeds τ (or τ NaN): coarsest finer LOD ≥ 1 with p ≤ τ, else LOD 0.
                highest_or_zero(below(&p, bits, threshold) & ((1u32 << cur) - 1) & !1)
            };
            return self.set(Selection {
                lod,
                probability: p.get(lod).copied().unwrap_or(1.0),
                outside_grid: c.outside,
            });
        }
        let p_cur = c.value(table, cur);
        let at = |lod: usize, probability: f32| Selection {
            lod,
            probability,
            outside_grid: c.outside,
        };
        // Exceeds τ, or τ is NaN (`p_cur <= NaN` is false).
        let keeps = p_cur <= threshold;
        if !keeps {
            for lod in (1..cur).rev() {
                let p = c.value(table, lod);
                if p <= threshold {
                    return self.set(at(lod, p));
                }
            }
            return self.set(at(0, c.value(table, 0)));
        }
        let coarser_limit = threshold - margin;
        for lod in (cur + 1..table.lod_count()).rev() {
            let p = c.value(table, lod);
            if p <= coarser_limit {
                return self.set(at(lod, p));
            }
        }
        self.set(at(cur, p_cur))
    }
}

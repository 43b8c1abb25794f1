//! The shape of a table's probability block and its one index rule, shared by the writer, the
//! reader, the bake and the runtime: LOD fastest, then camera distance, observer distance, light.

/// Axis lengths of a table: light levels, observer distances, camera distances and LODs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Grid {
    /// Points on the light axis.
    pub lights: usize,
    /// Points on the observer-distance axis.
    pub observers: usize,
    /// Points on the camera-distance axis.
    pub cameras: usize,
    /// LODs.
    pub lods: usize,
}

impl Grid {
    /// Grid cells (`lights · observers · cameras`).
    pub const fn cells(&self) -> usize {
        self.lights * self.observers * self.cameras
    }

    /// Values of one block (`cells() · lods`): one view, or the view aggregate.
    pub const fn block_len(&self) -> usize {
        self.cells() * self.lods
    }

    /// Flat index of LOD `lod` at grid point (`light`, `obs`, `cam`) within a block:
    /// `((light · observers + obs) · cameras + cam) · lods + lod`. `None` when out of range.
    pub const fn index(&self, light: usize, obs: usize, cam: usize, lod: usize) -> Option<usize> {
        if light >= self.lights || obs >= self.observers || cam >= self.cameras || lod >= self.lods
        {
            return None;
        }
        Some(((light * self.observers + obs) * self.cameras + cam) * self.lods + lod)
    }
}

#[cfg(test)]
mod tests {
    use super::Grid;

    #[test]
    fn the_index_is_lod_fastest_then_camera_observer_light() {
        let g = Grid {
            lights: 2,
            observers: 3,
            cameras: 4,
            lods: 5,
        };
        assert_eq!(g.block_len(), 120);
        assert_eq!(g.index(0, 0, 0, 1), Some(1));
        assert_eq!(g.index(0, 0, 1, 0), Some(5));
        assert_eq!(g.index(0, 1, 0, 0), Some(20));
        assert_eq!(g.index(1, 0, 0, 0), Some(60));
        assert_eq!(g.index(1, 2, 3, 4), Some(119));
        assert_eq!(g.index(2, 0, 0, 0), None);
        assert_eq!(g.index(0, 0, 0, 5), None);
        // Every in-range point has its own index.
        let mut seen = [false; 120];
        for l in 0..2 {
            for o in 0..3 {
                for c in 0..4 {
                    for k in 0..5 {
                        let slot = g.index(l, o, c, k).and_then(|i| seen.get_mut(i));
                        assert_eq!(slot.as_deref(), Some(&false), "({l}, {o}, {c}, {k})");
                        if let Some(s) = slot {
                            *s = true;
                        }
                    }
                }
            }
        }
    }
}

//! Another display than the table's (SPEC §4), and the light level from what a renderer knows
//! (SPEC §2.1). Without either, the facetlod tools assume the table's own display and the shared
//! defaults of [`crate::viewing`].
//!
//! A table is baked for one pixel pitch `p_table` (its header's `pixel_pitch_m`; SPEC's default
//! is a 24-inch 1920×1080 panel, 0.277 mm). The metric sees an image through its pixels per
//! degree, `ppd ∝ d / p`, so an observer `d` metres from a display of pitch `p′` sees what the
//! table's observer sees at `d_table = d · p_table / p′`: [`Selector::table_observer_distance`].
//! (Only the accommodation term `r_a = 0.856·d^0.14` of the CSF is then evaluated at the other
//! distance; `docs/runtime.md` measures what that costs against a table baked at the other pitch.)
//!
//! The light level `L` of SPEC §2.1 is the display luminance of a white diffuse surface lit head-on:
//! what the display emits for it, in cd/m² (nits). An engine knows its display's white level (the
//! SDR white setting, or the HDR paper-white) and, after exposure and tone mapping, the display value
//! of such a surface: [`Display::light_level`] multiplies the two.

use crate::selector::{Query, Selector};

/// A display: the physical size of its pixels and the luminance of its white.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Display {
    /// Pixel pitch in metres (0.000277 for a 24-inch 1920×1080 panel, 0.000155 for 27-inch 4K).
    pub pixel_pitch_m: f32,
    /// Luminance of the display's white (signal 1.0 in SDR, the paper-white level in HDR), cd/m².
    pub white_nits: f32,
}

impl Display {
    /// A display of pixel pitch `pixel_pitch_m` (metres) and white level `white_nits` (cd/m²).
    pub const fn new(pixel_pitch_m: f32, white_nits: f32) -> Self {
        Self {
            pixel_pitch_m,
            white_nits,
        }
    }

    /// A flat panel from its diagonal (inches) and resolution (square pixels):
    /// `pitch = diagonal · 0.0254 m / sqrt(width² + height²)`. Zero, negative or NaN sizes give a
    /// NaN pitch (see [`Selector::table_observer_distance`]).
    pub fn from_panel(
        diagonal_inches: f32,
        width_px: f32,
        height_px: f32,
        white_nits: f32,
    ) -> Self {
        let diagonal_px = libm::sqrtf(width_px * width_px + height_px * height_px);
        let pitch = if diagonal_inches > 0.0 && width_px > 0.0 && height_px > 0.0 {
            diagonal_inches * 0.0254 / diagonal_px
        } else {
            f32::NAN
        };
        Self::new(pitch, white_nits)
    }

    /// The light level L (SPEC §2.1, cd/m²) of a scene in which a white diffuse surface lit head-on
    /// reaches `white_surface_value` of the display's white after exposure and tone mapping
    /// (display-referred linear, 0–1 in SDR; above 1 for an HDR surface brighter than paper white):
    /// `L = white_nits · white_surface_value`. Use the adaptation level of the scene, not its
    /// highlights.
    pub fn light_level(&self, white_surface_value: f32) -> f32 {
        self.white_nits * white_surface_value
    }
}

impl Selector<'_> {
    /// The table's pixel pitch in metres (its header's `pixel_pitch_m`).
    pub fn pixel_pitch(&self) -> f32 {
        self.table().metadata().pixel_pitch_m
    }

    /// The observer distance on the table's axis for an observer `observer_distance_m` metres
    /// from `display`: equal pixels per degree, `d_table = d · p_table / p′` (SPEC §4). A pitch that
    /// is not finite and > 0 gives NaN, which [`Selector::select`] answers with LOD 0 and
    /// `outside_grid` (visibility unknown).
    pub fn table_observer_distance(&self, display: &Display, observer_distance_m: f32) -> f32 {
        let p = display.pixel_pitch_m;
        if !(p > 0.0 && p.is_finite()) {
            f32::NAN
        } else if p == self.pixel_pitch() {
            // No conversion: the value passes through bit for bit (`d · p / p` is not always d).
            observer_distance_m
        } else {
            observer_distance_m * self.pixel_pitch() / p
        }
    }

    /// The query for an observer `observer_distance_m` metres from `display`, at light level
    /// `light` (cd/m², e.g. [`Display::light_level`]) and camera distance `camera_distance`
    /// (bounding radii at the table's projection, e.g. from [`Selector::camera_distance`]).
    pub fn display_query(
        &self,
        display: &Display,
        observer_distance_m: f32,
        light: f32,
        camera_distance: f32,
    ) -> Query {
        Query::new(
            light,
            self.table_observer_distance(display, observer_distance_m),
            camera_distance,
        )
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    extern crate std;

    use super::*;
    use facetlod_tables::{write_table, Metadata, TableInput};

    fn table() -> std::vec::Vec<u8> {
        write_table(&TableInput {
            light: std::vec![10.0, 100.0],
            observer: std::vec![0.5, 2.0],
            camera: std::vec![2.0, 8.0],
            triangle_counts: std::vec![5000, 500],
            metadata: Metadata::default(),
            // [light][obs][cam][lod]: LOD 1 is less visible the farther the observer.
            probabilities: std::vec![
                0.0, 0.9, 0.0, 0.5, 0.0, 0.3, 0.0, 0.1, 0.0, 0.9, 0.0, 0.5, 0.0, 0.3, 0.0, 0.1,
            ],
            per_view: None,
        })
        .unwrap()
    }

    #[test]
    fn panels_give_their_pitch() {
        // SPEC's default display: 24-inch 1920×1080 is 0.277 mm; 27-inch 4K is 0.156 mm.
        let p = Display::from_panel(24.0, 1920.0, 1080.0, 200.0).pixel_pitch_m;
        assert!((p - 0.000_276_7).abs() < 1e-7, "{p}");
        let p = Display::from_panel(27.0, 3840.0, 2160.0, 200.0).pixel_pitch_m;
        assert!((p - 0.000_155_7).abs() < 1e-7, "{p}");
        for bad in [0.0, -1.0, f32::NAN] {
            assert!(Display::from_panel(bad, 1920.0, 1080.0, 1.0)
                .pixel_pitch_m
                .is_nan());
            assert!(Display::from_panel(24.0, bad, 1080.0, 1.0)
                .pixel_pitch_m
                .is_nan());
        }
        assert_eq!(Display::new(1e-4, 250.0).light_level(0.4), 100.0);
    }

    #[test]
    fn a_finer_pitch_is_a_farther_observer_on_the_table() {
        let bytes = table();
        let s = Selector::open(&bytes).unwrap();
        let same = Display::new(s.pixel_pitch(), 100.0);
        assert_eq!(s.table_observer_distance(&same, 0.7), 0.7);
        // Half the pitch: twice the pixels per degree, the table's observer at twice the distance.
        let fine = Display::new(s.pixel_pitch() / 2.0, 100.0);
        assert!((s.table_observer_distance(&fine, 0.6) - 1.2).abs() < 1e-6);
        let q = s.display_query(&fine, 0.6, 100.0, 8.0);
        let direct = s.select(&Query::new(100.0, 1.2, 8.0), 0.2);
        assert_eq!(s.select(&q, 0.2), direct);
        // The finer display hides the facets sooner than the table's at the same distance.
        let native = s.probability(1, &Query::new(100.0, 0.6, 8.0)).unwrap();
        let converted = s.probability(1, &q).unwrap();
        assert!(converted.probability < native.probability);
        // A bad pitch: NaN, so LOD 0 with the visibility unknown.
        for bad in [0.0, -1e-4, f32::NAN, f32::INFINITY] {
            let d = Display::new(bad, 100.0);
            assert!(s.table_observer_distance(&d, 0.6).is_nan());
            let sel = s.select(&s.display_query(&d, 0.6, 100.0, 8.0), 0.5);
            assert_eq!((sel.lod, sel.outside_grid), (0, true));
        }
    }
}

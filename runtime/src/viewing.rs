//! The viewing condition every facetlod tool assumes when it is not told otherwise, defined once
//! here: the `facetlod` commands (`tune`, `select`, `export`, `report`, `lods`, `signal`, the
//! bake's perceptual LOD search), the C header (`FACETLOD_DEFAULT_*`) and the docs all use these.
//!
//! - light level `L` = [`DEFAULT_LIGHT`] (100 cd/m²: a white surface lit head-on on an office
//!   monitor, half of a typical 200-nit SDR white);
//! - observer distance `d` = [`DEFAULT_OBSERVER_M`] (0.5 m from the eye to the screen: a desk,
//!   and a point of the default bake grid);
//! - threshold `τ` = [`DEFAULT_THRESHOLD`] (an LOD may be drawn where at most a quarter of viewers
//!   would notice its faceting);
//! - the display: the table's own, i.e. the one it was baked for (its pixel pitch, vertical field
//!   of view and viewport height; the bake's default is a 24-inch 1920×1080 panel full screen with
//!   a 60° camera).
//!
//! The display rule: a camera distance `D` in bounding radii is always for the camera in force,
//! that is the vertical FOV and viewport height given, else the display preset's panel height
//! (full screen), else the table's. [`Selector::projection`](crate::Selector::projection) converts
//! between that camera and the table's axis.

/// Default light level L in cd/m² (SPEC §2.1).
pub const DEFAULT_LIGHT: f32 = 100.0;

/// Default observer distance d in metres, eye to screen.
pub const DEFAULT_OBSERVER_M: f32 = 0.5;

/// Default visibility threshold τ: the coarsest LOD whose probability of visible faceting is at
/// most τ is drawn.
pub const DEFAULT_THRESHOLD: f32 = 0.25;

/// The height of a bounding sphere on screen, as a fraction of the viewport's height, for a camera
/// `camera_distance` bounding radii from its centre with vertical field of view `fov_y_rad`:
/// `1 / (tan(fov_y/2) · sqrt(D² − 1))` (SPEC §1's `2·r_px / h`). Multiply by the viewport height
/// for pixels. `D ≤ 1` (the camera inside the sphere) gives `+∞`; NaN stays NaN.
pub fn screen_height_fraction(camera_distance: f32, fov_y_rad: f32) -> f32 {
    let d = camera_distance;
    if d.is_nan() {
        return f32::NAN;
    }
    let s = libm::sqrtf(((d - 1.0) * (d + 1.0)).max(0.0));
    1.0 / (libm::tanf(fov_y_rad * 0.5) * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_fills_the_screen_where_its_tangents_meet_the_frustum() {
        // With a 90° FOV, tan(45°) = 1: at D = sqrt(2) the sphere's height is the screen's.
        let f = screen_height_fraction(core::f32::consts::SQRT_2, 90f32.to_radians());
        assert!((f - 1.0).abs() < 1e-5, "{f}");
        // 60° FOV at D = 10: 1 / (0.57735 · 9.95) = 0.174.
        let f = screen_height_fraction(10.0, 60f32.to_radians());
        assert!((f - 0.17407).abs() < 1e-4, "{f}");
        assert!(screen_height_fraction(0.5, 1.0).is_infinite());
        assert!(screen_height_fraction(f32::NAN, 1.0).is_nan());
    }
}

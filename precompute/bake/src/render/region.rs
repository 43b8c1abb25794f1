//! Rendering a region of the window: the choice of visibility (traversal or bins) and the
//! bands of rows traced in parallel.

use rayon::prelude::*;

use super::band::BandOut;
use super::{light_direction, raster, Frame, Render, RenderError, RenderSettings, Renderer};
use crate::camera::Camera;
use crate::image::Image;

impl Renderer {
    /// Renders the camera's whole `N × N` window.
    pub fn render(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<Render, RenderError> {
        let n = camera.window;
        self.render_region(camera, settings, 0..n, 0..n)
    }

    /// Renders the part `columns × rows` of the camera's window (pixel indices of the full
    /// window), e.g. a few scanlines; pixels are exactly those of [`Renderer::render`].
    pub fn render_region(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
        columns: std::ops::Range<usize>,
        rows: std::ops::Range<usize>,
    ) -> Result<Render, RenderError> {
        self.render_region_with(camera, settings, columns, rows, None)
    }

    /// [`Renderer::render_region`] with the closest hits found by `visibility` (`None`: as
    /// [`Renderer::visibility_for`] chooses).
    pub(crate) fn render_region_with(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
        columns: std::ops::Range<usize>,
        rows: std::ops::Range<usize>,
        visibility: Option<Visibility>,
    ) -> Result<Render, RenderError> {
        settings.validate()?;
        let light = light_direction(settings, camera)?;
        let n = camera.window;
        let columns = columns.start.min(n)..columns.end.min(n);
        let rows = rows.start.min(n)..rows.end.min(n);
        let width = columns.len();
        let height = rows.len();
        let s = settings.samples_per_axis as usize;
        let ctx = Frame::new(camera, settings, light, columns.start);
        let mut value = vec![0.0f32; width * height];
        let mut coverage = vec![0.0f32; width * height];
        let mut span = vec![0.0f32; width * height];
        let visibility =
            visibility.unwrap_or_else(|| self.visibility_for((width * height * s * s) as u64));
        let (band_rows, bins) = match visibility {
            Visibility::Traverse => (BAND_ROWS, None),
            _ => {
                let grid = raster::Grid {
                    s,
                    x0: columns.start,
                    y0: rows.start,
                    width,
                    height,
                    half: ctx.half,
                    band_rows: BIN_BAND_ROWS,
                };
                let bins = match visibility {
                    #[cfg(test)]
                    Visibility::Everything => raster::Bins::everywhere(self, &grid),
                    _ => raster::Bins::new(self, &ctx.screen(), &grid),
                };
                (BIN_BAND_ROWS, Some(bins))
            }
        };
        let band = band_rows * width;
        let hits: u64 = if width == 0 {
            0
        } else {
            value
                .par_chunks_mut(band)
                .zip(coverage.par_chunks_mut(band))
                .zip(span.par_chunks_mut(band))
                .enumerate()
                .map(|(b, ((vband, cband), sband))| {
                    let out = BandOut {
                        value: vband,
                        coverage: cband,
                        span: sband,
                    };
                    let band = bins.as_ref().map(|bins| bins.band(b));
                    self.render_band(&ctx, rows.start + b * band_rows, width, out, band)
                })
                .sum()
        };
        let to_image = |d: Vec<f32>| {
            Image::from_vec(width, height, d).unwrap_or_else(|| Image::filled(0, 0, 0.0))
        };
        Ok(Render {
            value: to_image(value),
            coverage: to_image(coverage),
            span: to_image(span),
            rays: (width * height * s * s) as u64,
            hits,
        })
    }

    /// The choice [`Renderer::render_region`] makes for a region of `samples` samples: bins
    /// ([`raster`]) where the region has at least [`BIN_SAMPLES_PER_TRIANGLE`] samples per
    /// triangle, else the traversal.
    pub(crate) fn visibility_for(&self, samples: u64) -> Visibility {
        if samples >= BIN_SAMPLES_PER_TRIANGLE * self.rt.len() as u64 {
            Visibility::Bins
        } else {
            Visibility::Traverse
        }
    }
}

/// Pixel rows per parallel work item.
pub(super) const BAND_ROWS: usize = 4;

/// Pixel rows per parallel work item with bins: a triangle whose bounds span two bands is
/// listed in both, so bands taller than the traversal's halve those repeats.
pub(super) const BIN_BAND_ROWS: usize = 8;

/// Samples per triangle from which a region's closest hits are found by bins ([`raster`]):
/// each triangle then costs about as much as a few of the region's packets. Measured on the
/// bunny (docs/benchmarks/history.md#bake-benchmark).
pub(super) const BIN_SAMPLES_PER_TRIANGLE: u64 = 4;

/// How a region's closest hits are found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Visibility {
    /// A BVH traversal per packet ([`packet::trace`]).
    Traverse,
    /// Triangles sorted into bands by their image-plane bounds ([`raster`]).
    Bins,
    /// Every sample against every triangle (tests: what the bins must give).
    #[cfg(test)]
    Everything,
}

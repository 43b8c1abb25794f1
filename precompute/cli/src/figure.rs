//! Pictures for people: the images and plots that `docs/` shows and the CLI writes.
//!
//! * Image writers turn an [`Image`] into an 8-bit PNG with a fixed, documented mapping:
//!   [`save_gray`] (linear ramp between two values), [`save_signed`] (a diverging blue–white–red
//!   map symmetric about 0, for faceting signals and filtered contrast), [`save_heat`] (a
//!   viridis-like ramp over [0, 1], for visibility maps), [`save_log_magnitude`] (log₁₀ of a
//!   magnitude image, e.g. a spectrum). [`save_exr`] keeps the 32-bit float values.
//! * [`LinePlot`] draws line/point series with axes, labels and optional horizontal reference
//!   lines (e.g. a threshold) to PNG through `plotters`' bitmap backend.
//!
//! Text in plots needs a TrueType font. None is bundled: the first plot registers DejaVu Sans
//! (or Liberation Sans) from the usual system font folders, or the font named by the
//! `FACETLOD_FONT` environment variable. Without one, plots are drawn without text (axes,
//! ticks and curves only) rather than failing.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;

use facetlod_bake::image::Image;

/// Why a picture could not be written.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The image has no pixels or its size does not match its data.
    #[error("{path}: cannot write an empty or malformed {width}×{height} image")]
    BadImage {
        /// Destination file.
        path: PathBuf,
        /// Width of the offending image.
        width: usize,
        /// Height of the offending image.
        height: usize,
    },
    /// Encoding or writing the file failed.
    #[error("{path}: {source}")]
    Write {
        /// Destination file.
        path: PathBuf,
        /// The encoder's error.
        source: ::image::ImageError,
    },
    /// Drawing the plot failed.
    #[error("{path}: drawing the plot failed: {message}")]
    Plot {
        /// Destination file.
        path: PathBuf,
        /// What the plotting library said.
        message: String,
    },
}

/// The examples' output folder, created: their first argument, else the repository's
/// `docs/figures`.
#[allow(dead_code)] // The examples' only; the binary writes where its flags say.
pub fn example_out_dir() -> std::io::Result<PathBuf> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/figures").into()),
    );
    std::fs::create_dir_all(&out)?;
    Ok(out)
}

fn check(path: &Path, img: &Image) -> Result<(), FigureError> {
    if img.is_empty() {
        return Err(FigureError::BadImage {
            path: path.to_path_buf(),
            width: img.width(),
            height: img.height(),
        });
    }
    Ok(())
}

fn write_rgb(path: &Path, width: usize, height: usize, rgb: Vec<u8>) -> Result<(), FigureError> {
    let buf = ::image::RgbImage::from_raw(width as u32, height as u32, rgb).ok_or_else(|| {
        FigureError::BadImage {
            path: path.to_path_buf(),
            width,
            height,
        }
    })?;
    buf.save(path).map_err(|source| FigureError::Write {
        path: path.to_path_buf(),
        source,
    })
}

fn map_image(path: &Path, img: &Image, colour: impl Fn(f32) -> [u8; 3]) -> Result<(), FigureError> {
    check(path, img)?;
    let mut rgb = Vec::with_capacity(img.data().len() * 3);
    for &v in img.data() {
        rgb.extend_from_slice(&colour(v));
    }
    write_rgb(path, img.width(), img.height(), rgb)
}

/// `img` through `colour` as a PNG `data:` URI (for pages that embed their pictures).
pub fn png_data_uri(img: &Image, colour: impl Fn(f32) -> [u8; 3]) -> Result<String, FigureError> {
    let path = Path::new("<data uri>");
    check(path, img)?;
    let mut rgb = Vec::with_capacity(img.data().len() * 3);
    for &v in img.data() {
        rgb.extend_from_slice(&colour(v));
    }
    let bad = || FigureError::BadImage {
        path: path.to_path_buf(),
        width: img.width(),
        height: img.height(),
    };
    let buf = ::image::RgbImage::from_raw(img.width() as u32, img.height() as u32, rgb)
        .ok_or_else(bad)?;
    let mut png = std::io::Cursor::new(Vec::new());
    buf.write_to(&mut png, ::image::ImageFormat::Png)
        .map_err(|source| FigureError::Write {
            path: path.to_path_buf(),
            source,
        })?;
    Ok(format!(
        "data:image/png;base64,{}",
        facetlod_bake::scene::gltf_writer::base64_encode(png.get_ref())
    ))
}

/// The grey ramp of [`save_gray`] as a colour map.
pub fn gray(lo: f32, hi: f32) -> impl Fn(f32) -> [u8; 3] {
    let span = if hi > lo { hi - lo } else { 1.0 };
    move |v| {
        let g = unit_to_u8((v - lo) / span);
        [g, g, g]
    }
}

fn unit_to_u8(t: f32) -> u8 {
    if t.is_nan() {
        return 0;
    }
    (t.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Largest finite `|v|` in the image (0 when there is none).
pub fn max_abs(img: &Image) -> f32 {
    img.data()
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f32, |m, v| m.max(v.abs()))
}

/// Writes `img` as a grey PNG: `lo` maps to black, `hi` to white, linearly (values are
/// clamped; NaN is black). The PNG stores the ramp as sRGB-encoded bytes as they are.
pub fn save_gray(path: &Path, img: &Image, lo: f32, hi: f32) -> Result<(), FigureError> {
    let span = if hi > lo { hi - lo } else { 1.0 };
    map_image(path, img, |v| {
        let g = unit_to_u8((v - lo) / span);
        [g, g, g]
    })
}

/// The diverging colour of `t ∈ [−1, 1]`: blue (−1) → white (0) → red (+1).
pub fn diverging(t: f32) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(-1.0, 1.0) };
    let (r, g, b) = if t >= 0.0 {
        (1.0, 1.0 - 0.85 * t, 1.0 - 0.85 * t)
    } else {
        (1.0 + 0.85 * t, 1.0 + 0.85 * t, 1.0)
    };
    [unit_to_u8(r), unit_to_u8(g), unit_to_u8(b)]
}

/// Writes a signed image with the [`diverging`] map, `±scale` at the ends. With `scale = None`
/// the image's own largest `|v|` is used (returned, so a caption can state it).
pub fn save_signed(path: &Path, img: &Image, scale: Option<f32>) -> Result<f32, FigureError> {
    let scale = scale
        .filter(|s| s.is_finite() && *s > 0.0)
        .unwrap_or_else(|| max_abs(img).max(f32::MIN_POSITIVE));
    map_image(path, img, |v| diverging(v / scale))?;
    Ok(scale)
}

/// Viridis-like colour of `t ∈ [0, 1]` (piecewise-linear through five of viridis' key colours;
/// perceptually ordered dark blue → green → yellow). NaN maps to black.
pub fn heat(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.267, 0.005, 0.329],
        [0.230, 0.322, 0.546],
        [0.128, 0.567, 0.551],
        [0.369, 0.789, 0.383],
        [0.993, 0.906, 0.144],
    ];
    if t.is_nan() {
        return [0, 0, 0];
    }
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f32;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    [
        unit_to_u8(a[0] + (b[0] - a[0]) * f),
        unit_to_u8(a[1] + (b[1] - a[1]) * f),
        unit_to_u8(a[2] + (b[2] - a[2]) * f),
    ]
}

/// Writes a [0, 1] image (a visibility map, a probability) with the [`heat`] ramp.
pub fn save_heat(path: &Path, img: &Image) -> Result<(), FigureError> {
    map_image(path, img, heat)
}

/// Writes `log₁₀(magnitude)` with the [`heat`] ramp over `decades` decades below the image's
/// maximum (e.g. a spectrum's magnitude with `decades = 6`). Zero maps to the bottom.
pub fn save_log_magnitude(path: &Path, img: &Image, decades: f32) -> Result<(), FigureError> {
    let top = max_abs(img).max(f32::MIN_POSITIVE).log10();
    let decades = if decades > 0.0 { decades } else { 6.0 };
    map_image(path, img, |v| {
        let l = v.abs().max(f32::MIN_POSITIVE).log10();
        heat((l - (top - decades)) / decades)
    })
}

/// Writes the 32-bit float values as a single-layer OpenEXR (the value in R, G and B).
pub fn save_exr(path: &Path, img: &Image) -> Result<(), FigureError> {
    check(path, img)?;
    let data: Vec<f32> = img.data().iter().flat_map(|&v| [v, v, v]).collect();
    let buf = ::image::Rgb32FImage::from_raw(img.width() as u32, img.height() as u32, data)
        .ok_or_else(|| FigureError::BadImage {
            path: path.to_path_buf(),
            width: img.width(),
            height: img.height(),
        })?;
    ::image::DynamicImage::ImageRgb32F(buf)
        .save_with_format(path, ::image::ImageFormat::OpenExr)
        .map_err(|source| FigureError::Write {
            path: path.to_path_buf(),
            source,
        })
}

/// Nearest-neighbour enlargement by an integer factor (small images stay legible in docs).
pub fn upscale(img: &Image, factor: usize) -> Image {
    let factor = factor.max(1);
    let (w, h) = (img.width() * factor, img.height() * factor);
    let mut out = Image::filled(w, h, 0.0);
    for (k, v) in out.data_mut().iter_mut().enumerate() {
        *v = img.get((k % w) / factor, (k / w) / factor).unwrap_or(0.0);
    }
    out
}

/// Places images side by side (top-aligned) with `gap` pixels of `fill` between them.
pub fn hstack(images: &[&Image], gap: usize, fill: f32) -> Image {
    let height = images.iter().map(|im| im.height()).max().unwrap_or(0);
    let width =
        images.iter().map(|im| im.width()).sum::<usize>() + gap * images.len().saturating_sub(1);
    let mut out = Image::filled(width, height, fill);
    let mut x0 = 0;
    for im in images {
        for j in 0..im.height() {
            let src = im.row(j);
            let start = j * width + x0;
            if let Some(dst) = out.data_mut().get_mut(start..start + src.len()) {
                dst.copy_from_slice(src);
            }
        }
        x0 += im.width() + gap;
    }
    out
}

/// How a [`Series`] is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Mark {
    /// A polyline through the points.
    #[default]
    Line,
    /// A small filled circle at each point.
    Points,
    /// A hollow circle at each point.
    Ring,
    /// A filled triangle at each point.
    Triangle,
    /// A cross at each point.
    Cross,
}

impl Mark {
    /// The point marks in the order that series of points (e.g. one per threshold) take them.
    pub const POINTS: [Mark; 4] = [Mark::Points, Mark::Ring, Mark::Triangle, Mark::Cross];
}

/// Dash length, gap (pixels) and grey level of the k-th horizontal reference line: every line of
/// a plot (and its legend entry) looks different, so several thresholds stay apart.
const HLINE_STYLES: [(i32, i32, u8); 4] = [(8, 5, 110), (2, 4, 30), (16, 4, 150), (6, 2, 70)];

/// How a legend entry's sample is drawn.
enum Sample {
    Line(RGBColor),
    Dashed(i32, i32, RGBColor),
    Marker(Mark, RGBColor),
}

/// One curve of a [`LinePlot`].
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// `(x, y)` points, in drawing order; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// Line or points.
    pub mark: Mark,
    /// Its colour (default: the palette's, by position).
    pub colour: Option<RGBColor>,
}

impl Series {
    /// A polyline series.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            points,
            mark: Mark::Line,
            colour: None,
        }
    }

    /// A point series.
    pub fn points(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            points,
            mark: Mark::Points,
            colour: None,
        }
    }
}

/// A 2-D line plot with labelled axes, written as PNG.
#[derive(Clone, Debug)]
pub struct LinePlot {
    /// Caption above the plot.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Logarithmic x axis (non-positive x values are skipped).
    pub x_log: bool,
    /// Logarithmic y axis (non-positive y values are skipped).
    pub y_log: bool,
    /// x range; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// y range; `None` fits the data.
    pub y_range: Option<(f64, f64)>,
    /// Horizontal reference lines `(y, label)`, drawn dashed in grey.
    pub hlines: Vec<(f64, String)>,
    /// The curves.
    pub series: Vec<Series>,
    /// Picture size in pixels.
    pub size: (u32, u32),
}

impl Default for LinePlot {
    fn default() -> Self {
        Self {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            x_log: false,
            y_log: false,
            x_range: None,
            y_range: None,
            hlines: Vec::new(),
            series: Vec::new(),
            size: (900, 600),
        }
    }
}

/// Registers a system sans-serif font with plotters once; `false` when none was found.
fn font_available() -> bool {
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        let mut candidates: Vec<PathBuf> = Vec::new();
        if let Some(p) = std::env::var_os("FACETLOD_FONT") {
            candidates.push(PathBuf::from(p));
        }
        for p in [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
            "/Library/Fonts/Arial.ttf",
            "C:\\Windows\\Fonts\\arial.ttf",
        ] {
            candidates.push(PathBuf::from(p));
        }
        for path in candidates {
            if let Ok(bytes) = std::fs::read(&path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// Okabe & Ito's colour-blind-safe qualitative palette (blue, vermillion, bluish green, orange,
/// reddish purple, sky blue, yellow, black), so that curves stay distinguishable for readers with
/// any common colour-vision deficiency.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(230, 159, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(240, 228, 66),
    RGBColor(0, 0, 0),
];

/// Tick values for a logarithmic axis over `[lo, hi]`: the 1–2–5 values, or every integer
/// multiple of a power of ten where those are fewer than three; at most `max` (every k-th).
pub fn log_ticks(lo: f64, hi: f64, max: usize) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Vec::new();
    }
    let pick = |mantissas: &[f64]| {
        let mut out = Vec::new();
        let mut e = lo.log10().floor() as i32;
        while 10f64.powi(e) <= hi {
            for &m in mantissas {
                let v = m * 10f64.powi(e);
                if v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9) {
                    out.push(v);
                }
            }
            e += 1;
        }
        out
    };
    let mut t = pick(&[1.0, 2.0, 5.0]);
    if t.len() < 3 {
        t = pick(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    }
    let k = t.len().div_ceil(max.max(1)).max(1);
    t.into_iter().step_by(k).collect()
}

/// A tick value as text: three decimals at most, no trailing zeros (`2`, `0.5`, `100`).
pub fn tick_text(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn finite_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return if log { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    if hi == lo {
        return if log {
            (lo / 2.0, hi * 2.0)
        } else {
            (lo - 0.5, hi + 0.5)
        };
    }
    if log {
        (lo, hi)
    } else {
        let pad = 0.04 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

impl LinePlot {
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let xs = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.0));
        let ys = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .chain(self.hlines.iter().map(|h| h.0));
        (
            self.x_range.unwrap_or_else(|| finite_range(xs, self.x_log)),
            self.y_range.unwrap_or_else(|| finite_range(ys, self.y_log)),
        )
    }

    /// Draws the plot to a PNG file.
    pub fn save_png(&self, path: &Path) -> Result<(), FigureError> {
        let (w, h) = (self.size.0.max(64), self.size.1.max(64));
        let mut rgb = vec![255u8; (w * h * 3) as usize];
        let text = font_available();
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            let plot_err = |e: &dyn std::fmt::Display| FigureError::Plot {
                path: path.to_path_buf(),
                message: e.to_string(),
            };
            self.draw_scaled(&root, text).map_err(|e| plot_err(&e))?;
            root.present().map_err(|e| plot_err(&e))?;
        }
        write_rgb(path, w as usize, h as usize, rgb)
    }

    /// Draws the plot as an SVG document (text as SVG `<text>`, laid out with the same system font
    /// as the PNGs; without one, no text), for pages that embed it inline.
    pub fn to_svg(&self) -> Result<String, FigureError> {
        let (w, h) = (self.size.0.max(64), self.size.1.max(64));
        let mut svg = String::new();
        // plotters measures text with the registered font even for SVG output.
        let text = font_available();
        {
            let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
            let plot_err = |e: &dyn std::fmt::Display| FigureError::Plot {
                path: PathBuf::from("<svg>"),
                message: e.to_string(),
            };
            root.fill(&WHITE).map_err(|e| plot_err(&e))?;
            self.draw_scaled(&root, text).map_err(|e| plot_err(&e))?;
            root.present().map_err(|e| plot_err(&e))?;
        }
        Ok(svg)
    }

    /// Whether the plot is a small multiple: smaller text, fewer ticks.
    fn compact(&self) -> bool {
        self.size.0 < 400 || self.size.1 < 300
    }

    /// The legend's entries: named curves, then the reference lines, then named point series.
    fn legend_entries(&self) -> Vec<(&str, Sample)> {
        let colour = |k: usize, s: &Series| s.colour.unwrap_or(PALETTE[k % PALETTE.len()]);
        let named = |mark: bool| {
            self.series
                .iter()
                .enumerate()
                .filter(move |(_, s)| !s.name.is_empty() && (s.mark != Mark::Line) == mark)
        };
        let mut out: Vec<(&str, Sample)> = named(false)
            .map(|(k, s)| (s.name.as_str(), Sample::Line(colour(k, s))))
            .collect();
        for (k, (_, label)) in self.hlines.iter().enumerate() {
            if !label.is_empty() {
                let (dash, gap, g) = HLINE_STYLES[k % HLINE_STYLES.len()];
                out.push((label.as_str(), Sample::Dashed(dash, gap, RGBColor(g, g, g))));
            }
        }
        out.extend(
            named(true).map(|(k, s)| (s.name.as_str(), Sample::Marker(s.mark, colour(k, s)))),
        );
        out
    }

    /// [`Self::draw`] on linear or log axes as the plot asks (log axes with 1–2–5 key points).
    fn draw_scaled<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
        text: bool,
    ) -> Result<(), String> {
        let ((x0, x1), (y0, y1)) = self.ranges();
        let n = if self.compact() { 5 } else { 10 };
        let (xt, yt) = (log_ticks(x0, x1, n), log_ticks(y0, y1, n));
        match (self.x_log, self.y_log) {
            (false, false) => self.draw(root, x0..x1, y0..y1, text),
            (true, false) => {
                let x = (x0..x1).log_scale().with_key_points(xt);
                self.draw(root, x, y0..y1, text)
            }
            (false, true) => {
                let y = (y0..y1).log_scale().with_key_points(yt);
                self.draw(root, x0..x1, y, text)
            }
            (true, true) => {
                let x = (x0..x1).log_scale().with_key_points(xt);
                let y = (y0..y1).log_scale().with_key_points(yt);
                self.draw(root, x, y, text)
            }
        }
    }

    /// Draws the plot on `root`: the chart on the left, the legend (if any entry is named) in a
    /// column on its right, outside the plotting area, so that it never covers a curve.
    fn draw<DB, X, Y>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
        x: X,
        y: Y,
        text: bool,
    ) -> Result<(), String>
    where
        DB: DrawingBackend,
        X: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
        Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
        X::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
        Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
    {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        let compact = self.compact();
        let (font, caption) = if compact { (11, 13) } else { (15, 22) };
        let entries = if text {
            self.legend_entries()
        } else {
            Vec::new()
        };
        let legend_width = entries
            .iter()
            .map(|(label, _)| {
                root.estimate_text_size(label, &TextStyle::from(("sans-serif", font).into_font()))
                    .map_or(120, |s| s.0)
            })
            .max()
            .map_or(0, |w| w + 48);
        let (w, _) = root.dim_in_pixel();
        let (area, legend) = root.split_horizontally(w.saturating_sub(legend_width) as i32);
        let mut builder = ChartBuilder::on(&area);
        builder.margin(if compact { 8 } else { 18 });
        if text {
            let (xa, ya) = if compact { (30, 40) } else { (48, 64) };
            builder
                .caption(&self.title, ("sans-serif", caption))
                .x_label_area_size(xa)
                .y_label_area_size(ya);
        } else {
            builder.x_label_area_size(8).y_label_area_size(8);
        }
        let mut chart = builder.build_cartesian_2d(x, y).map_err(|x| e(&x))?;
        let mut mesh = chart.configure_mesh();
        if text {
            mesh.x_desc(&self.x_label)
                .y_desc(&self.y_label)
                .label_style(("sans-serif", font))
                .axis_desc_style(("sans-serif", font));
            if compact {
                mesh.x_labels(5).y_labels(3);
            }
            if self.x_log {
                mesh.x_label_formatter(&|v: &f64| tick_text(*v));
            }
            if self.y_log {
                mesh.y_label_formatter(&|v: &f64| tick_text(*v));
            }
        } else {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.draw().map_err(|x| e(&x))?;

        let log_ok = |p: &(f64, f64)| {
            p.0.is_finite()
                && p.1.is_finite()
                && (!self.x_log || p.0 > 0.0)
                && (!self.y_log || p.1 > 0.0)
        };
        let (xr, _) = self.ranges();
        for (k, (value, _)) in self.hlines.iter().enumerate() {
            let (dash, gap, g) = HLINE_STYLES[k % HLINE_STYLES.len()];
            let pts = vec![(xr.0, *value), (xr.1, *value)];
            let style = RGBColor(g, g, g).stroke_width(2);
            chart
                .draw_series(DashedLineSeries::new(pts, dash, gap, style))
                .map_err(|x| e(&x))?;
        }
        for (k, s) in self.series.iter().enumerate() {
            let colour = s.colour.unwrap_or(PALETTE[k % PALETTE.len()]);
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(log_ok).collect();
            match s.mark {
                Mark::Line => chart
                    .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
                    .map(|_| ()),
                Mark::Points => chart
                    .draw_series(pts.into_iter().map(|p| Circle::new(p, 4, colour.filled())))
                    .map(|_| ()),
                Mark::Ring => chart
                    .draw_series(
                        pts.into_iter()
                            .map(|p| Circle::new(p, 5, colour.stroke_width(2))),
                    )
                    .map(|_| ()),
                Mark::Triangle => chart
                    .draw_series(
                        pts.into_iter()
                            .map(|p| TriangleMarker::new(p, 6, colour.filled())),
                    )
                    .map(|_| ()),
                Mark::Cross => chart
                    .draw_series(
                        pts.into_iter()
                            .map(|p| Cross::new(p, 5, colour.stroke_width(2))),
                    )
                    .map(|_| ()),
            }
            .map_err(|x| e(&x))?;
        }
        draw_legend(
            &legend,
            &entries,
            font,
            if text { 18 + caption + 12 } else { 18 },
        )
    }
}

/// The legend column: one row per entry, its sample then its text.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(&str, Sample)],
    font: i32,
    top: i32,
) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    let row = font + 9;
    for (k, (label, sample)) in entries.iter().enumerate() {
        let (x, y) = (6, top + k as i32 * row + font / 2);
        match *sample {
            Sample::Line(c) => area
                .draw(&PathElement::new(
                    vec![(x, y), (x + 24, y)],
                    c.stroke_width(3),
                ))
                .map_err(|x| e(&x))?,
            Sample::Dashed(dash, gap, c) => {
                let mut x0 = x;
                while x0 < x + 24 {
                    let x1 = (x0 + dash).min(x + 24);
                    area.draw(&PathElement::new(vec![(x0, y), (x1, y)], c.stroke_width(2)))
                        .map_err(|x| e(&x))?;
                    x0 = x1 + gap;
                }
            }
            Sample::Marker(mark, c) => {
                let p = (x + 12, y);
                match mark {
                    Mark::Line | Mark::Points => area.draw(&Circle::new(p, 4, c.filled())),
                    Mark::Ring => area.draw(&Circle::new(p, 5, c.stroke_width(2))),
                    Mark::Triangle => area.draw(&TriangleMarker::new(p, 6, c.filled())),
                    Mark::Cross => area.draw(&Cross::new(p, 5, c.stroke_width(2))),
                }
                .map_err(|x| e(&x))?;
            }
        }
        area.draw(&Text::new(
            label.to_string(),
            (x + 32, y - font / 2 - 1),
            ("sans-serif", font).into_font().color(&BLACK),
        ))
        .map_err(|x| e(&x))?;
    }
    Ok(())
}

#[cfg(test)]
#[path = "figure_tests.rs"]
mod tests;

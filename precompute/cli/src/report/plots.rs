//! The report's pictures: probability plots, the chosen-LOD maps, the views' map and the "why"
//! renders. Every plot has both axes labelled and ticked (a test reads the SVG).

use std::fmt::Write as _;

use facetlod_bake::tune::Sweep;
use facetlod_runtime::{Query, Selector, VIEW_DIRECTIONS};

use super::page::Camera;
use super::Options;
use crate::figure::{LinePlot, Mark, Series, PALETTE};

fn rgb(c: plotters::style::RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// Probability against camera distance per LOD at `(L, d shown, d on the table's axis)`: each
/// threshold dashed (its own dash), each threshold's switch points (its own marker).
pub(super) fn plot(
    selector: &Selector<'_>,
    cam: &Camera,
    sweep: &Sweep<'_>,
    (light, observer, table_observer): (f32, f32, f32),
    thresholds: &[f32],
    size: (u32, u32),
) -> anyhow::Result<String> {
    let small = size.0 < 400;
    let (x_label, y_label) = if small {
        ("camera distance D (radii, log)", "probability")
    } else {
        (
            "camera distance D (bounding radii, log)",
            "probability of visibility",
        )
    };
    let mut p = LinePlot {
        title: format!("L = {light} cd/m², d = {observer} m"),
        x_label: x_label.into(),
        y_label: y_label.into(),
        x_log: true,
        y_range: Some((0.0, 1.0)),
        size,
        ..LinePlot::default()
    };
    for (lod, t) in sweep.triangles().iter().enumerate() {
        let pts = sweep
            .distances()
            .iter()
            .map(|&d| {
                let p = sweep.probability(lod, d).map_or(f64::NAN, f64::from);
                (f64::from(cam.distance(d)), p)
            })
            .collect();
        let name = if small {
            String::new()
        } else {
            format!("LOD {lod} ({t} tris)")
        };
        p.series.push(Series::line(name, pts));
    }
    for (k, &t) in thresholds.iter().enumerate() {
        let label = |s: &str| {
            if small {
                String::new()
            } else {
                format!("{s}τ = {t}")
            }
        };
        p.hlines.push((f64::from(t), label("")));
        let mut d = vec![0f32; selector.lod_count().saturating_sub(1)];
        selector.switch_distances(light, table_observer, t, &mut d);
        let pts = d
            .iter()
            .filter(|x| x.is_finite())
            .map(|&x| (f64::from(cam.distance(x)), f64::from(t)))
            .collect();
        let mut s = Series::points(label("switch, "), pts);
        s.mark = Mark::POINTS[k % Mark::POINTS.len()];
        s.colour = Some(plotters::style::RGBColor(0, 0, 0));
        p.series.push(s);
    }
    Ok(p.to_svg()? + "\n")
}

/// The LOD colours' legend.
fn legend(lods: usize) -> String {
    (0..lods)
        .map(|k| {
            format!(
                "<span class=\"swatch\" style=\"background:{}\"></span>LOD {k}",
                rgb(PALETTE[k % PALETTE.len()])
            )
        })
        .collect()
}

/// The section of chosen-LOD maps, one per light level of the table, for threshold `t`.
pub(super) fn lod_maps(selector: &Selector<'_>, cam: &Camera, t: f32) -> String {
    let mut h = format!(
        "<section id=\"lod-map\"><h2>The LOD the runtime picks (τ = {t})</h2>\n<p>{}</p>\n",
        legend(selector.lod_count())
    );
    for l in selector.table().light_axis().iter() {
        h += &lod_map(selector, cam, l, t);
    }
    h + "</section>\n"
}

const TEXT: &str = "font-size=\"11\" font-family=\"sans-serif\"";

/// The chosen LOD over camera distance (x, log) × observer distance (y, the table's axis) at
/// light `light`, with ticks on both axes.
fn lod_map(selector: &Selector<'_>, cam: &Camera, light: f32, t: f32) -> String {
    let table = selector.table();
    let (axis, obs) = (table.camera_axis(), table.observer_axis());
    let (d0, d1) = (
        cam.distance(axis.get(0).unwrap_or(2.0)),
        cam.distance(axis.get(axis.len() - 1).unwrap_or(2.0)),
    );
    let (o0, o1) = (
        obs.get(0).unwrap_or(0.5),
        obs.get(obs.len() - 1).unwrap_or(0.5),
    );
    let (nx, ny, cw, ch, left, top) = (80usize, 30usize, 8.0, 7.0, 86.0, 24.0);
    let (pw, ph) = (nx as f64 * cw, ny as f64 * ch);
    let (w, hgt) = (left + pw + 24.0, top + ph + 44.0);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{hgt}\" role=\"img\" \
         aria-label=\"chosen LOD at L = {light}\"><text x=\"{left}\" y=\"16\" font-size=\"13\" \
         font-family=\"sans-serif\">L = {light} cd/m²</text>"
    );
    for iy in 0..ny {
        // Top row: the farthest observer.
        let o = o1 - (o1 - o0) * (iy as f32 + 0.5) / ny as f32;
        for ix in 0..nx {
            let d = d0 * (d1 / d0).powf((ix as f32 + 0.5) / nx as f32);
            let lod = selector
                .select(&Query::new(light, o, cam.table_distance(d)), t)
                .lod;
            let _ = write!(
                s,
                "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{cw}\" height=\"{ch}\" fill=\"{}\"/>",
                left + ix as f64 * cw,
                top + iy as f64 * ch,
                rgb(PALETTE[lod % PALETTE.len()])
            );
        }
    }
    let bottom = top + ph;
    // x ticks: 1–2–5 values of D (figure::log_ticks), placed in log D.
    for v in crate::figure::log_ticks(f64::from(d0), f64::from(d1), 10) {
        let x = left + pw * (v / f64::from(d0)).ln() / f64::from(d1 / d0).ln();
        let _ = write!(
            s,
            "<line x1=\"{x:.1}\" y1=\"{bottom}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#333\"/>\
             <text x=\"{x:.1}\" y=\"{:.1}\" {TEXT} text-anchor=\"middle\">{}</text>",
            bottom + 4.0,
            bottom + 15.0,
            crate::figure::tick_text(v)
        );
    }
    // y ticks: the table's observer distances (at most about eight).
    let n = obs.len();
    let step = n.div_ceil(8).max(1);
    for (k, o) in obs.iter().enumerate() {
        if k % step != 0 && k != n - 1 {
            continue;
        }
        let y = if o1 > o0 {
            top + ph * f64::from((o1 - o) / (o1 - o0))
        } else {
            top + ph / 2.0
        };
        let _ = write!(
            s,
            "<line x1=\"{:.1}\" y1=\"{y:.1}\" x2=\"{left}\" y2=\"{y:.1}\" stroke=\"#333\"/>\
             <text x=\"{:.1}\" y=\"{:.1}\" {TEXT} text-anchor=\"end\">{o}</text>",
            left - 4.0,
            left - 6.0,
            y + 4.0
        );
    }
    let (cx, cy) = (left + pw / 2.0, top + ph / 2.0);
    let _ = writeln!(
        s,
        "<text x=\"{cx:.0}\" y=\"{:.0}\" {TEXT} text-anchor=\"middle\">camera distance D \
         (bounding radii, log)</text><text x=\"14\" y=\"{cy:.0}\" {TEXT} text-anchor=\"middle\" \
         transform=\"rotate(-90 14 {cy:.0})\">observer distance d (m)</text></svg>",
        bottom + 34.0
    );
    s
}

/// The 24 views' worst probability at the switch distances, on a map of their directions.
pub(super) fn views(selector: &Selector<'_>, sweep: &Sweep<'_>, o: &Options, t: f32) -> String {
    let r = sweep.analyse(t);
    let m = selector.table().metadata();
    let mut rows: Vec<(usize, f32)> = Vec::new();
    for (k, dir) in VIEW_DIRECTIONS.iter().enumerate() {
        if !m.renders_view(k) {
            continue;
        }
        let worst = r
            .switch_distances
            .iter()
            .enumerate()
            .filter(|(_, d)| d.is_finite())
            .filter_map(|(j, &d)| {
                let q = Query::new(o.light, o.table_observer, d).with_view_direction(*dir);
                selector.probability(j + 1, &q).map(|e| e.probability)
            })
            .fold(0f32, f32::max);
        rows.push((k, worst));
    }
    let (w, hgt) = (720.0, 300.0);
    let mut s = format!(
        "<p>For τ = {t}: each view's highest probability over the LODs at their switch \
         distances (the aggregate is ≤ τ there). Position: azimuth (x) and elevation (y) of the \
         direction from the object to the camera.</p>\n<svg xmlns=\"http://www.w3.org/2000/svg\" \
         width=\"{w}\" height=\"{hgt}\" role=\"img\" aria-label=\"per-view probabilities\">\
         <rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{hgt}\" fill=\"#fafafa\" stroke=\"#ccc\"/>"
    );
    for &(k, p) in &rows {
        let [x, y, z] = VIEW_DIRECTIONS[k];
        let az = f64::from(x).atan2(f64::from(z));
        let n = f64::from(x * x + y * y + z * z).sqrt();
        let el = (f64::from(y) / n).asin();
        let cx = w / 2.0 + az / std::f64::consts::PI * (w / 2.0 - 40.0);
        let cy = hgt / 2.0 - el / std::f64::consts::FRAC_PI_2 * (hgt / 2.0 - 30.0);
        let c = crate::figure::heat(p.clamp(0.0, 1.0));
        let _ = write!(
            s,
            "<circle cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"16\" fill=\"rgb({},{},{})\" stroke=\"#333\"/>\
             <text x=\"{cx:.1}\" y=\"{:.1}\" font-size=\"10\" font-family=\"sans-serif\" \
             text-anchor=\"middle\">{k}: {p:.2}</text>",
            c[0],
            c[1],
            c[2],
            cy + 28.0
        );
    }
    let _ = write!(
        s,
        "<text x=\"{:.0}\" y=\"{:.0}\" {TEXT} text-anchor=\"middle\">azimuth (−180° to 180°) →\
         </text><text x=\"12\" y=\"{:.0}\" {TEXT} text-anchor=\"middle\" transform=\"rotate(-90 \
         12 {:.0})\">elevation (−90° to 90°) →</text>",
        w / 2.0,
        hgt - 6.0,
        hgt / 2.0,
        hgt / 2.0
    );
    s += "</svg>\n<table id=\"hardest\"><tr><th>view</th><th>direction</th><th>highest probability</th></tr>\n";
    let mut sorted = rows.clone();
    sorted.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    for (k, p) in sorted.iter().take(6) {
        let [x, y, z] = VIEW_DIRECTIONS[*k];
        let _ = writeln!(
            s,
            "<tr><td>{k}</td><td>({x:.2}, {y:.2}, {z:.2})</td><td data-view=\"{k}\">{p:.3}</td></tr>"
        );
    }
    s + "</table>\n"
}

/// Each LOD at its switch distance (first threshold) from its hardest view: the reference, the
/// LOD, the faceting signal and the visibility map, rendered and scored as the bake did
/// (`BakeSettings::from_metadata`), with the probability the render gives.
pub(super) fn why(
    selector: &Selector<'_>,
    sweep: &Sweep<'_>,
    o: &Options,
    chain: &facetlod_bake::bake::Chain,
    t: f32,
) -> anyhow::Result<String> {
    use facetlod_bake::config::BakeSettings;
    use facetlod_bake::score::Scorer;

    let table = selector.table();
    let s = BakeSettings::from_metadata(&table.metadata(), table.has_per_view());
    let reference = chain
        .reference()
        .ok_or_else(|| anyhow::anyhow!("the chain has no model"))?;
    let viewing = s.viewing(f64::from(o.light), f64::from(o.table_observer));
    let dirs = facetlod_bake::camera::view_directions();
    let mut h = format!(
        "<p>For τ = {t}, each LOD at the distance where it switches in, from the view where its \
         faceting is most visible, rendered and scored as the bake did (L = {} cd/m², d = {} m \
         on the table's axis). Grey: the renders; blue–red: the faceting signal (the LOD minus the \
         reference after the cube-root nonlinearity); dark–yellow: the visibility map.</p>\n",
        o.light, o.table_observer
    );
    let report = sweep.analyse(t);
    for (j, &d) in report.switch_distances.iter().enumerate() {
        let lod = j + 1;
        if !d.is_finite() {
            continue;
        }
        let Some(model) = chain.lods.get(lod) else {
            continue;
        };
        let scorer = Scorer::pair("report", reference, &chain.names[lod], model, &s)?;
        let views: Vec<usize> = (0..dirs.len())
            .filter(|&v| table.metadata().renders_view(v))
            .collect();
        // The hardest view: from the table's per-view values when it keeps them, else rendered.
        let score = |k: usize| -> anyhow::Result<(f32, Vec<String>)> {
            let scored = scorer.score(k, f64::from(d), std::slice::from_ref(&viewing), true)?;
            let maps = scored.maps.expect("scored with maps");
            let r_ref = maps.reference;
            let lod_maps = maps.lods.into_iter().next().expect("one LOD");
            let (r_lod, signal) = (lod_maps.render, lod_maps.signal);
            let ev = lod_maps
                .cells
                .into_iter()
                .next()
                .expect("one viewing condition");
            let p = ev.probabilities.get(s.aggregator) as f32;
            let w = r_ref.value.width();
            let factor = (240 / w.max(1)).max(1);
            let up = |img: &facetlod_bake::image::Image| crate::figure::upscale(img, factor);
            let vmax = r_ref
                .value
                .data()
                .iter()
                .chain(r_lod.value.data())
                .fold(0f32, |m, &v| m.max(v))
                .max(1e-6);
            let smax = crate::figure::max_abs(&signal).max(f32::MIN_POSITIVE);
            let pics = vec![
                crate::figure::png_data_uri(&up(&r_ref.value), crate::figure::gray(0.0, vmax))?,
                crate::figure::png_data_uri(&up(&r_lod.value), crate::figure::gray(0.0, vmax))?,
                crate::figure::png_data_uri(&up(&signal), |v| crate::figure::diverging(v / smax))?,
                crate::figure::png_data_uri(&up(&ev.visibility), crate::figure::heat)?,
            ];
            Ok((p, pics))
        };
        let (k, (p, pics)) = if table.has_per_view() {
            let k = views
                .iter()
                .copied()
                .max_by(|&a, &b| {
                    let pv = |v: usize| {
                        let q = Query::new(o.light, o.table_observer, d)
                            .with_view_direction(VIEW_DIRECTIONS[v]);
                        selector.probability(lod, &q).map_or(0.0, |e| e.probability)
                    };
                    pv(a).total_cmp(&pv(b)).then(b.cmp(&a))
                })
                .unwrap_or(0);
            (k, score(k)?)
        } else {
            let mut best: Option<(usize, (f32, Vec<String>))> = None;
            for &k in &views {
                let r = score(k)?;
                if best.as_ref().is_none_or(|(_, b)| r.0 > b.0) {
                    best = Some((k, r));
                }
            }
            best.ok_or_else(|| anyhow::anyhow!("the table renders no view"))?
        };
        let _ = write!(
            h,
            "<figure class=\"why\" data-lod=\"{lod}\" data-view=\"{k}\" data-probability=\"{p}\">\
             <figcaption>LOD {lod} ({} triangles) at D = {d:.3}, view {k}: probability {p:.3} for \
             this view (the table's view aggregate is τ = {t} there)</figcaption>",
            model.triangle_count()
        );
        for (pic, label) in pics
            .iter()
            .zip(["reference", "LOD", "faceting signal", "visibility"])
        {
            let _ = write!(
                h,
                "<img src=\"{pic}\" alt=\"{label}, LOD {lod}, view {k}\" title=\"{label}\" width=\"240\" height=\"240\" style=\"image-rendering:pixelated;margin:2px\">"
            );
        }
        h += "</figure>\n";
    }
    Ok(h)
}

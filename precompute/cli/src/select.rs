//! `facetlod select TABLE --light L --observer d --distance D --threshold T`: the chosen LOD and
//! its probability, computed by the `facetlod-runtime` crate itself (so it is exactly what a
//! renderer linking the runtime gets).

use std::path::PathBuf;

use clap::Args;
use facetlod_runtime::{camera_distance_in_radii, viewing, Query};

use crate::check;

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod select bunny.facetlod --light 100 --observer 0.5 --distance 12 --threshold 0.25
  facetlod select bunny.facetlod --light 30 --observer 0.7 --distance 8 --fov 90 --viewport 1440 --threshold 0.1
  facetlod select bunny.facetlod --light 100 --observer 0.5 --world-distance 30 --radius 1.5 --threshold 0.25
  facetlod select bunny.facetlod --light 100 --observer 0.5 --distance 6 --threshold 0.25 --json
  facetlod select bunny.facetlod --display desktop-4k-27 --distance 12 --threshold 0.25
  facetlod select bunny.facetlod --display tv-4k-65 --observer 3 --distance 12 --threshold 0.25";

/// `facetlod select`.
#[derive(Debug, Args)]
#[command(
    mut_arg("light", |a| a.help("Light level L in cd/m², the display luminance of a white surface \
        lit head-on (default 100, or the --display preset's)")),
    mut_arg("observer", |a| a.help("Observer distance d in metres, eye to screen (default 0.5, \
        or the --display preset's)"))
)]
pub struct SelectArgs {
    /// The table file.
    pub table: PathBuf,
    /// The viewing condition, the display and the camera (default: the table's own pitch, FOV
    /// and viewport).
    #[command(flatten)]
    pub viewing: crate::display::ViewingArgs,
    /// Camera distance D in bounding radii for the camera in force (--fov, --viewport, the
    /// --display preset's panel, else the table's projection).
    #[arg(long, value_name = "D", required_unless_present = "world_distance")]
    pub distance: Option<f32>,
    /// Camera-to-centre distance in world units (with --radius) instead of --distance.
    #[arg(
        long,
        value_name = "W",
        requires = "radius",
        conflicts_with = "distance"
    )]
    pub world_distance: Option<f32>,
    /// The object's world bounding radius (with --world-distance).
    #[arg(long, value_name = "R", requires = "world_distance")]
    pub radius: Option<f32>,
    /// Visibility threshold τ: the coarsest LOD with probability ≤ τ is chosen (default 0.25).
    #[arg(long, short, value_name = "T", default_value_t = viewing::DEFAULT_THRESHOLD)]
    pub threshold: f32,
    /// Object-space direction centre → camera (per-view tables select on the nearest view).
    #[arg(
        long,
        value_name = "X,Y,Z",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub view_dir: Option<Vec<f32>>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// The runtime's answer and the numbers that led to it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SelectOutput {
    /// Chosen LOD.
    pub lod: usize,
    /// Its probability.
    pub probability: f32,
    /// Whether the query was clamped to the grid.
    pub outside_grid: bool,
    /// The camera distance asked about, bounding radii for the camera in force.
    pub camera_distance: f32,
    /// Camera distance at the table's projection.
    pub reference_camera_distance: f32,
    /// Triangles of the chosen LOD.
    pub triangles: u32,
    /// The interpolated probability of every LOD.
    pub probabilities: Vec<f32>,
    /// The viewing condition (light, observer, display pitch) and the observer distance on the
    /// table's axis.
    pub viewing: crate::display::Resolved,
}

/// Runs the query through the runtime crate.
pub fn query(bytes: &[u8], a: &SelectArgs) -> anyhow::Result<SelectOutput> {
    let selector = super::open_selector(bytes, &a.table)?;
    let viewing = a.viewing.resolve(&selector)?;
    let camera = viewing.camera(&selector, a.radius);
    let d = match (a.distance, a.world_distance, a.radius) {
        (Some(d), _, _) => d,
        (None, Some(w), Some(r)) => camera_distance_in_radii(w, r),
        _ => anyhow::bail!("give --distance, or --world-distance with --radius"),
    };
    let d_ref = camera.reference(d);
    if d_ref.is_nan() {
        anyhow::bail!(
            "the camera distance is not a number for this projection (check --fov in (0, 180), \
             --viewport > 0, --radius > 0)"
        );
    }
    let mut q = Query::new(viewing.light, viewing.table_observer, d_ref);
    if let Some(v) = &a.view_dir {
        q = q.with_view_direction(check::direction("--view-dir", v)?);
    }
    let sel = selector.select(&q, a.threshold);
    let probabilities = (0..selector.lod_count())
        .map(|lod| {
            selector
                .probability(lod, &q)
                .map_or(f32::NAN, |e| e.probability)
        })
        .collect();
    Ok(SelectOutput {
        lod: sel.lod,
        probability: sel.probability,
        outside_grid: sel.outside_grid,
        camera_distance: d,
        reference_camera_distance: d_ref,
        triangles: selector.table().triangle_count(sel.lod).unwrap_or(0),
        probabilities,
        viewing,
    })
}

pub(super) fn run(a: SelectArgs) -> anyhow::Result<()> {
    check::probability("--threshold", a.threshold.into())?;
    for (name, v) in [
        ("--distance", a.distance),
        ("--world-distance", a.world_distance),
        ("--radius", a.radius),
    ] {
        if let Some(v) = v {
            check::positive(name, v.into())?;
        }
    }
    if let Some(v) = &a.view_dir {
        check::direction("--view-dir", v)?;
    }
    let bytes = super::read_table_file(&a.table)?;
    let out = query(&bytes, &a)?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    outln!(
        "LOD {} ({} triangles), probability of visibility {:.4} (threshold {}){}",
        out.lod,
        out.triangles,
        out.probability,
        a.threshold,
        if out.outside_grid {
            "; the query was outside the table's grid and clamped to its edge"
        } else {
            ""
        }
    );
    let all: Vec<String> = out
        .probabilities
        .iter()
        .enumerate()
        .map(|(i, p)| format!("LOD {i}: {p:.4}"))
        .collect();
    let v = &out.viewing;
    let table_axis = if out.reference_camera_distance == out.camera_distance {
        String::new()
    } else {
        format!(
            ", D = {:.3} at the table's projection",
            out.reference_camera_distance
        )
    };
    outln!(
        "  at D = {:.3} bounding radii, camera {}{table_axis}; L = {} cd/m², d = {} m: {}",
        out.camera_distance,
        v.camera_words(&a.viewing),
        v.light,
        v.observer,
        all.join(", ")
    );
    if let Some(words) = v.display_words() {
        outln!("  display: {words}");
    }
    Ok(())
}

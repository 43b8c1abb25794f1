//! Batch inputs of `facetlod bake`: several model files, directories of models, and manifest
//! files listing each model with its LODs and per-model settings. Each becomes one
//! [`BakeJob`]; a failure to describe one job (a missing file, a bad manifest entry) is reported
//! for that job and does not stop the others.
//!
//! Directory convention (the same one `gltfpack -si RATIO` chains and Unity/Unreal exports
//! follow): in a directory, `NAME-0.5.glb`, `NAME-0.25.glb`, … are LODs of `NAME.glb`, ordered by
//! decreasing ratio, and `NAME_LOD1.glb`, `NAME_LOD2.glb`, … are LODs of `NAME_LOD0.glb` or
//! `NAME.glb`, ordered by index. Every other `.glb`/`.gltf` is a model whose LODs must be inside
//! the file (`*_LODn` nodes or `MSFT_lod`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::BakeJob;
use crate::chain::{ChainSource, LodSource};
use crate::config::{ConfigError, RawConfig};
use crate::scene::file_stem;

/// Extension of table files.
pub const TABLE_EXTENSION: &str = "facetlod";

/// A problem with one input of a batch (the batch goes on with the others).
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// A path that does not exist or cannot be read.
    #[error("{path}: {message}")]
    Input {
        /// The path.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A bad manifest.
    #[error("{path}: {message}")]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong (names the entry and key).
        message: String,
    },
    /// Bad settings.
    #[error(transparent)]
    Config(#[from] ConfigError),
}

/// One `[[model]]` entry of a manifest.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestModel {
    /// The model (LOD 0), relative to the manifest's directory.
    pub path: PathBuf,
    /// Name in messages and the default output file stem (default: the file stem).
    pub name: Option<String>,
    /// LOD files 1.. in order, finest first.
    pub lods: Option<Vec<PathBuf>>,
    /// Generate LODs with meshoptimizer at these triangle ratios instead.
    pub generate_lods: Option<Vec<f64>>,
    /// A separate reference ("gold standard") model.
    pub reference: Option<PathBuf>,
    /// The output table (default `<output_dir>/<name>.facetlod`).
    pub output: Option<PathBuf>,
    /// Settings for this model only (same keys as a config file).
    #[serde(default)]
    pub settings: Option<RawConfig>,
}

/// A manifest file: defaults for every model and the list of models.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Where tables go, relative to the manifest (default: the `--output-dir` or `.`).
    pub output_dir: Option<PathBuf>,
    /// Settings for every model (same keys as a config file).
    #[serde(default)]
    pub settings: Option<RawConfig>,
    /// The models.
    #[serde(default)]
    pub model: Vec<ManifestModel>,
}

/// How the settings layers combine: `base` (preset ← `--config`) ← manifest ← model ← `flags`.
#[derive(Clone, Debug, Default)]
pub struct Layers {
    /// The `--config` file's settings (or empty).
    pub file: RawConfig,
    /// The command-line flags (they win).
    pub flags: RawConfig,
}

impl Layers {
    fn resolve(&self, extra: &[&RawConfig]) -> Result<crate::config::BakeSettings, ConfigError> {
        let mut raw = self.file.clone();
        for layer in extra {
            raw = raw.overlay(layer)?;
        }
        raw.overlay(&self.flags)?.resolve()
    }
}

/// A job, or the error that kept an input from becoming one.
pub type JobResult = Result<BakeJob, (String, BatchError)>;

fn is_model_file(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"))
}

/// Default output path of a model.
pub fn default_output(output_dir: &Path, name: &str) -> PathBuf {
    output_dir.join(format!("{name}.{TABLE_EXTENSION}"))
}

/// The LOD grouping of a directory's model files (see the module docs): `(model, lods)` pairs,
/// sorted by model path.
pub fn group_directory(files: &[PathBuf]) -> Vec<(PathBuf, Vec<PathBuf>)> {
    // base stem -> (lod0 file, [(order key, lod file)])
    type Group = (Option<PathBuf>, Vec<(f64, PathBuf)>);
    let mut groups: BTreeMap<String, Group> = BTreeMap::new();
    for f in files {
        let s = file_stem(f);
        if let Some((base, ratio)) = s.rsplit_once('-') {
            if let Ok(r) = ratio.parse::<f64>() {
                if r > 0.0 && r < 1.0 && !base.is_empty() {
                    // Decreasing ratio = increasing coarseness: order key −r.
                    groups
                        .entry(base.to_string())
                        .or_default()
                        .1
                        .push((-r, f.clone()));
                    continue;
                }
            }
        }
        if let Some(pos) = s.rfind("_LOD") {
            if let Ok(n) = s[pos + 4..].parse::<u32>() {
                let base = s[..pos].to_string();
                if n == 0 {
                    groups.entry(base).or_default().0 = Some(f.clone());
                } else {
                    groups
                        .entry(base)
                        .or_default()
                        .1
                        .push((f64::from(n), f.clone()));
                }
                continue;
            }
        }
        let entry = groups.entry(s).or_default();
        if entry.0.is_none() {
            entry.0 = Some(f.clone());
        }
    }
    let mut out = Vec::new();
    for (_, (lod0, mut lods)) in groups {
        lods.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
        let lods: Vec<PathBuf> = lods.into_iter().map(|(_, p)| p).collect();
        match lod0 {
            Some(m) => out.push((m, lods)),
            // LOD files without their LOD 0: bake each as a model on its own.
            None => out.extend(lods.into_iter().map(|p| (p, Vec::new()))),
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// What the command line gave for a bake.
#[derive(Clone, Debug, Default)]
pub struct BatchRequest {
    /// Model files and directories.
    pub inputs: Vec<PathBuf>,
    /// `--lod` files (only with exactly one model file).
    pub lods: Vec<PathBuf>,
    /// `--generate-lods` ratios.
    pub generate_lods: Option<Vec<f64>>,
    /// `--reference` (only with exactly one model file).
    pub reference: Option<PathBuf>,
    /// `--manifest` files.
    pub manifests: Vec<PathBuf>,
    /// `-o`: the output table (only with exactly one model).
    pub output: Option<PathBuf>,
    /// `--output-dir` (default `.`).
    pub output_dir: Option<PathBuf>,
}

/// Expands a request into jobs (the built-in demo when it names no model at all).
pub fn expand(req: &BatchRequest, layers: &Layers) -> Result<Vec<JobResult>, BatchError> {
    let out_dir = req.output_dir.clone().unwrap_or_else(|| PathBuf::from("."));
    let single_file = req.manifests.is_empty() && req.inputs.len() == 1 && req.inputs[0].is_file();
    if !single_file {
        refuse_single_model_flags(req)?;
    }
    if req.inputs.is_empty() && req.manifests.is_empty() {
        let settings = layers.resolve(&[])?;
        let output = req
            .output
            .clone()
            .unwrap_or_else(|| default_output(&out_dir, "facetlod-demo"));
        return Ok(vec![Ok(BakeJob {
            name: "facetlod-demo".into(),
            source: ChainSource::Demo,
            output,
            settings,
        })]);
    }
    let mut jobs: Vec<JobResult> = Vec::new();
    for input in &req.inputs {
        if input.is_dir() {
            directory_jobs(req, input, &out_dir, layers, &mut jobs);
        } else if input.is_file() {
            jobs.push(file_job(req, input, single_file, &out_dir, layers));
        } else {
            jobs.push(Err((
                input.display().to_string(),
                BatchError::Input {
                    path: input.clone(),
                    message: "no such file or directory".into(),
                },
            )));
        }
    }
    for manifest in &req.manifests {
        match manifest_jobs(manifest, &out_dir, layers) {
            Ok(list) => jobs.extend(list),
            Err(e) => jobs.push(Err((manifest.display().to_string(), e))),
        }
    }
    if req.output.is_some() && jobs.len() != 1 {
        return Err(BatchError::Input {
            path: req.output.clone().unwrap_or_default(),
            message: format!(
                "-o/--output needs exactly one model, but {} were given",
                jobs.len()
            ),
        });
    }
    Ok(refuse_shared_outputs(jobs))
}

/// `--lod` and `--reference` need exactly one model file (the request is not one): the error
/// names the model when it is a single input that is not a readable file, else the flag.
fn refuse_single_model_flags(req: &BatchRequest) -> Result<(), BatchError> {
    let needs_one = !req.lods.is_empty() || req.reference.is_some();
    if let ([model], true, true) = (req.inputs.as_slice(), req.manifests.is_empty(), needs_one) {
        // One model that is not a readable file: name it, not the LOD.
        let message = match std::fs::metadata(model) {
            Err(e) => format!("cannot read the model: {e}"),
            Ok(m) if m.is_dir() => "is a folder; --lod and --reference need one model file".into(),
            Ok(_) => "not a regular file".into(),
        };
        return Err(BatchError::Input {
            path: model.clone(),
            message,
        });
    }
    if !req.lods.is_empty() {
        return Err(BatchError::Input {
            path: req.lods[0].clone(),
            message: "--lod needs exactly one model file (use a manifest for several)".into(),
        });
    }
    if let Some(r) = &req.reference {
        return Err(BatchError::Input {
            path: r.clone(),
            message: "--reference needs exactly one model file".into(),
        });
    }
    Ok(())
}

/// Where a model's LODs come from: `--generate-lods`, else `files`, else the model's own chain.
fn lod_source(req: &BatchRequest, files: Vec<PathBuf>) -> LodSource {
    if let Some(r) = &req.generate_lods {
        LodSource::Generate(r.clone())
    } else if files.is_empty() {
        LodSource::Embedded
    } else {
        LodSource::Files(files)
    }
}

/// The jobs of a directory input (one per model file, its LOD files grouped with it), pushed
/// onto `jobs`; an error job when the directory cannot be read or holds no model.
fn directory_jobs(
    req: &BatchRequest,
    input: &Path,
    out_dir: &Path,
    layers: &Layers,
    jobs: &mut Vec<JobResult>,
) {
    let mut files = Vec::new();
    match std::fs::read_dir(input) {
        Ok(entries) => {
            for e in entries.flatten() {
                let p = e.path();
                if p.is_file() && is_model_file(&p) {
                    files.push(p);
                }
            }
        }
        Err(e) => {
            jobs.push(Err((
                input.display().to_string(),
                BatchError::Input {
                    path: input.to_path_buf(),
                    message: format!("cannot read the directory: {e}"),
                },
            )));
            return;
        }
    }
    files.sort();
    if files.is_empty() {
        jobs.push(Err((
            input.display().to_string(),
            BatchError::Input {
                path: input.to_path_buf(),
                message: "the directory holds no .glb or .gltf file".into(),
            },
        )));
    }
    for (model, lods) in group_directory(&files) {
        let name = file_stem(&model);
        let settings = layers.resolve(&[]);
        jobs.push(match settings {
            Ok(settings) => Ok(BakeJob {
                output: default_output(out_dir, &name),
                name,
                source: ChainSource::Files {
                    model,
                    lods: lod_source(req, lods),
                    reference: None,
                },
                settings,
            }),
            Err(e) => Err((name, e.into())),
        });
    }
}

/// The job of a model file input (`-o` is its output when it is the request's only model).
fn file_job(
    req: &BatchRequest,
    input: &Path,
    single_file: bool,
    out_dir: &Path,
    layers: &Layers,
) -> JobResult {
    let name = file_stem(input);
    let settings = match layers.resolve(&[]) {
        Ok(s) => s,
        Err(e) => return Err((name, e.into())),
    };
    let output = match (&req.output, single_file) {
        (Some(o), true) => o.clone(),
        _ => default_output(out_dir, &name),
    };
    Ok(BakeJob {
        name,
        source: ChainSource::Files {
            model: input.to_path_buf(),
            lods: lod_source(req, req.lods.clone()),
            reference: req.reference.clone(),
        },
        output,
        settings,
    })
}

/// Two jobs writing one table would overwrite each other: the later one fails.
fn refuse_shared_outputs(jobs: Vec<JobResult>) -> Vec<JobResult> {
    let mut seen: BTreeMap<PathBuf, String> = BTreeMap::new();
    jobs.into_iter()
        .map(|job| match job {
            Ok(j) => match seen.get(&j.output) {
                Some(first) => {
                    let err = BatchError::Input {
                        path: j.output.clone(),
                        message: format!(
                            "model `{}` would overwrite the table of `{first}`",
                            j.name
                        ),
                    };
                    Err((j.name, err))
                }
                None => {
                    seen.insert(j.output.clone(), j.name.clone());
                    Ok(j)
                }
            },
            e => e,
        })
        .collect()
}

/// Jobs of one manifest file (paths in it are relative to its directory).
pub fn manifest_jobs(
    path: &Path,
    default_out_dir: &Path,
    layers: &Layers,
) -> Result<Vec<JobResult>, BatchError> {
    let text = crate::scene::options::read_text(path).map_err(|e| BatchError::Manifest {
        path: path.to_path_buf(),
        message: format!("cannot read the manifest: {e}"),
    })?;
    let manifest: Manifest = toml::from_str(&text).map_err(|e| BatchError::Manifest {
        path: path.to_path_buf(),
        message: crate::config::toml_message(&e, &text),
    })?;
    if manifest.model.is_empty() {
        return Err(BatchError::Manifest {
            path: path.to_path_buf(),
            message: "no [[model]] entries".into(),
        });
    }
    let base = path.parent().unwrap_or_else(|| Path::new("."));
    let rel = |p: &Path| base.join(p);
    let out_dir = manifest
        .output_dir
        .as_deref()
        .map(rel)
        .unwrap_or_else(|| default_out_dir.to_path_buf());
    let empty = RawConfig::default();
    let common = manifest.settings.as_ref().unwrap_or(&empty);
    let mut jobs = Vec::new();
    for (i, m) in manifest.model.iter().enumerate() {
        let name = m.name.clone().unwrap_or_else(|| file_stem(&m.path));
        let here = |message: String| BatchError::Manifest {
            path: path.to_path_buf(),
            message: format!("model {} (`{name}`): {message}", i + 1),
        };
        let model = rel(&m.path);
        let job = (|| {
            if !model.is_file() {
                return Err(here(format!("no such model file {}", model.display())));
            }
            let lods = match (&m.lods, &m.generate_lods) {
                (Some(_), Some(_)) => {
                    return Err(here("give `lods` or `generate_lods`, not both".into()));
                }
                (Some(files), None) => LodSource::Files(files.iter().map(|p| rel(p)).collect()),
                (None, Some(r)) => LodSource::Generate(r.clone()),
                (None, None) => LodSource::Embedded,
            };
            let settings = layers
                .resolve(&[common, m.settings.as_ref().unwrap_or(&empty)])
                .map_err(|e| here(e.to_string()))?;
            Ok(BakeJob {
                output: m
                    .output
                    .as_deref()
                    .map(rel)
                    .unwrap_or_else(|| default_output(&out_dir, &name)),
                name: name.clone(),
                source: ChainSource::Files {
                    model,
                    lods,
                    reference: m.reference.as_deref().map(rel),
                },
                settings,
            })
        })();
        jobs.push(job.map_err(|e| (name, e)));
    }
    Ok(jobs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> PathBuf {
        PathBuf::from(s)
    }

    #[test]
    fn directories_group_lod_files_by_name() {
        let files = [
            "d/bunny-0.1.glb",
            "d/bunny.glb",
            "d/bunny-0.5.glb",
            "d/teapot.glb",
            "d/rock_LOD2.glb",
            "d/rock_LOD0.glb",
            "d/rock_LOD1.glb",
            "d/orphan-0.5.glb",
        ]
        .map(p);
        let groups = group_directory(&files);
        assert_eq!(
            groups,
            vec![
                (
                    p("d/bunny.glb"),
                    vec![p("d/bunny-0.5.glb"), p("d/bunny-0.1.glb")]
                ),
                (p("d/orphan-0.5.glb"), vec![]),
                (
                    p("d/rock_LOD0.glb"),
                    vec![p("d/rock_LOD1.glb"), p("d/rock_LOD2.glb")]
                ),
                (p("d/teapot.glb"), vec![]),
            ]
        );
    }

    #[test]
    fn manifest_entries_fail_alone() {
        let dir = std::env::temp_dir().join(format!("facetlod-manifest-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("a.glb"), b"x").unwrap();
        let manifest = dir.join("m.toml");
        std::fs::write(
            &manifest,
            "output_dir = \"out\"\n[settings]\npreset = \"preview\"\n\
             [[model]]\npath = \"a.glb\"\ngenerate_lods = [0.5]\n[model.settings.grid]\nlights = [10]\n\
             [[model]]\npath = \"missing.glb\"\n\
             [[model]]\npath = \"a.glb\"\nname = \"bad\"\n[model.settings.render]\nsamples = 0\n",
        )
        .unwrap();
        let jobs = manifest_jobs(&manifest, Path::new("."), &Layers::default()).unwrap();
        assert_eq!(jobs.len(), 3);
        let first = jobs[0].as_ref().unwrap();
        assert_eq!(first.output, dir.join("out").join("a.facetlod"));
        assert_eq!(first.settings.lights, vec![10.0]);
        assert_eq!(first.settings.viewport_height, 360, "manifest-wide preset");
        let e1 = jobs[1].as_ref().unwrap_err().1.to_string();
        assert!(e1.contains("missing.glb") && e1.contains("model 2"), "{e1}");
        let e2 = jobs[2].as_ref().unwrap_err().1.to_string();
        assert!(
            e2.contains("render.samples") && e2.contains("`bad`"),
            "{e2}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn no_model_means_the_demo_and_lod_flags_need_one_file() {
        let jobs = expand(&BatchRequest::default(), &Layers::default()).unwrap();
        assert!(matches!(
            jobs[0].as_ref().unwrap().source,
            ChainSource::Demo
        ));
        let req = BatchRequest {
            inputs: vec![p("a"), p("b")],
            lods: vec![p("l.glb")],
            ..Default::default()
        };
        assert!(expand(&req, &Layers::default()).is_err());
    }
}

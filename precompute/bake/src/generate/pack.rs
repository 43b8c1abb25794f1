//! Writing generated LODs as glTF 2.0 binaries: one file per LOD (`NAME_LOD1.glb`, …), or one
//! file holding the chain as `NAME_LODn` nodes (the Unity/Unreal convention) or as one node with
//! the `MSFT_lod` extension. The loaders of [`crate::chain`] read each back as the same chain.
//!
//! Each material becomes one primitive with `POSITION`, `NORMAL` and (where the model has them)
//! `TEXCOORD_0`. A material is what the renderer sees of it (SPEC §1: linear luminance): the
//! base colour factor is that grey, and a base colour texture is written as a 16-bit sRGB grey
//! PNG of the decoded luminance, so that baking the written files gives the generated chain's
//! table again. The source's colours are not copied; an engine keeps the source materials and
//! takes the LOD meshes.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::scene::gltf_writer::GltfWriter;
use crate::scene::{Material, Model, Texture, Wrap};

/// How a chain is written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Pack {
    /// One `.glb` per LOD.
    #[default]
    Files,
    /// One `.glb` with a `NAME_LODn` node per LOD.
    Nodes,
    /// One `.glb` whose LOD 0 node lists the others with `MSFT_lod`.
    MsftLod,
}

/// One model as a `.glb` with one root node named after it.
pub fn lod_glb(model: &Model) -> Vec<u8> {
    lod_glb_with(model, None)
}

/// [`lod_glb`] with `extras` recorded as the file's `asset.extras.facetlod` (how the LOD was
/// made).
pub fn lod_glb_with(model: &Model, extras: Option<&Value>) -> Vec<u8> {
    let mut w = GltfWriter::new();
    generator(&mut w, extras);
    let materials = write_materials(&mut w, &model.materials);
    let mesh = write_mesh(&mut w, model, &materials);
    let node = w.node(json!({"name": model.name, "mesh": mesh}));
    w.add_root(node);
    w.to_glb()
}

/// A chain (LOD 0 first) as one `.glb`: root nodes `{stem}_LOD{k}` (`Pack::Nodes`), or LOD 0's
/// node in the scene listing the others with `MSFT_lod` (`Pack::MsftLod`). Every LOD shares
/// LOD 0's materials. `Pack::Files` gives LOD 0's file alone.
pub fn chain_glb(lods: &[Model], stem: &str, pack: Pack) -> Vec<u8> {
    chain_glb_with(lods, stem, pack, None)
}

/// [`chain_glb`] with `extras` as the file's `asset.extras.facetlod`.
pub fn chain_glb_with(lods: &[Model], stem: &str, pack: Pack, extras: Option<&Value>) -> Vec<u8> {
    let Some(first) = lods.first() else {
        return GltfWriter::new().to_glb();
    };
    if pack == Pack::Files {
        return lod_glb_with(first, extras);
    }
    let mut w = GltfWriter::new();
    generator(&mut w, extras);
    let materials = write_materials(&mut w, &first.materials);
    let nodes: Vec<usize> = lods
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let mesh = write_mesh(&mut w, m, &materials);
            w.node(json!({"name": format!("{stem}_LOD{k}"), "mesh": mesh}))
        })
        .collect();
    match pack {
        Pack::Nodes | Pack::Files => nodes.iter().for_each(|&n| w.add_root(n)),
        Pack::MsftLod => {
            w.add_root(nodes[0]);
            let j = w.json_mut();
            j["nodes"][nodes[0]]["extensions"] = json!({"MSFT_lod": {"ids": &nodes[1..]}});
            j["extensionsUsed"] = json!(["MSFT_lod"]);
        }
    }
    w.to_glb()
}

/// The `asset.generator` of every file written here (and how [`made_by_facetlod`] knows one).
pub const GENERATOR: &str = concat!("facetlod lods ", env!("CARGO_PKG_VERSION"));

fn generator(w: &mut GltfWriter, extras: Option<&Value>) {
    w.json_mut()["asset"]["generator"] = json!(GENERATOR);
    if let Some(e) = extras {
        w.json_mut()["asset"]["extras"] = json!({ "facetlod": e });
    }
}

/// The files of a generated chain (LOD 0 first, as `lods`) written as `pack` into `dir`, as
/// `(path, bytes)`: `{stem}_LOD1.glb` … (`Pack::Files`, LOD 0 is the model itself and is not
/// written), or one `{stem}_lods.glb` holding every LOD. Each file records `extras`
/// ([`lod_glb_with`]). The LODs are named `{stem}_LOD{k}`.
pub fn chain_files(
    lods: &[Model],
    stem: &str,
    dir: &Path,
    pack: Pack,
    extras: Option<&Value>,
) -> Vec<(PathBuf, Vec<u8>)> {
    let named: Vec<Model> = lods
        .iter()
        .enumerate()
        .map(|(k, m)| Model {
            name: format!("{stem}_LOD{k}"),
            ..m.clone()
        })
        .collect();
    match pack {
        Pack::Files => named
            .iter()
            .skip(1)
            .map(|m| (dir.join(format!("{}.glb", m.name)), lod_glb_with(m, extras)))
            .collect(),
        Pack::Nodes | Pack::MsftLod => vec![(
            packed_path(dir, stem),
            chain_glb_with(&named, stem, pack, extras),
        )],
    }
}

/// `{dir}/{stem}_LOD{k}.glb`, the file of generated LOD `k` (`Pack::Files`).
pub fn lod_path(dir: &Path, stem: &str, k: usize) -> PathBuf {
    dir.join(format!("{stem}_LOD{k}.glb"))
}

/// `{dir}/{stem}_lods.glb`, the one file of a packed chain (`Pack::Nodes`, `Pack::MsftLod`).
pub fn packed_path(dir: &Path, stem: &str) -> PathBuf {
    dir.join(format!("{stem}_lods.glb"))
}

/// A generated chain found on disk by its name ([`find_chain`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FoundChain {
    /// `{stem}_LOD1.glb`, `{stem}_LOD2.glb`, …: LODs 1.. of the model (consecutive from 1).
    Files(Vec<PathBuf>),
    /// `{stem}_lods.glb`: the whole chain, LOD 0 included, as nodes or `MSFT_lod`.
    Packed(PathBuf),
}

/// The generated chain named `stem` in `dir`, as [`chain_files`] writes it: the LOD files when
/// `{stem}_LOD1.glb` exists, else the packed file when it exists.
pub fn find_chain(dir: &Path, stem: &str) -> Option<FoundChain> {
    let files: Vec<PathBuf> = (1..facetlod_tables::MAX_LODS)
        .map(|k| lod_path(dir, stem, k))
        .take_while(|p| p.is_file())
        .collect();
    if !files.is_empty() {
        return Some(FoundChain::Files(files));
    }
    let packed = packed_path(dir, stem);
    packed.is_file().then_some(FoundChain::Packed(packed))
}

/// Whether `path` is a `.glb` this module wrote (its `asset.generator` starts with
/// `facetlod`): a bake replaces such a file, never another one.
pub fn made_by_facetlod(path: &Path) -> bool {
    use std::io::Read;
    let Ok(mut f) = std::fs::File::open(path) else {
        return false;
    };
    let mut head = [0u8; 20];
    if f.read_exact(&mut head).is_err() || &head[0..4] != b"glTF" || &head[16..20] != b"JSON" {
        return false;
    }
    let len = u32::from_le_bytes([head[12], head[13], head[14], head[15]]) as usize;
    // The JSON of a file written here is a few kB; a larger chunk is someone else's.
    if len > 1 << 20 {
        return false;
    }
    let mut json = vec![0u8; len];
    if f.read_exact(&mut json).is_err() {
        return false;
    }
    serde_json::from_slice::<Value>(&json).is_ok_and(|v| {
        v["asset"]["generator"]
            .as_str()
            .is_some_and(|g| g.starts_with("facetlod"))
    })
}

/// The materials (one default one when the model has none); returns their indices.
fn write_materials(w: &mut GltfWriter, materials: &[Material]) -> Vec<usize> {
    let default = [Material::default()];
    let list = if materials.is_empty() {
        &default[..]
    } else {
        materials
    };
    list.iter()
        .enumerate()
        .map(|(i, m)| {
            let a = m.base_luminance;
            let mut pbr = json!({"baseColorFactor": [a, a, a, 1.0], "metallicFactor": 0.0});
            if let Some(t) = &m.texture {
                let texture = write_texture(w, t);
                pbr["baseColorTexture"] = json!({"index": texture});
            }
            let material = json!({"name": format!("material {i}"), "pbrMetallicRoughness": pbr});
            w.push("materials", material)
        })
        .collect()
}

/// The sRGB encoding of a linear value in [0, 1] (IEC 61966-2-1), the inverse of
/// [`crate::scene::srgb_to_linear`].
fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// A luminance texture as a 16-bit grey PNG image, its sampler and texture; returns the texture.
fn write_texture(w: &mut GltfWriter, t: &Texture) -> usize {
    let pixels: Vec<u16> = t
        .texels
        .iter()
        .map(|&v| (linear_to_srgb(v) * 65535.0).round() as u16)
        .collect();
    let mut png = Vec::new();
    let encoded = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(t.width, t.height, pixels)
        .map(|img| img.write_to(&mut Cursor::new(&mut png), image::ImageFormat::Png));
    if !matches!(encoded, Some(Ok(()))) {
        png.clear();
    }
    let view = w.push_view(&png, None);
    let wrap = |m: Wrap| match m {
        Wrap::Repeat => 10497,
        Wrap::ClampToEdge => 33071,
        Wrap::MirroredRepeat => 33648,
    };
    let image = w.push(
        "images",
        json!({"bufferView": view, "mimeType": "image/png"}),
    );
    let sampler = w.push(
        "samplers",
        json!({"wrapS": wrap(t.wrap_s), "wrapT": wrap(t.wrap_t)}),
    );
    w.push("textures", json!({"source": image, "sampler": sampler}))
}

/// One mesh with a primitive per material used, each with its own compact vertex arrays.
fn write_mesh(w: &mut GltfWriter, model: &Model, materials: &[usize]) -> usize {
    let nmat = model.materials.len().max(1);
    let mut primitives = Vec::new();
    for g in 0..nmat as u32 {
        let tris: Vec<[u32; 3]> = model
            .triangles
            .iter()
            .enumerate()
            .filter(|(t, _)| model.triangle_materials.get(*t).copied().unwrap_or(0) == g)
            .map(|(_, t)| *t)
            .collect();
        if tris.is_empty() {
            continue;
        }
        let mut remap = vec![u32::MAX; model.positions.len()];
        let mut order: Vec<usize> = Vec::new();
        let indices: Vec<u32> = tris
            .iter()
            .flatten()
            .map(|&v| {
                let r = &mut remap[v as usize];
                if *r == u32::MAX {
                    *r = order.len() as u32;
                    order.push(v as usize);
                }
                *r
            })
            .collect();
        let positions: Vec<[f32; 3]> = order
            .iter()
            .map(|&v| model.positions[v].to_array())
            .collect();
        let mut attributes = json!({"POSITION": w.positions(&positions)});
        if model.normals.len() == model.positions.len() {
            let n: Vec<f32> = order
                .iter()
                .flat_map(|&v| model.normals[v].to_array())
                .collect();
            attributes["NORMAL"] = json!(w.floats(&n, "VEC3"));
        }
        if model.uvs.len() == model.positions.len() {
            let uv: Vec<f32> = order
                .iter()
                .flat_map(|&v| model.uvs[v].to_array())
                .collect();
            attributes["TEXCOORD_0"] = json!(w.floats(&uv, "VEC2"));
        }
        let ind = w.indices(&indices);
        let mut prim = json!({"attributes": attributes, "indices": ind});
        if let Some(&m) = materials.get(g as usize) {
            prim["material"] = json!(m);
        }
        primitives.push(prim);
    }
    w.mesh(primitives)
}

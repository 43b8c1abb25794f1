//! A tiny glTF 2.0 writer (glTF 2.0 specification, §3 and §4.4 GLB): the LOD chains of
//! `facetlod export --format gltf` ([`crate::export::gltf`]) and test fixtures.
//!
//! Tests across the workspace use it to build small models in code — good ones and deliberately
//! broken ones (truncated, bad indices, NaN positions, missing buffers…) — instead of shipping
//! binary fixtures. It writes the JSON with `serde_json` and the binary data as one buffer that
//! becomes a `data:` URI ([`GltfWriter::to_gltf_embedded`]), an external file
//! ([`GltfWriter::to_gltf_external`]) or the BIN chunk of a `.glb` ([`GltfWriter::to_glb`]).
//! Raw JSON edits go through [`GltfWriter::json_mut`].

use serde_json::{json, Value};

/// glTF component type codes (glTF 2.0 §3.6.2.2).
pub mod component {
    /// `BYTE`.
    pub const I8: u32 = 5120;
    /// `UNSIGNED_BYTE`.
    pub const U8: u32 = 5121;
    /// `SHORT`.
    pub const I16: u32 = 5122;
    /// `UNSIGNED_SHORT`.
    pub const U16: u32 = 5123;
    /// `UNSIGNED_INT`.
    pub const U32: u32 = 5125;
    /// `FLOAT`.
    pub const F32: u32 = 5126;
}

/// Encodes bytes as standard base64 with padding (RFC 4648).
pub fn base64_encode(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Builder of a glTF document with one binary buffer.
#[derive(Clone, Debug)]
pub struct GltfWriter {
    json: Value,
    bin: Vec<u8>,
}

impl Default for GltfWriter {
    fn default() -> Self {
        Self::new()
    }
}

fn push_to(json: &mut Value, key: &str, item: Value) -> usize {
    let arr = json
        .as_object_mut()
        .map(|o| o.entry(key).or_insert_with(|| json!([])));
    match arr.and_then(Value::as_array_mut) {
        Some(a) => {
            a.push(item);
            a.len() - 1
        }
        None => 0,
    }
}

impl GltfWriter {
    /// An empty document (`asset.version` 2.0, one scene 0 as the default scene, no nodes).
    pub fn new() -> Self {
        Self {
            json: json!({
                "asset": {"version": "2.0", "generator": "facetlod gltf_writer"},
                "scene": 0,
                "scenes": [{"nodes": []}],
            }),
            bin: Vec::new(),
        }
    }

    /// Appends `item` to the top-level array `key` (`"materials"`, `"images"`, …), creating it;
    /// returns its index.
    pub fn push(&mut self, key: &str, item: Value) -> usize {
        push_to(&mut self.json, key, item)
    }

    /// The JSON document, for arbitrary edits (extensions, broken fields…).
    pub fn json_mut(&mut self) -> &mut Value {
        &mut self.json
    }

    /// The binary buffer written so far.
    pub fn bin_mut(&mut self) -> &mut Vec<u8> {
        &mut self.bin
    }

    /// Appends bytes (4-aligned) as a new buffer view; returns its index.
    pub fn push_view(&mut self, bytes: &[u8], byte_stride: Option<usize>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        let mut view = json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()});
        if let Some(s) = byte_stride {
            view["byteStride"] = json!(s);
        }
        push_to(&mut self.json, "bufferViews", view)
    }

    /// Adds an accessor over buffer view `view`; returns its index.
    pub fn push_accessor(
        &mut self,
        view: usize,
        component_type: u32,
        count: usize,
        type_: &str,
        normalized: bool,
    ) -> usize {
        let mut acc = json!({
            "bufferView": view,
            "componentType": component_type,
            "count": count,
            "type": type_,
        });
        if normalized {
            acc["normalized"] = json!(true);
        }
        push_to(&mut self.json, "accessors", acc)
    }

    /// `f32` VEC3 positions with the `min`/`max` glTF requires; returns the accessor.
    pub fn positions(&mut self, p: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = p.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.push_view(&bytes, None);
        let acc = self.push_accessor(view, component::F32, p.len(), "VEC3", false);
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for v in p {
            for k in 0..3 {
                if v[k].is_finite() {
                    lo[k] = lo[k].min(v[k]);
                    hi[k] = hi[k].max(v[k]);
                }
            }
        }
        if !p.is_empty() && lo.iter().all(|x| x.is_finite()) {
            self.json["accessors"][acc]["min"] = json!(lo);
            self.json["accessors"][acc]["max"] = json!(hi);
        }
        acc
    }

    /// `f32` data of `n` components per element (`type_` = "VEC2", "VEC3", …).
    pub fn floats(&mut self, data: &[f32], type_: &str) -> usize {
        let n = match type_ {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            _ => 4,
        };
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.push_view(&bytes, None);
        self.push_accessor(view, component::F32, data.len() / n, type_, false)
    }

    /// `u16` or `u32` indices (u16 when every index fits).
    pub fn indices(&mut self, idx: &[u32]) -> usize {
        if idx.iter().all(|&i| i <= u32::from(u16::MAX)) {
            let bytes: Vec<u8> = idx.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect();
            let view = self.push_view(&bytes, None);
            self.push_accessor(view, component::U16, idx.len(), "SCALAR", false)
        } else {
            let bytes: Vec<u8> = idx.iter().flat_map(|i| i.to_le_bytes()).collect();
            let view = self.push_view(&bytes, None);
            self.push_accessor(view, component::U32, idx.len(), "SCALAR", false)
        }
    }

    /// Adds a mesh from primitive JSON objects; returns its index.
    pub fn mesh(&mut self, primitives: Vec<Value>) -> usize {
        push_to(
            &mut self.json,
            "meshes",
            json!({ "primitives": primitives }),
        )
    }

    /// Adds a node (any JSON object: `mesh`, `children`, `matrix`, `name`, …); returns its index.
    pub fn node(&mut self, node: Value) -> usize {
        push_to(&mut self.json, "nodes", node)
    }

    /// Adds node `n` to the roots of scene 0.
    pub fn add_root(&mut self, n: usize) {
        if let Some(a) = self.json["scenes"][0]["nodes"].as_array_mut() {
            a.push(json!(n));
        }
    }

    /// Convenience: one indexed triangle mesh (positions, optional normals) under a new root
    /// node with `node` JSON fields merged in (e.g. `{"name": "x", "translation": [..]}`).
    /// Returns the node index.
    pub fn add_triangle_mesh(
        &mut self,
        positions: &[[f32; 3]],
        normals: Option<&[[f32; 3]]>,
        indices: &[u32],
        node: Value,
    ) -> usize {
        let pos = self.positions(positions);
        let mut attributes = json!({"POSITION": pos});
        if let Some(n) = normals {
            let flat: Vec<f32> = n.iter().flatten().copied().collect();
            attributes["NORMAL"] = json!(self.floats(&flat, "VEC3"));
        }
        let ind = self.indices(indices);
        let mesh = self.mesh(vec![json!({"attributes": attributes, "indices": ind})]);
        let mut n = node;
        if !n.is_object() {
            n = json!({});
        }
        n["mesh"] = json!(mesh);
        let id = self.node(n);
        self.add_root(id);
        id
    }

    fn finalised_json(&self, uri: Option<String>) -> Value {
        let mut j = self.json.clone();
        if !self.bin.is_empty() || j.get("bufferViews").is_some() {
            let mut buffer = json!({"byteLength": self.bin.len()});
            if let Some(u) = uri {
                buffer["uri"] = json!(u);
            }
            j["buffers"] = json!([buffer]);
        }
        j
    }

    /// `.gltf` JSON with the buffer embedded as a base64 `data:` URI.
    pub fn to_gltf_embedded(&self) -> Vec<u8> {
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64_encode(&self.bin)
        );
        self.finalised_json(Some(uri)).to_string().into_bytes()
    }

    /// `.gltf` JSON referencing an external buffer file `bin_uri`, and that file's bytes.
    pub fn to_gltf_external(&self, bin_uri: &str) -> (Vec<u8>, Vec<u8>) {
        (
            self.finalised_json(Some(bin_uri.to_owned()))
                .to_string()
                .into_bytes(),
            self.bin.clone(),
        )
    }

    /// Binary glTF (`.glb`): header, JSON chunk (space-padded), BIN chunk (zero-padded).
    pub fn to_glb(&self) -> Vec<u8> {
        let mut json = self.finalised_json(None).to_string().into_bytes();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let has_bin = !bin.is_empty();
        let total = 12 + 8 + json.len() + if has_bin { 8 + bin.len() } else { 0 };
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
        out.extend_from_slice(&json);
        if has_bin {
            out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
            out.extend_from_slice(&0x004E_4942u32.to_le_bytes());
            out.extend_from_slice(&bin);
        }
        out
    }
}

/// A unit cube (24 vertices: 4 per face, so faces do not share normals) with flat outward
/// normals, as positions, normals and 36 indices. Handy for tests.
pub fn unit_cube() -> (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<u32>) {
    let mut p = Vec::new();
    let mut n = Vec::new();
    let mut idx = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let mut normal = [0.0f32; 3];
            normal[axis] = sign;
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let base = p.len() as u32;
            for (a, b) in [(-0.5f32, -0.5f32), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)] {
                let mut q = [0.0f32; 3];
                q[axis] = 0.5 * sign;
                q[u] = a;
                q[v] = b;
                p.push(q);
                n.push(normal);
            }
            // (u, v, axis) is right-handed, so (0,1,2) is counter-clockwise seen from +axis.
            if sign > 0.0 {
                idx.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
            } else {
                idx.extend([base, base + 2, base + 1, base, base + 3, base + 2]);
            }
        }
    }
    (p, n, idx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trip_all_lengths() {
        // Every remainder class (len % 3) and every byte value; decoded by the loader's decoder.
        for len in 0..70usize {
            let bytes: Vec<u8> = (0..len).map(|i| (i * 37 + 11) as u8).collect();
            let enc = base64_encode(&bytes);
            assert_eq!(enc.len() % 4, 0);
            assert_eq!(super::super::uri::base64_decode(&enc).unwrap(), bytes);
        }
        assert_eq!(base64_encode(b"Man"), "TWFu");
        assert_eq!(base64_encode(b"Ma"), "TWE=");
        assert_eq!(base64_encode(b"M"), "TQ==");
    }
}

//! Fuzzes the glTF/GLB loader (`facetlod_bake::scene`) on arbitrary bytes, as a `.glb`/`.gltf` given
//! without a folder (external URIs are refused, so nothing outside the input is read): every
//! input must load or give a `SceneError`, never panic, hang or allocate what it only claims
//! (libFuzzer's `-rss_limit_mb` catches that).
//!
//! Raw bytes rarely form valid JSON, so inputs whose first byte is odd are also wrapped into a
//! small valid glTF: the rest of the input becomes the base64 payload of its one buffer, and
//! the accessor fields are taken from the input's first bytes, so that mutations reach the
//! accessor, index and graph checks.
#![no_main]

use libfuzzer_sys::fuzz_target;

const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

fn base64(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len() / 3 * 4 + 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..=chunk.len() {
            out.push(ALPHABET[(n >> (18 - 6 * k)) as usize & 63] as char);
        }
    }
    out
}

/// A glTF whose buffer is `data[8..]` and whose accessors' fields come from `data[..8]`.
fn wrapped(data: &[u8]) -> Vec<u8> {
    let b = |i: usize| u64::from(*data.get(i).unwrap_or(&0));
    let payload = data.get(8..).unwrap_or(&[]);
    let len = payload.len().max(1);
    let modes = [4, 5, 6, 0, 1];
    let types = [5126, 5123, 5125, 5121, 5120, 5122];
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
            "nodes":[{{"mesh":0,"children":[{}]}},{{"mesh":0}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"mode":{}}}]}}],
            "buffers":[{{"byteLength":{len},"uri":"data:application/octet-stream;base64,{}"}}],
            "bufferViews":[{{"buffer":0,"byteOffset":{},"byteLength":{}}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"type":"VEC3","count":{},
                           "byteOffset":{}}},
                         {{"bufferView":0,"componentType":{},"type":"SCALAR","count":{}}}]}}"#,
        b(1) % 3,
        modes[b(2) as usize % modes.len()],
        base64(payload),
        b(3) % 8,
        len as u64 - (b(3) % 8).min(len as u64 - 1),
        b(4) + (b(5) << 8),
        b(6) % 16,
        types[b(7) as usize % types.len()],
        b(5) * 3,
    )
    .into_bytes()
}

fuzz_target!(|data: &[u8]| {
    let _ = facetlod_bake::scene::load_bytes(data, "fuzz.glb", None);
    if data.first().is_some_and(|b| b & 1 == 1) {
        let _ = facetlod_bake::scene::load_bytes(&wrapped(data), "fuzz.gltf", None);
    }
});

//! A corpus of malformed and hostile inputs, built here in code (glTF JSON, GLB containers,
//! images, tables, configs, manifests and options), each run through the `facetlod` binary as a
//! build farm would: every one must end in a clear one-line error (or the named warning) that
//! says what is wrong, never a panic, a crash or a hang, and the whole corpus must stay within a
//! peak-memory bound (`docs/reliability.md`).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use facetlod_bake::scene::gltf_writer::{unit_cube, GltfWriter};
use serde_json::{json, Value};

const BIN: &str = env!("CARGO_BIN_EXE_facetlod");

/// Settings that bake the cube in well under a second even in the dev profile.
const TINY: &[&str] = &[
    "--preset",
    "preview",
    "--viewport-height",
    "64",
    "--views",
    "0,8",
    "--camera-distances",
    "2,8",
    "--lights",
    "100",
    "--observer-distances",
    "0.5",
    "--edge-samples",
    "16",
];

/// No command of the corpus may run longer (a hang is a failure).
const TIMEOUT: Duration = Duration::from_secs(60);

/// The peak resident memory any command of the corpus may reach: the largest legitimate
/// allocation in it is a 64-pixel bake (a few MiB); 256 MiB leaves room for the allocator and
/// the debug build while catching any input that makes the binary allocate what it claims.
const PEAK_RSS_BOUND: u64 = 256 << 20;

/// What a case must end in.
#[derive(Clone, Copy, Debug)]
enum Expect {
    /// A non-zero exit whose one `error:` line contains this.
    Error(&'static str),
    /// Success with a `warning:` line containing this.
    Warning(&'static str),
    /// Success (an input that looks hostile but is valid: the limit must not refuse it).
    Accepted,
}

struct Case {
    name: String,
    files: Vec<(String, Vec<u8>)>,
    args: Vec<String>,
    expect: Expect,
}

fn case(name: &str, files: Vec<(&str, Vec<u8>)>, args: &[&str], expect: Expect) -> Case {
    Case {
        name: name.to_owned(),
        files: files.into_iter().map(|(n, b)| (n.to_owned(), b)).collect(),
        args: args.iter().map(|s| s.to_string()).collect(),
        expect,
    }
}

fn cube_writer(scale: f32) -> GltfWriter {
    let (p, n, idx) = unit_cube();
    let p: Vec<[f32; 3]> = p.iter().map(|v| v.map(|c| c * scale)).collect();
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(&p, Some(&n), &idx, json!({"name": "cube"}));
    w
}

/// A valid `.gltf` (JSON with an external `m.bin`) as a JSON value to break, and the buffer.
fn cube_json() -> (Value, Vec<u8>) {
    let (json, bin) = cube_writer(1.0).to_gltf_external("m.bin");
    (serde_json::from_slice(&json).unwrap(), bin)
}

fn to_bytes(v: &Value) -> Vec<u8> {
    serde_json::to_vec(v).unwrap()
}

/// A model `m.gltf` + `m.bin` with `edit` applied to its JSON, baked against a valid LOD.
fn gltf_case(name: &str, edit: impl FnOnce(&mut Value), expect: Expect) -> Case {
    let (mut j, bin) = cube_json();
    edit(&mut j);
    let mut args = vec!["bake", "m.gltf", "-l", "lod.glb", "-o", "t.facetlod"];
    args.extend_from_slice(TINY);
    case(
        name,
        vec![
            ("m.gltf", to_bytes(&j)),
            ("m.bin", bin),
            ("lod.glb", cube_writer(0.99).to_glb()),
        ],
        &args,
        expect,
    )
}

/// A model whose bytes are `bytes` (named `file`), baked against a valid LOD.
fn model_case(name: &str, file: &str, bytes: Vec<u8>, expect: Expect) -> Case {
    let mut args = vec!["bake", file, "-l", "lod.glb", "-o", "t.facetlod"];
    args.extend_from_slice(TINY);
    case(
        name,
        vec![(file, bytes), ("lod.glb", cube_writer(0.99).to_glb())],
        &args,
        expect,
    )
}

/// A textured triangle whose base colour image is `image` (a `data:` URI or a file URI).
fn textured(image_uri: &str) -> Value {
    let mut w = GltfWriter::new();
    let pos = w.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let uv = w.floats(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0], "VEC2");
    let mesh = w.mesh(vec![
        json!({"attributes": {"POSITION": pos, "TEXCOORD_0": uv}, "material": 0}),
    ]);
    let node = w.node(json!({"mesh": mesh}));
    w.add_root(node);
    let j = w.json_mut();
    j["images"] = json!([{ "uri": image_uri }]);
    j["textures"] = json!([{"source": 0}]);
    j["materials"] = json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
    serde_json::from_slice(&w.to_gltf_embedded()).unwrap()
}

fn image_case(name: &str, image: Vec<u8>, expect: Expect) -> Case {
    let mut args = vec!["bake", "t.gltf", "-l", "lod.glb", "-o", "t.facetlod"];
    args.extend_from_slice(TINY);
    case(
        name,
        vec![
            ("t.gltf", to_bytes(&textured("tex.png"))),
            ("tex.png", image),
            ("lod.glb", cube_writer(0.99).to_glb()),
        ],
        &args,
        expect,
    )
}

fn png(w: u32, h: u32) -> Vec<u8> {
    let img = image::RgbImage::from_pixel(w, h, image::Rgb([200, 100, 50]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// A 1 × 1 PNG whose header claims `side × side` texels (with a valid header CRC).
fn png_claiming(side: u32) -> Vec<u8> {
    facetlod_bake::test_util::png_claiming(png(1, 1), side, side)
}

/// A GLB container from raw parts: header (magic, version, declared length) and chunks.
fn glb(version: u32, declared: Option<u32>, chunks: &[(u32, &[u8])]) -> Vec<u8> {
    let mut body = Vec::new();
    for (ty, data) in chunks {
        body.extend_from_slice(&(data.len() as u32).to_le_bytes());
        body.extend_from_slice(&ty.to_le_bytes());
        body.extend_from_slice(data);
        while body.len() % 4 != 0 {
            body.push(b' ');
        }
    }
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&version.to_le_bytes());
    let len = declared.unwrap_or(12 + body.len() as u32);
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(&body);
    out
}

const JSON_CHUNK: u32 = 0x4E4F_534A;
const BIN_CHUNK: u32 = 0x004E_4942;

fn table_args<'a>(command: &'a str, file: &'a str) -> Vec<&'a str> {
    match command {
        "select" => vec![
            "select",
            file,
            "--distance",
            "4",
            "--light",
            "100",
            "--observer",
            "0.5",
            "--threshold",
            "0.1",
        ],
        "tune" => vec![
            "tune",
            file,
            "--threshold",
            "0.1",
            "--light",
            "100",
            "--observer",
            "0.5",
        ],
        _ => vec!["inspect", file],
    }
}

fn table_case(name: &str, command: &str, bytes: Vec<u8>, expect: Expect) -> Case {
    case(
        name,
        vec![("x.facetlod", bytes)],
        &table_args(command, "x.facetlod"),
        expect,
    )
}

fn config_case(name: &str, text: &[u8], expect: Expect) -> Case {
    case(
        name,
        vec![("c.toml", text.to_vec())],
        &["bake", "--config", "c.toml", "--print-config"],
        expect,
    )
}

fn manifest_case(name: &str, text: &str, expect: Expect) -> Case {
    case(
        name,
        vec![
            ("man.toml", text.as_bytes().to_vec()),
            ("cube.glb", cube_writer(1.0).to_glb()),
            ("lod.glb", cube_writer(0.99).to_glb()),
        ],
        &["bake", "--manifest", "man.toml", "--quiet"],
        expect,
    )
}

fn option_case(name: &str, args: &[&str], expect: Expect) -> Case {
    case(
        name,
        vec![
            ("m.glb", cube_writer(1.0).to_glb()),
            ("lod.glb", cube_writer(0.99).to_glb()),
        ],
        args,
        expect,
    )
}

/// A valid table of the cube (baked once, in the dev profile, with TINY settings).
fn valid_table(dir: &Path) -> Vec<u8> {
    std::fs::write(dir.join("m.glb"), cube_writer(1.0).to_glb()).unwrap();
    std::fs::write(dir.join("lod.glb"), cube_writer(0.99).to_glb()).unwrap();
    let mut args = vec!["bake", "m.glb", "-l", "lod.glb", "-o", "ok.facetlod"];
    args.extend_from_slice(TINY);
    let out = Command::new(BIN)
        .args(&args)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::read(dir.join("ok.facetlod")).unwrap()
}

// Pushed one at a time, in sections, so that each case reads on its own.
#[allow(clippy::vec_init_then_push)]
fn corpus(table: &[u8]) -> Vec<Case> {
    use Expect::*;
    let mut c = Vec::new();
    // --- glTF JSON --------------------------------------------------------------------------
    c.push(model_case(
        "empty .gltf",
        "m.gltf",
        Vec::new(),
        Error("invalid glTF JSON"),
    ));
    c.push(model_case(
        "not JSON",
        "m.gltf",
        b"hello".to_vec(),
        Error("invalid glTF JSON"),
    ));
    c.push(model_case(
        "JSON, not glTF",
        "m.gltf",
        b"{}".to_vec(),
        Error("invalid glTF JSON"),
    ));
    // Models of other formats, and tables given as models: named, with what to do.
    c.push(model_case(
        "an OBJ model",
        "m.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
        Error("a Wavefront OBJ file, not glTF 2.0"),
    ));
    c.push(model_case(
        "binary STL under .stl",
        "m.stl",
        vec![0; 84],
        Error("an STL file, not glTF 2.0"),
    ));
    c.push(model_case(
        "a table given as a model",
        "m.gltf",
        b"FACETLOD\x02\0\0\0".to_vec(),
        Error("a facetlod table, not glTF 2.0"),
    ));
    c.push(model_case(
        "JSON nested 100 000 deep",
        "m.gltf",
        "[".repeat(100_000).into_bytes(),
        Error("invalid glTF JSON"),
    ));
    c.push(model_case(
        "non-UTF-8 JSON",
        "m.gltf",
        vec![b'{', 0xff, 0xfe, b'}'],
        Error("invalid glTF JSON"),
    ));
    let uri = |u: &'static str| move |j: &mut Value| j["buffers"][0]["uri"] = json!(u);
    c.push(gltf_case(
        "buffer ../",
        uri("../secret.bin"),
        Error("climbs out with `..`"),
    ));
    c.push(gltf_case(
        "buffer %2e%2e/",
        uri("%2e%2e/secret.bin"),
        Error("climbs out"),
    ));
    c.push(gltf_case(
        "buffer sub/../../",
        uri("sub/../../x.bin"),
        Error("climbs out"),
    ));
    c.push(gltf_case(
        "buffer ..\\",
        uri("..\\secret.bin"),
        Error("climbs out"),
    ));
    c.push(gltf_case(
        "buffer absolute",
        uri("/etc/passwd"),
        Error("absolute path"),
    ));
    c.push(gltf_case(
        "buffer //host",
        uri("//server/share/a.bin"),
        Error("absolute path"),
    ));
    c.push(gltf_case(
        "buffer file://",
        uri("file:///etc/passwd"),
        Error("is a file: URI"),
    ));
    c.push(gltf_case(
        "buffer file:",
        uri("file:m.bin"),
        Error("is a file: URI"),
    ));
    c.push(gltf_case(
        "buffer http",
        uri("http://example.com/a.bin"),
        Error("unsupported URI scheme"),
    ));
    c.push(gltf_case(
        "buffer bad %",
        uri("m%zz.bin"),
        Error("malformed percent-encoding"),
    ));
    c.push(gltf_case(
        "buffer bad base64",
        uri("data:application/octet-stream;base64,@@@@"),
        Error("invalid base64"),
    ));
    c.push(gltf_case(
        "buffer data not base64",
        uri("data:text/plain,abc"),
        Error("not base64"),
    ));
    c.push(gltf_case(
        "buffer missing",
        uri("missing.bin"),
        Error("cannot read buffer 0"),
    ));
    c.push(gltf_case(
        "buffer /dev/zero",
        uri("/dev/zero"),
        Error("absolute path"),
    ));
    c.push(gltf_case(
        "buffer a folder",
        uri("."),
        Error("not a regular file"),
    ));
    c.push(gltf_case(
        "a 100 kB URI",
        |j| j["buffers"][0]["uri"] = json!(format!("../{}", "a".repeat(100_000))),
        Error("aaaa…"),
    ));
    c.push(gltf_case(
        "byteLength 0",
        |j| j["buffers"][0]["byteLength"] = json!(0),
        Error("byteLength is 0"),
    ));
    c.push(gltf_case(
        "byteLength over the file",
        |j| j["buffers"][0]["byteLength"] = json!(100_000),
        Error("but byteLength is 100000"),
    ));
    c.push(gltf_case(
        "byteLength a petabyte",
        |j| j["buffers"][0]["byteLength"] = json!(1u64 << 50),
        Error("more than the limit"),
    ));
    c.push(gltf_case(
        "bufferView past its buffer",
        |j| j["bufferViews"][0]["byteOffset"] = json!(1 << 30),
        Error("m.gltf"),
    ));
    c.push(gltf_case(
        "bufferView of a missing buffer",
        |j| j["bufferViews"][0]["buffer"] = json!(7),
        Error("m.gltf"),
    ));
    c.push(gltf_case(
        "accessor count 10^12",
        |j| j["accessors"][0]["count"] = json!(1_000_000_000_000u64),
        Error("m.gltf"),
    ));
    c.push(gltf_case(
        "POSITION accessor out of range",
        |j| j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99),
        Error("m.gltf"),
    ));
    c.push(gltf_case(
        "indices accessor out of range",
        |j| j["meshes"][0]["primitives"][0]["indices"] = json!(99),
        Error("m.gltf"),
    ));
    c.push(gltf_case(
        "node cycle",
        |j| j["nodes"][0]["children"] = json!([0]),
        Error("m.gltf"),
    ));
    c.push(gltf_case(
        "default scene out of range",
        |j| j["scene"] = json!(5),
        Error("default scene 5 out of range"),
    ));
    c.push(gltf_case(
        "node's mesh out of range",
        |j| j["nodes"][0]["mesh"] = json!(42),
        Error("m.gltf"),
    ));
    c.push(gltf_case(
        "no triangles (points)",
        |j| j["meshes"][0]["primitives"][0]["mode"] = json!(0),
        Error("no triangles"),
    ));
    c.push(gltf_case(
        "unknown required extension",
        |j| j["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]),
        Error("requires the glTF extension `KHR_draco_mesh_compression`"),
    ));
    c.push(gltf_case(
        "NaN in the node matrix",
        |j| j["nodes"][0]["matrix"] = json!([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, "NaN"]),
        Error("m.gltf"),
    ));
    c.push(gltf_case(
        "image URI ../../etc/passwd (unused)",
        |j| j["images"] = json!([{"uri": "../../etc/passwd"}]),
        Error("image 0"),
    ));
    // --- GLB --------------------------------------------------------------------------------
    let json_ok = cube_writer(1.0).to_glb();
    c.push(model_case(
        "GLB magic only",
        "m.glb",
        b"glTF".to_vec(),
        Error("truncated"),
    ));
    c.push(model_case(
        "GLB version 1",
        "m.glb",
        glb(1, None, &[(JSON_CHUNK, b"{}")]),
        Error("container version 1"),
    ));
    c.push(model_case(
        "GLB length past the file",
        "m.glb",
        glb(2, Some(1 << 30), &[(JSON_CHUNK, b"{}")]),
        Error("truncated"),
    ));
    c.push(model_case(
        "GLB length under its header",
        "m.glb",
        glb(2, Some(4), &[(JSON_CHUNK, b"{}")]),
        Error("length of 4 bytes"),
    ));
    c.push(model_case(
        "GLB first chunk not JSON",
        "m.glb",
        glb(2, None, &[(BIN_CHUNK, b"abcd")]),
        Error("first chunk is not JSON"),
    ));
    let mut overflowing = glb(2, None, &[(JSON_CHUNK, b"{}  ")]);
    overflowing[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    c.push(model_case(
        "GLB chunk length 4 GiB",
        "m.glb",
        overflowing,
        Error("declares"),
    ));
    c.push(model_case(
        "GLB JSON chunk not JSON",
        "m.glb",
        glb(2, None, &[(JSON_CHUNK, b"nope")]),
        Error("invalid glTF JSON"),
    ));
    c.push(model_case(
        "GLB buffer without BIN chunk",
        "m.glb",
        glb(
            2,
            None,
            &[(
                JSON_CHUNK,
                br#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4}]}"#,
            )],
        ),
        Error("no uri and no (unused) GLB BIN chunk"),
    ));
    let mut padded = json_ok.clone();
    padded.extend(std::iter::repeat_n(0u8, 4 << 20));
    c.push(model_case(
        "GLB followed by 4 MiB of padding",
        "m.glb",
        padded,
        Accepted,
    ));
    let mut cut = json_ok.clone();
    cut.truncate(json_ok.len() - 10);
    c.push(model_case(
        "GLB cut short",
        "m.glb",
        cut,
        Error("truncated"),
    ));
    // --- images -----------------------------------------------------------------------------
    c.push(image_case(
        "PNG claiming 20000 × 20000",
        png_claiming(20_000),
        Error("20000 × 20000 texels"),
    ));
    c.push(image_case(
        "PNG claiming 2^31 × 2^31",
        png_claiming(1 << 31),
        Warning("cannot decode"),
    ));
    let mut truncated_png = png(8, 8);
    truncated_png.truncate(40);
    c.push(image_case(
        "truncated PNG",
        truncated_png,
        Warning("cannot decode"),
    ));
    c.push(image_case(
        "GIF as a base colour",
        b"GIF89a\x01\x00\x01\x00".to_vec(),
        Warning("not a glTF base colour format"),
    ));
    c.push(image_case(
        "random bytes as an image",
        vec![0x5a; 64],
        Warning("image 0"),
    ));
    c.push(image_case(
        "empty image file",
        Vec::new(),
        Warning("image 0"),
    ));
    // --- tables -----------------------------------------------------------------------------
    for command in ["inspect", "select", "tune"] {
        c.push(table_case(
            &format!("a glTF model given to {command}"),
            command,
            cube_writer(1.0).to_glb(),
            Error("a glTF model under a table's name, not a facetlod table"),
        ));
    }
    c.push(table_case(
        "empty table",
        "inspect",
        Vec::new(),
        Error("x.facetlod"),
    ));
    c.push(table_case(
        "random bytes",
        "select",
        vec![0xa5; 4096],
        Error("x.facetlod"),
    ));
    let mut short = table.to_vec();
    short.pop();
    c.push(table_case(
        "table cut by one byte",
        "inspect",
        short,
        Error("x.facetlod"),
    ));
    let mut flipped = table.to_vec();
    flipped[table.len() / 2] ^= 0x40;
    c.push(table_case(
        "table with a flipped bit",
        "tune",
        flipped,
        Error("x.facetlod"),
    ));
    let mut padded_table = table.to_vec();
    padded_table.extend(std::iter::repeat_n(0u8, 1 << 20));
    c.push(table_case(
        "table + 1 MiB of padding",
        "select",
        padded_table,
        Error("x.facetlod"),
    ));
    c.push(case(
        "/dev/zero as a table",
        vec![],
        &table_args("inspect", "/dev/zero"),
        Error("not a regular file"),
    ));
    c.push(case(
        "a folder as a table",
        vec![],
        &table_args("select", "."),
        Error("not a regular file"),
    ));
    c.push(case(
        "a missing table",
        vec![],
        &table_args("tune", "nope.facetlod"),
        Error("nope.facetlod"),
    ));
    // --- configs ----------------------------------------------------------------------------
    c.push(config_case(
        "config not TOML",
        b"[grid\nlights = ",
        Error("c.toml"),
    ));
    c.push(config_case(
        "config unknown key",
        b"[grid]\nlight = [1.0]\n",
        Error("light"),
    ));
    c.push(config_case(
        "config negative light",
        b"[grid]\nlights = [-1.0, 10.0]\n",
        Error("lights"),
    ));
    c.push(config_case(
        "config 40 camera distances",
        format!(
            "[grid]\ncamera_distances = [{}]\n",
            (2..42)
                .map(|d| format!("{d}.0"))
                .collect::<Vec<_>>()
                .join(", ")
        )
        .as_bytes(),
        Error("32"),
    ));
    c.push(config_case(
        "config camera distance 1",
        b"[grid]\ncamera_distances = [1.0, 4.0]\n",
        Error("camera_distances"),
    ));
    c.push(config_case(
        "config non-UTF-8",
        &[b'a', 0xff, b'\n'],
        Error("c.toml"),
    ));
    c.push(config_case(
        "config wrong type",
        b"[render]\nviewport_height = \"big\"\n",
        Error("viewport_height"),
    ));
    c.push(config_case(
        "config 17 MiB",
        &vec![b'#'; 17 << 20],
        Error("more than the limit"),
    ));
    c.push(case(
        "/dev/zero as a config",
        vec![],
        &["bake", "--config", "/dev/zero", "--print-config"],
        Error("not a regular file"),
    ));
    // --- manifests --------------------------------------------------------------------------
    c.push(manifest_case(
        "manifest not TOML",
        "[[model]\n",
        Error("man.toml"),
    ));
    c.push(manifest_case(
        "manifest unknown key",
        "[[model]]\npath = \"cube.glb\"\nlodz = [\"lod.glb\"]\n",
        Error("man.toml"),
    ));
    c.push(manifest_case(
        "manifest model missing",
        "[[model]]\npath = \"missing.glb\"\nlods = [\"lod.glb\"]\n",
        Error("missing.glb"),
    ));
    // --- options ----------------------------------------------------------------------------
    // select and tune need a viewing condition: given here unless the case is about it.
    c.push(option_case(
        "select --threshold 2",
        &[
            "select",
            "ok.facetlod",
            "--light",
            "100",
            "--observer",
            "0.5",
            "--distance",
            "4",
            "--threshold",
            "2",
        ],
        Error("--threshold"),
    ));
    c.push(option_case(
        "select --threshold nan",
        &[
            "select",
            "ok.facetlod",
            "--light",
            "100",
            "--observer",
            "0.5",
            "--distance",
            "4",
            "--threshold",
            "nan",
        ],
        Error("--threshold"),
    ));
    c.push(option_case(
        "select --distance -1",
        &[
            "select",
            "ok.facetlod",
            "--distance",
            "-1",
            "--light",
            "100",
            "--observer",
            "0.5",
            "--threshold",
            "0.1",
        ],
        Error("--distance"),
    ));
    c.push(option_case(
        "select --view-dir 0,0,0",
        &[
            "select",
            "ok.facetlod",
            "--light",
            "100",
            "--observer",
            "0.5",
            "--threshold",
            "0.1",
            "--distance",
            "4",
            "--view-dir",
            "0,0,0",
        ],
        Error("--view-dir"),
    ));
    c.push(option_case(
        "tune --steps 2^32",
        &[
            "tune",
            "ok.facetlod",
            "--threshold",
            "0.1",
            "--steps",
            "4294967296",
        ],
        Error("--steps"),
    ));
    c.push(option_case(
        "tune --budget nan",
        &[
            "tune",
            "ok.facetlod",
            "--light",
            "100",
            "--observer",
            "0.5",
            "--budget",
            "nan",
        ],
        Error("--budget"),
    ));
    c.push(option_case(
        "inspect --light nan",
        &["inspect", "ok.facetlod", "--light", "nan"],
        Error("--light"),
    ));
    c.push(option_case(
        "bake --fov -10",
        &["bake", "m.glb", "-l", "lod.glb", "--fov", "-10"],
        Error("fov"),
    ));
    c.push(option_case(
        "bake --viewport-height 0",
        &["bake", "m.glb", "-l", "lod.glb", "--viewport-height", "0"],
        Error("viewport"),
    ));
    c.push(option_case(
        "bake --generate-lods 2",
        &["bake", "m.glb", "--generate-lods", "2"],
        Error("--generate-lods"),
    ));
    c.push(option_case(
        "bake --max-memory 3X",
        &["bake", "m.glb", "-l", "lod.glb", "--max-memory", "3X"],
        Error("--max-memory"),
    ));
    c.push(option_case(
        "bake --max-memory 1K",
        &["bake", "m.glb", "-l", "lod.glb", "--max-memory", "1K"],
        Error("more than the limit"),
    ));
    c.push(option_case(
        "bake --max-image-size 0",
        &["bake", "m.glb", "-l", "lod.glb", "--max-image-size", "0"],
        Error("--max-image-size"),
    ));
    c.push(option_case(
        "bake --jobs 1000000",
        &["bake", "m.glb", "-l", "lod.glb", "--jobs", "1000000"],
        Error("--jobs"),
    ));
    c.push(option_case(
        "bake -o the model",
        &["bake", "m.glb", "-l", "lod.glb", "-o", "m.glb"],
        Error("m.glb"),
    ));
    c.push(option_case(
        "bake -o the LOD",
        &["bake", "m.glb", "-l", "lod.glb", "-o", "./lod.glb"],
        Error("lod.glb"),
    ));
    c.push(option_case(
        "bake a missing model",
        &["bake", "missing.glb", "-l", "lod.glb"],
        Error("missing.glb"),
    ));
    c.push(option_case(
        "bake /dev/zero as the model",
        &["bake", "/dev/zero", "-l", "lod.glb"],
        Error("/dev/zero"),
    ));
    c.push(option_case(
        "bake 20 LOD files",
        &[
            "bake", "m.glb", "-l", "lod.glb", "-l", "lod.glb", "-l", "lod.glb", "-l", "lod.glb",
            "-l", "lod.glb", "-l", "lod.glb", "-l", "lod.glb", "-l", "lod.glb", "-l", "lod.glb",
            "-l", "lod.glb", "-l", "lod.glb", "-l", "lod.glb", "-l", "lod.glb", "-l", "lod.glb",
            "-l", "lod.glb", "-l", "lod.glb", "-l", "lod.glb", "-l", "lod.glb", "-l", "lod.glb",
            "-l", "lod.glb",
        ],
        Error("16"),
    ));
    // Not a number: clap's own error, which would echo the whole value.
    let long = "x".repeat(100_000);
    c.push(Case {
        name: "a 100 kB option value".into(),
        files: vec![],
        args: ["select", "ok.facetlod", "--distance", "4", "--light", "100"]
            .iter()
            .map(|a| a.to_string())
            .chain([
                "--observer".into(),
                "0.5".into(),
                "--threshold".into(),
                long,
            ])
            .collect(),
        expect: Error("--threshold"),
    });
    c.push(option_case(
        "bake --generate-lods with 30 ratios",
        &["bake", "m.glb", "--generate-lods", &["0.5"; 30].join(",")],
        Error("16"),
    ));
    let mut same = vec![
        "bake",
        "m.glb",
        "-l",
        "./m.glb",
        "-l",
        "lod.glb",
        "-o",
        "s.facetlod",
    ];
    same.extend_from_slice(TINY);
    c.push(option_case(
        "LOD = the model",
        &same,
        Warning("same file as LOD 0"),
    ));
    c
}

/// The largest peak resident set of any waited-for child so far (Linux, macOS: `getrusage`).
fn children_peak_rss() -> u64 {
    // SAFETY: getrusage writes into the zeroed struct it is given and nothing else.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) };
    assert_eq!(rc, 0, "getrusage");
    // ru_maxrss is in KiB on Linux.
    usage.ru_maxrss as u64 * 1024
}

#[test]
fn every_hostile_input_gets_a_clear_answer_within_bounded_memory() {
    let root = std::env::temp_dir().join(format!("facetlod-hostile-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let table = valid_table(&root);
    let cases = corpus(&table);
    assert!(cases.len() >= 60, "the corpus has {} cases", cases.len());
    let mut failures = Vec::new();
    for (i, c) in cases.iter().enumerate() {
        let dir = root.join(format!("case-{i:03}"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("ok.facetlod"), &table).unwrap();
        for (name, bytes) in &c.files {
            std::fs::write(dir.join(name), bytes).unwrap();
        }
        let mut child = Command::new(BIN)
            .args(&c.args)
            .current_dir(&dir)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let started = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if started.elapsed() > TIMEOUT {
                let _ = child.kill();
                failures.push(format!("{}: hung (killed after {TIMEOUT:?})", c.name));
                break child.wait().unwrap();
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let mut stderr = String::new();
        use std::io::Read;
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut stderr)
            .unwrap();
        let errors: Vec<&str> = stderr.lines().filter(|l| l.contains("error:")).collect();
        let problem = if stderr.contains("panicked") || status.code().is_none_or(|c| c == 101) {
            Some(format!("crashed or panicked ({status}): {stderr}"))
        } else {
            match c.expect {
                Expect::Error(needle) => match errors.as_slice() {
                    _ if status.success() => Some(format!("accepted; stderr: {stderr}")),
                    [line] if line.contains(needle) && line.len() <= 600 => None,
                    [line] => Some(format!(
                        "error {line:?} lacks {needle:?} or is too long ({} chars)",
                        line.len()
                    )),
                    _ => Some(format!("expected one error line, got: {stderr}")),
                },
                Expect::Warning(needle) => {
                    if !status.success() {
                        Some(format!("failed: {stderr}"))
                    } else if !stderr
                        .lines()
                        .any(|l| l.contains("warning:") && l.contains(needle))
                    {
                        Some(format!("no warning with {needle:?}: {stderr}"))
                    } else {
                        None
                    }
                }
                Expect::Accepted => (!status.success()).then(|| format!("refused: {stderr}")),
            }
        };
        if let Some(p) = problem {
            failures.push(format!("{}: {p}", c.name));
        }
    }
    let peak = children_peak_rss();
    eprintln!(
        "{} hostile inputs, {} failures, largest peak RSS {:.1} MiB",
        cases.len(),
        failures.len(),
        peak as f64 / (1 << 20) as f64
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(
        peak <= PEAK_RSS_BOUND,
        "peak RSS {peak} bytes over {PEAK_RSS_BOUND}"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// A procedural cylinder as a GLB.
fn cylinder_glb(radius: f32, half_height: f32, segments: u32) -> Vec<u8> {
    let m = facetlod_bake::procedural::cylinder_with(radius, half_height, segments, true);
    let p: Vec<[f32; 3]> = m.positions.iter().map(|v| v.to_array()).collect();
    let n: Vec<[f32; 3]> = m.normals.iter().map(|v| v.to_array()).collect();
    let idx: Vec<u32> = m.triangles.iter().flatten().copied().collect();
    let mut w = GltfWriter::new();
    w.add_triangle_mesh(&p, Some(&n), &idx, json!({"name": m.name}));
    w.to_glb()
}

/// This process's child's resident set in bytes (Linux), sampled while it runs.
fn rss_of(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    Some(line.split_whitespace().nth(1)?.parse::<u64>().ok()? * 1024)
}

/// The soak test: one batch bake of a folder of generated models (`FACETLOD_SOAK_MODELS`,
/// default 200, one in 20 of them broken) on `--preset preview` (`FACETLOD_SOAK_ARGS` adds
/// flags, e.g. `--viewport-height 120` for a shorter run): every good table is written, every
/// bad model is listed by name, and the resident memory sampled over the run stays flat (the
/// last quarter's peak within 10 % + 16 MiB of the first quarter's). About 50 minutes on 2 cores
/// at the defaults:
///
/// ```text
/// cargo test --release -p facetlod --test hostile -- --ignored --nocapture soak
/// ```
#[test]
#[ignore = "a soak run of minutes; see docs/reliability.md"]
fn soak_a_batch_bake_of_many_models_with_some_broken() {
    let count: usize = std::env::var("FACETLOD_SOAK_MODELS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200);
    let extra: Vec<String> = std::env::var("FACETLOD_SOAK_ARGS")
        .map(|v| v.split_whitespace().map(str::to_owned).collect())
        .unwrap_or_default();
    let root = std::env::temp_dir().join(format!("facetlod-soak-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let models = root.join("models");
    std::fs::create_dir_all(&models).unwrap();
    let mut good = Vec::new();
    let mut bad = Vec::new();
    for i in 0..count {
        let name = format!("m{i:03}");
        // Every model has a coarser LOD beside it (`NAME-0.5.glb`, the folder convention).
        let segments = 24 + (i as u32 % 40);
        let lod = cylinder_glb(1.0, 1.0 + 0.01 * i as f32, segments / 2);
        std::fs::write(models.join(format!("{name}-0.5.glb")), lod).unwrap();
        let model = if i % 20 == 7 {
            bad.push(name.clone());
            match (i / 20) % 4 {
                0 => b"not a model".to_vec(),
                1 => {
                    let mut g = cylinder_glb(1.0, 1.0, segments);
                    g.truncate(g.len() / 2);
                    g
                }
                2 => glb(2, None, &[(JSON_CHUNK, b"{\"asset\": 7}")]),
                _ => {
                    let mut g = cylinder_glb(1.0, 1.0, segments);
                    g[4] = 9; // container version 9
                    g
                }
            }
        } else {
            good.push(name.clone());
            cylinder_glb(1.0, 1.0 + 0.01 * i as f32, segments)
        };
        std::fs::write(models.join(format!("{name}.glb")), model).unwrap();
    }
    let out_dir = root.join("tables");
    let child = Command::new(BIN)
        .args([
            "bake",
            "models",
            "--output-dir",
            "tables",
            "--preset",
            "preview",
            "--quiet",
        ])
        .args(&extra)
        .current_dir(&root)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let sampler = std::thread::spawn(move || {
        let mut samples = Vec::new();
        while let Some(rss) = rss_of(pid) {
            samples.push(rss);
            std::thread::sleep(Duration::from_millis(200));
        }
        samples
    });
    let started = Instant::now();
    let out = child.wait_with_output().unwrap();
    let samples = sampler.join().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!out.status.success(), "bad models must fail the batch");
    for name in &good {
        let table = std::fs::read(out_dir.join(format!("{name}.facetlod")))
            .unwrap_or_else(|e| panic!("{name}: no table: {e}"));
        facetlod_tables::Table::open(&table).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    for name in &bad {
        assert!(
            !out_dir.join(format!("{name}.facetlod")).exists(),
            "{name}: a broken model got a table"
        );
        assert!(
            stderr.lines().any(|l| l.contains(&format!("{name}.glb"))),
            "{name} not listed: {stderr}"
        );
    }
    let quarter = (samples.len() / 4).max(1);
    let first = samples[..quarter].iter().copied().max().unwrap_or(0);
    let last = samples[samples.len() - quarter..]
        .iter()
        .copied()
        .max()
        .unwrap_or(0);
    eprintln!(
        "soak: {count} models ({} broken) in {:.0} s; {} RSS samples, peak {:.1} MiB in the \
         first quarter, {:.1} MiB in the last",
        bad.len(),
        started.elapsed().as_secs_f64(),
        samples.len(),
        first as f64 / (1 << 20) as f64,
        last as f64 / (1 << 20) as f64
    );
    assert!(
        last <= first + first / 10 + (16 << 20),
        "memory grew over the run: {first} → {last} bytes"
    );
    let _ = std::fs::remove_dir_all(&root);
}

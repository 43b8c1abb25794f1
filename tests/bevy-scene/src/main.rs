//! `bevy-scene-check FILE.scn.ron [EXPECTED.json] [--reserialize]`
//!
//! Loads a facetlod Bevy scene exactly the way Bevy 0.19's `WorldAssetLoader` does
//! (`ron::de::Deserializer::from_bytes` + `bevy_world_serialization::serde::WorldDeserializer`),
//! writes it into a `World` with `DynamicWorld::write_to_world`, and prints each entity's
//! `VisibilityRange`. With EXPECTED (the `.scn.json` written beside the scene) it checks that
//! entity k (in file order) carries level k's start_margin/end_margin/use_aabb, f32-exact
//! (`null` = +infinity), and exits 1 otherwise. `--reserialize` also prints the loaded world as
//! Bevy itself serialises it (`DynamicWorld::serialize`), i.e. Bevy's canonical RON.

use std::{any::TypeId, ops::Range, process::ExitCode};

use bevy_asset::{AssetPath, LoadFromPath, UntypedHandle};
use bevy_camera::visibility::VisibilityRange;
use bevy_ecs::{entity::EntityHashMap, reflect::AppTypeRegistry, world::World};
use bevy_reflect::{FromReflect, ReflectDeserialize, ReflectSerialize, TypePath};
use bevy_world_serialization::{serde::WorldDeserializer, DynamicWorld};
use ron::de::Deserializer as RonDeserializer;
use serde_json::Value;

/// facetlod scenes reference no assets; a handle path in the file is an error.
struct NoAssets;

impl LoadFromPath for NoAssets {
    fn load_from_path_erased(&mut self, _type_id: TypeId, path: AssetPath<'static>) -> UntypedHandle {
        eprintln!("error: the scene references an asset ({path}); this checker loads no assets");
        std::process::exit(2);
    }
}

fn registry() -> AppTypeRegistry {
    let registry = AppTypeRegistry::default();
    {
        let mut r = registry.write();
        r.register::<VisibilityRange>();
        // Range<T> is reflected as an opaque value with only Clone; a scene file can carry it
        // only once serde is registered for it (Bevy's own plugins do not do this).
        r.register_type_data::<Range<f32>, ReflectSerialize>();
        r.register_type_data::<Range<f32>, ReflectDeserialize>();
    }
    registry
}

fn load(bytes: &[u8], registry: &AppTypeRegistry) -> Result<DynamicWorld, String> {
    let mut de = RonDeserializer::from_bytes(bytes).map_err(|e| format!("Could not parse RON: {e}"))?;
    let seed = WorldDeserializer { type_registry: &registry.read(), load_from_path: &mut NoAssets };
    serde::de::DeserializeSeed::deserialize(seed, &mut de)
        .map_err(|e| format!("Could not parse RON: {}", de.span_error(e)))
}

/// A JSON number as f32, parsed from its decimal text; `null` is +infinity.
fn jf32(v: &Value) -> Result<f32, String> {
    match v {
        Value::Null => Ok(f32::INFINITY),
        Value::Number(n) => n.to_string().parse::<f32>().map_err(|e| format!("{n}: {e}")),
        _ => Err(format!("not a number or null: {v}")),
    }
}

fn jpair(level: &Value, key: &str) -> Result<[f32; 2], String> {
    let a = level[key].as_array().filter(|a| a.len() == 2).ok_or(format!("{key}: expected [a, b]"))?;
    Ok([jf32(&a[0])?, jf32(&a[1])?])
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let reserialize = args.iter().any(|a| a == "--reserialize");
    let pos: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    if pos.is_empty() || pos.len() > 2 {
        eprintln!("usage: bevy-scene-check FILE.scn.ron [EXPECTED.json] [--reserialize]");
        return ExitCode::from(2);
    }
    match run(pos[0], pos.get(1).map(|s| s.as_str()), reserialize) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

fn run(file: &str, expected: Option<&str>, reserialize: bool) -> Result<bool, String> {
    let bytes = std::fs::read(file).map_err(|e| format!("{file}: {e}"))?;
    let registry = registry();
    let scene = load(&bytes, &registry).map_err(|e| format!("{file}: {e}"))?;

    // Bevy maps every key to one spawned entity, so a repeated key silently merges entities.
    let mut keys = std::collections::HashSet::new();
    for d in &scene.entities {
        if !keys.insert(d.entity) {
            return Err(format!("{file}: entity key {} appears more than once", d.entity.to_bits()));
        }
        // write_to_world panics on a component it cannot build (e.g. a missing field, since
        // VisibilityRange has no #[reflect(Default)]); report that cleanly first.
        for c in &d.components {
            if c.represents::<VisibilityRange>() && VisibilityRange::from_reflect(c.as_partial_reflect()).is_none() {
                return Err(format!(
                    "{file}: entity key {}: incomplete VisibilityRange (start_margin, end_margin and use_aabb are all required)",
                    d.entity.to_bits()
                ));
            }
        }
    }

    let mut world = World::new();
    world.insert_resource(registry.clone());
    let mut map = EntityHashMap::default();
    scene.write_to_world(&mut world, &mut map).map_err(|e| format!("write_to_world: {e}"))?;

    println!(
        "{file}: bevy_world_serialization 0.19.1, {} entities, {} resources; component {}",
        scene.entities.len(),
        scene.resources.len(),
        VisibilityRange::type_path()
    );
    let mut got = Vec::new();
    for d in &scene.entities {
        let e = map[&d.entity];
        let Some(v) = world.get::<VisibilityRange>(e) else {
            return Err(format!("entity {} ({}) has no VisibilityRange", d.entity.to_bits(), d.entity));
        };
        println!(
            "  key {} (scene entity {}) -> {}: start_margin {:?}..{:?}, end_margin {:?}..{:?}, use_aabb {}",
            d.entity.to_bits(),
            d.entity,
            e,
            v.start_margin.start,
            v.start_margin.end,
            v.end_margin.start,
            v.end_margin.end,
            v.use_aabb
        );
        got.push(v.clone());
    }

    if reserialize {
        let out = DynamicWorld::from_world(&world)
            .serialize(&registry.read())
            .map_err(|e| format!("serialize: {e}"))?;
        println!("--- as Bevy 0.19.1 serialises the loaded world ---\n{out}");
    }

    let Some(exp) = expected else { return Ok(true) };
    let text = std::fs::read_to_string(exp).map_err(|e| format!("{exp}: {e}"))?;
    let json: Value = serde_json::from_str(&text).map_err(|e| format!("{exp}: {e}"))?;
    let levels = json["levels"].as_array().ok_or(format!("{exp}: no \"levels\" array"))?;
    let mut ok = true;
    if levels.len() != got.len() {
        eprintln!("MISMATCH: {} levels expected, {} entities loaded", levels.len(), got.len());
        ok = false;
    }
    for (k, (l, v)) in levels.iter().zip(&got).enumerate() {
        let s = jpair(l, "start_margin").map_err(|e| format!("{exp} level {k}: {e}"))?;
        let t = jpair(l, "end_margin").map_err(|e| format!("{exp} level {k}: {e}"))?;
        let aabb = l["use_aabb"].as_bool().unwrap_or(false);
        let have = ([v.start_margin.start, v.start_margin.end], [v.end_margin.start, v.end_margin.end]);
        // Bitwise-exact (f32 ==, and +inf == +inf).
        let same = |a: [f32; 2], b: [f32; 2]| a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits();
        if !same(have.0, s) || !same(have.1, t) || v.use_aabb != aabb {
            eprintln!(
                "MISMATCH level {k}: expected start {s:?} end {t:?} use_aabb {aabb}, loaded start {:?} end {:?} use_aabb {}",
                have.0, have.1, v.use_aabb
            );
            ok = false;
        }
    }
    if ok {
        println!("OK: {} levels match {exp} exactly", levels.len());
    }
    Ok(ok)
}

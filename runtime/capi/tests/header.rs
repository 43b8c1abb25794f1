//! `include/facetlod.h` is what cbindgen generates from `src/lib.rs` with `cbindgen.toml`: this
//! test regenerates it and fails on any difference (`FACETLOD_BLESS=1` writes it instead).

#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]

use std::path::Path;

#[test]
fn the_committed_header_is_the_generated_one() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).expect("config");
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .expect("cbindgen")
        .write(&mut generated);
    let path = crate_dir.join("include/facetlod.h");
    if std::env::var_os("FACETLOD_BLESS").is_some() {
        std::fs::write(&path, &generated).expect("write the header");
        return;
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "include/facetlod.h is stale: run `FACETLOD_BLESS=1 cargo test -p facetlod-capi --test \
         header` and commit it\n--- generated ---\n{}",
        String::from_utf8_lossy(&generated)
    );
}

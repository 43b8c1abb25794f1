//! facetlod's end-to-end tests, one module per property, in one test binary (so the stack is
//! linked once): `cargo test -p facetlod-e2e` runs them all, `cargo test -p facetlod-e2e --test
//! e2e convergence` one module. Real models come from `../shared/models` (skipped with a notice
//! when absent, a failure when `CI=true`).

mod bunny_bake;
mod convergence;
mod cylinder_trends;
mod display_pitch;
mod lods;
mod silhouettes;
mod spot_masking;

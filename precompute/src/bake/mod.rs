//! `bake` stage (in progress, issue 5).

//! `bake` stage (skeleton; filled by its issue).

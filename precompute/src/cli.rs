//! `cli` stage (skeleton; filled by its issue).

//! `scene` stage (skeleton; filled by its issue).

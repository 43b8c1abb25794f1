//! `camera` stage (skeleton; filled by its issue).

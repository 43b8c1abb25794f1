//! `render` stage (skeleton; filled by its issue).

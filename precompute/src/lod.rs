//! `lod` stage (skeleton; filled by its issue).

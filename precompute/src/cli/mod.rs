//! `cli` stage (in progress, issue 5).

//! The facetlod table format (skeleton; see issue 2).
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

//! facetlod runtime selector (skeleton; see issue 2).
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

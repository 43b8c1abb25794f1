//! The perceptual metric of SPEC §2 (skeleton; see issue 3).

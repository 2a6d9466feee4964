//! `lbcbf-geometry` (work in progress).
#![warn(missing_docs)]

//! `lbcbf-filter` (work in progress).
#![warn(missing_docs)]

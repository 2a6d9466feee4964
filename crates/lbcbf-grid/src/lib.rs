//! `lbcbf-grid` (work in progress).
#![warn(missing_docs)]

//! `lbcbf-sim` (work in progress).
#![warn(missing_docs)]

//! The error type of this crate.

/// Everything that can go wrong when building or evaluating a model.
///
/// Panic policy: no public function of this crate panics on bad input; a
/// malformed argument is reported with one of these variants, carrying the
/// offending numbers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DynamicsError {
    /// A physical parameter that must be positive (a mass, a length, a bound)
    /// is zero, negative or not finite.
    #[error("parameter `{name}` must be positive and finite, got {value}")]
    NonPositiveParameter {
        /// Name of the parameter, as in the paper (`m1`, `a_m`, ...).
        name: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        /// What was checked (`state`, `input`, `bound`, ...).
        what: &'static str,
        /// Index of the first offending entry.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Two lengths that must agree differ.
    #[error("dimension mismatch for {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// What was checked.
        what: &'static str,
        /// The expected length.
        expected: usize,
        /// The length that was given.
        got: usize,
    },
    /// A box has a lower bound above its upper bound.
    #[error("empty box in coordinate {index}: lower {lower} > upper {upper}")]
    EmptyBox {
        /// Coordinate index.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// A half-space `a^T u <= b` has a zero normal `a`.
    #[error("half-space {index} has a zero normal")]
    ZeroNormal {
        /// Index of the half-space.
        index: usize,
    },
    /// An embedding names a state coordinate that does not exist, or the same
    /// coordinate twice.
    #[error("invalid embedding: position indices {indices:?} for a state of dimension {n}")]
    InvalidEmbedding {
        /// The position indices that were given.
        indices: Vec<usize>,
        /// The state dimension.
        n: usize,
    },
    /// The equilibrium input lies outside the input set.
    #[error("equilibrium input violates half-space {index} by {violation}")]
    EquilibriumOutsideInputSet {
        /// Index of the violated half-space.
        index: usize,
        /// `a^T u_eq - b > 0`.
        violation: f64,
    },
}

/// Returns [`DynamicsError::NonFinite`] for the first non-finite entry.
pub fn check_finite(what: &'static str, values: &[f64]) -> Result<(), DynamicsError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(DynamicsError::NonFinite {
            what,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Returns [`DynamicsError::NonPositiveParameter`] unless `value` is positive
/// and finite.
pub fn check_positive(name: &'static str, value: f64) -> Result<(), DynamicsError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(DynamicsError::NonPositiveParameter { name, value })
    }
}

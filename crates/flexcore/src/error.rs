//! Errors of flexcore. Every failure a user can cause is a value, never a panic.

use std::fmt;

/// A parameter that is out of its valid range, found when a model or controller is built.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    /// The parameter's name as the user wrote it (e.g. `"m1"`, `"links[1].length"`).
    pub field: String,
    /// The offending value, printed.
    pub value: String,
    /// What was expected (e.g. `"a finite number > 0"`).
    pub expected: String,
}

impl ParamError {
    pub fn new(
        field: impl Into<String>,
        value: impl fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        Self {
            field: field.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} = {} is invalid: expected {}",
            self.field, self.value, self.expected
        )
    }
}

impl std::error::Error for ParamError {}

/// Checks that `value` is finite and `> 0`.
pub fn require_positive(field: &str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(field, value, "a finite number > 0"))
    }
}

/// Checks that `value` is finite and `>= 0`.
pub fn require_non_negative(field: &str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(field, value, "a finite number >= 0"))
    }
}

/// Checks that `value` is finite.
pub fn require_finite(field: &str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ParamError::new(field, value, "a finite number"))
    }
}

/// A numerical failure while evaluating a model at a state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelError {
    /// The mass matrix lost positive definiteness (bad parameters, or a deflection far outside
    /// the small-deflection range of an assumed-modes model).
    MassMatrixNotPositiveDefinite,
    /// A controller or constraint needed an inertia block that is singular here
    /// (e.g. non-collocated partial feedback linearization where the coupling vanishes).
    SingularCoupling,
    /// A state, input or intermediate quantity (e.g. inside an integrator stage) is no longer
    /// finite: a numerical blow-up, not a property of the model.
    NonFinite,
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::MassMatrixNotPositiveDefinite => {
                write!(
                    f,
                    "mass matrix is not positive definite (check masses, lengths and inertias)"
                )
            }
            ModelError::SingularCoupling => {
                write!(f, "inertial coupling is singular at this state")
            }
            ModelError::NonFinite => {
                write!(
                    f,
                    "a state or an intermediate value is not finite (numerical blow-up)"
                )
            }
        }
    }
}

impl std::error::Error for ModelError {}

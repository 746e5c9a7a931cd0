//! Error type of the core. Every failure that a caller can act on is a variant with a
//! message that names the offending field or the numerical condition.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum PericemError {
    /// Invalid input: names the field and what is allowed.
    #[error("invalid input: {field}: {message}")]
    Input { field: String, message: String },
    /// The sparse factorization found a non-positive pivot.
    #[error("tangent is not positive definite ({0})")]
    NotPositiveDefinite(String),
    /// Internal failure of the linear algebra backend.
    #[error("linear algebra failure: {0}")]
    LinearAlgebra(String),
    /// JSON specification could not be parsed.
    #[error("specification error: {0}")]
    Spec(String),
}

pub type Result<T> = std::result::Result<T, PericemError>;

pub(crate) fn input_err<T>(field: &str, message: impl Into<String>) -> Result<T> {
    Err(PericemError::Input { field: field.to_string(), message: message.into() })
}

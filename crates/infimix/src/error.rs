//! The library's error type.
//!
//! Every message says what was wrong and, where it can, what to change
//! ("rewards contain NaN at index 17"). The library never panics on user input:
//! bad data, impossible hyperparameters and numerical breakdowns all come back
//! as one of these variants.

/// Errors returned by every fallible function of the library.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The data given to a function is unusable (NaN, wrong dimension, empty, ...).
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// A hyperparameter is outside its valid range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// A numerical computation broke down (e.g. a matrix that should be positive
    /// definite is not, even after recovery).
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// External data that a computation needs (e.g. the CEC 2013 composition
    /// function data files) is missing or malformed.
    #[error("missing data: {0}")]
    MissingData(String),
}

/// Shorthand for `Result<T, infimix::Error>`.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An [`Error::InvalidInput`] from anything printable.
    pub fn input(msg: impl Into<String>) -> Self {
        Error::InvalidInput(msg.into())
    }
    /// An [`Error::InvalidParameter`] from anything printable.
    pub fn param(msg: impl Into<String>) -> Self {
        Error::InvalidParameter(msg.into())
    }
    /// An [`Error::Numerical`] from anything printable.
    pub fn numerical(msg: impl Into<String>) -> Self {
        Error::Numerical(msg.into())
    }
}

/// A number as messages print it: as Rust writes it for ordinary magnitudes,
/// with an exponent for very large or very small ones (Rust's `{}` writes
/// `1e-300` with 300 digits).
pub fn number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-5..1e16).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Checks that every value of `values` is finite; the error names the first bad index.
pub fn check_finite(what: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::input(format!(
            "{what} contain {} at index {i}; every value must be a finite number",
            describe_non_finite(values[i])
        ))),
    }
}

/// The [`Error::InvalidParameter`] unless the parameter `what` (a name such as
/// `"NIW prior: kappa_0"`) has a finite value `v > 0`.
pub(crate) fn check_positive(what: impl std::fmt::Display, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::param(format!(
            "{what} = {} must be a finite number > 0",
            number(v)
        )))
    }
}

/// The [`Error::InvalidParameter`] unless the parameter `what` has a finite
/// value `v >= 0`.
pub(crate) fn check_non_negative(what: impl std::fmt::Display, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Error::param(format!(
            "{what} = {} must be a finite number >= 0",
            number(v)
        )))
    }
}

/// "NaN", "+infinity" or "-infinity".
pub fn describe_non_finite(v: f64) -> &'static str {
    if v.is_nan() {
        "NaN"
    } else if v > 0.0 {
        "+infinity"
    } else {
        "-infinity"
    }
}

//! What the saved forms of the algorithms and of a session share (see
//! [`crate::persist`] for the state files they make up): floats that may be
//! infinite or NaN ([`float`]), and the checks that saved points have the
//! dimension and finite values of the run they belong to.

pub mod float;

use crate::error::{Error, Result};

/// The error unless every point of `points` has `d` finite values; `what`
/// names them.
pub fn check_points(what: &str, points: &[Vec<f64>], d: usize) -> Result<()> {
    for (i, x) in points.iter().enumerate() {
        if x.len() != d {
            return Err(Error::input(format!(
                "{what}: point {i} has {} values, not {d}",
                x.len()
            )));
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(Error::input(format!("{what}: point {i} is not finite")));
        }
    }
    Ok(())
}

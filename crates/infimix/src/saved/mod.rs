//! What the saved forms of the algorithms and of a session share (see
//! [`crate::persist`] for the state files they make up): floats that may be
//! infinite or NaN ([`float`]), and the checks that saved points have the
//! dimension and finite values of the run they belong to.

pub mod float;

use crate::error::{Error, Result};

/// The largest count of iterations or evaluations a state file may hold:
/// `2^53`, far more than any run makes, and small enough that counting on
/// cannot overflow (a hand-edited count of `2^64 - 1` would make the next
/// `tell` overflow) and that every count is exact as an f64.
pub const MAX_COUNT: usize = 1 << 53;

/// The error unless `n <= MAX_COUNT`; `what` names the count.
pub fn check_count(what: &str, n: usize) -> Result<()> {
    if n > MAX_COUNT {
        return Err(Error::input(format!(
            "{what} = {n} is more than any run makes (at most 2^53)"
        )));
    }
    Ok(())
}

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

//! Dirichlet-process mixtures of Gaussians with a Normal-inverse-Wishart base
//! measure: collapsed Gibbs sampling with split-merge moves, the concentration
//! update of Escobar and West, and truncated variational inference.

pub(crate) mod categorical;
pub mod concentration;
pub mod gibbs;
pub mod mixture;
pub mod vi;

use crate::error::Result;
use crate::niw::check_data;

/// The number of points n and their weights, after [`check_data`]: the given
/// weights, or 1 for every point when there are none. What every fit does with
/// its input first.
pub(crate) fn checked_weights(
    data: &[f64],
    d: usize,
    weights: Option<&[f64]>,
) -> Result<(usize, Vec<f64>)> {
    let n = check_data(data, d, weights)?;
    Ok((n, weights.map_or_else(|| vec![1.0; n], |w| w.to_vec())))
}

/// The squared Euclidean distance |a - b|^2.
#[inline]
pub(crate) fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(u, v)| (u - v) * (u - v)).sum()
}

//! Dirichlet-process mixtures of Gaussians with a Normal-inverse-Wishart base
//! measure: collapsed Gibbs sampling with split-merge moves, the concentration
//! update of Escobar and West, and truncated variational inference.
//!
//! Both fits work on data far from the origin minus a reference point (their
//! mean) and return locations in the data's frame, so that a large common
//! offset (Unix times in microseconds) does not enter their rounding; data near
//! the origin are fitted as they are (the module `shift`).

pub(crate) mod categorical;
pub mod concentration;
pub mod gibbs;
pub mod mixture;
pub(crate) mod shift;
pub mod vi;

use crate::error::Result;
use crate::niw::check_data;

/// The number of points n and their weights, after [`check_data`]: the given
/// weights, or 1 for every point when there are none. What every fit does with
/// its input first; it also refuses, before they are allocated, the d x d
/// matrices of at least `clusters` clusters that do not fit in the memory
/// available ([`crate::sizes::check_mixture_fits`]).
pub(crate) fn checked_weights(
    data: &[f64],
    d: usize,
    weights: Option<&[f64]>,
    clusters: usize,
) -> Result<(usize, Vec<f64>)> {
    let n = check_data(data, d, weights)?;
    crate::sizes::check_mixture_fits(n, d, clusters)?;
    Ok((n, weights.map_or_else(|| vec![1.0; n], |w| w.to_vec())))
}

/// The points as a fit works on them, and the reference point subtracted: the
/// data centred when they are far from the origin ([`shift::Shift::of_data`]),
/// then dequantised where they lie on a lattice ([`crate::niw::resolution`]:
/// noise drawn from `rng`; continuous data come back as given, with no draw).
/// `weights` are the checked weights of [`checked_weights`].
pub(crate) fn prepared_data<'a, R: rand::Rng + ?Sized>(
    data: &'a [f64],
    d: usize,
    weights: &[f64],
    rng: &mut R,
) -> Result<(shift::Shift, std::borrow::Cow<'a, [f64]>)> {
    let shift = shift::Shift::of_data(data, d, weights)?;
    let q = crate::niw::resolution(data, d);
    let x = crate::niw::dequantised(shift.centre(data), &q, rng);
    Ok((shift, x))
}

/// The squared Euclidean distance |a - b|^2.
#[inline]
pub(crate) fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(u, v)| (u - v) * (u - v)).sum()
}

/// Sample weights are multiplicities (weight 2 counts like a duplicated point,
/// scikit-learn's `sample_weight` convention), so weights that sum to much less
/// than the number of points make the data count like few points and the prior
/// dominate: relative weights that sum to 1 put every point in a cluster of its
/// own. A warning that says what to do when the weights sum to less than half the
/// number of points with positive weight, `None` otherwise.
pub fn weight_scale_warning(weights: &[f64]) -> Option<String> {
    let total: f64 = weights.iter().sum();
    let n = weights.iter().filter(|&&w| w > 0.0).count();
    (total.is_finite() && total < 0.5 * n as f64).then(|| {
        format!(
            "the weights sum to {total:.4} for {n} weighted points: weights are multiplicities \
             (weight 2 counts like a duplicated point), so the data counts like {total:.4} points \
             and the prior dominates the fit; if they are relative weights, rescale them to sum \
             to the number of points (`infimix cluster --relative-weights`, \
             `infimix.relative_weights(w)` in Python)"
        )
    })
}

/// Relative weights rescaled to multiplicities that sum to the number of points
/// with positive weight (their ratios, which are all relative weights say, kept).
/// Weights whose sum overflows (1e308 each) are divided by the largest first.
/// Weights that sum to zero, or are not finite, are returned as they are (the
/// fit reports them).
pub fn relative_weights(weights: &[f64]) -> Vec<f64> {
    let mut total: f64 = weights.iter().sum();
    let n = weights.iter().filter(|&&w| w > 0.0).count();
    let finite = weights.iter().all(|w| w.is_finite());
    if total.is_infinite() && finite {
        let max = weights.iter().fold(0.0f64, |a, &w| a.max(w));
        let scaled: Vec<f64> = weights.iter().map(|w| w / max).collect();
        total = scaled.iter().sum();
        return scaled.iter().map(|w| w * n as f64 / total).collect();
    }
    if !(total > 0.0 && total.is_finite()) {
        return weights.to_vec();
    }
    weights.iter().map(|w| w * n as f64 / total).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_that_sum_to_one_warn_and_rescale_to_the_point_count() {
        let w = [0.25, 0.25, 0.5, 0.0];
        let msg = weight_scale_warning(&w).unwrap();
        assert!(
            msg.contains("sum to 1.0000") && msg.contains("--relative-weights"),
            "{msg}"
        );
        assert_eq!(relative_weights(&w), vec![0.75, 0.75, 1.5, 0.0]);
        assert!(weight_scale_warning(&relative_weights(&w)).is_none());
        assert!(weight_scale_warning(&[1.0, 2.0, 0.5]).is_none());
        assert!(weight_scale_warning(&[0.0, 0.0]).is_none());
        // Weights whose sum overflows keep their ratios.
        assert_eq!(
            relative_weights(&[1e308, 1e308, 0.5e308]),
            vec![1.2, 1.2, 0.6]
        );
    }
}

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

/// The fraction of rows (of positive weight) from which [`repeated_rows_warning`]
/// warns: iris repeats 1 row in 150 (0.7%), which it leaves alone.
const REPEATED_ROWS_WARN: f64 = 0.05;

/// Rows that repeat an earlier row exactly are independent observations at one
/// place to the model (as weights are multiplicities): a cluster of repeats has
/// no spread, its marginal likelihood grows as the prior's scale falls, and the
/// posterior prefers many small clusters of repeats (100 rows of three
/// Gaussians each repeated 5 times: 32 clusters). Coordinates on a lattice are
/// left out of the comparison, because the fits dequantise them
/// ([`crate::niw::resolution`]), and so are constant ones. A warning that says
/// what to do when at least 5% of the rows of positive weight repeat an earlier
/// one in the other coordinates, `None` otherwise (also when every coordinate is
/// on a lattice or constant, and when `weights` has not one entry per row: the
/// fit reports that). Rows are compared by a 64-bit hash of their values (a
/// collision, about n^2 / 2^65, can only raise the count); the lattice test sorts
/// each column, so O(n d log n) time and a set of n hashes.
pub fn repeated_rows_warning(data: &[f64], d: usize, weights: Option<&[f64]>) -> Option<String> {
    use std::hash::{BuildHasher, Hasher};
    let n = data.len().checked_div(d)?;
    if weights.is_some_and(|w| w.len() != n) {
        return None;
    }
    // Constant coordinates (resolution 0 too) tie every row and say nothing.
    let constant = |j: usize| (1..n).all(|i| data[i * d + j] == data[j]);
    let continuous: Vec<usize> = crate::niw::resolution(data, d)
        .iter()
        .enumerate()
        .filter_map(|(j, &q)| (q == 0.0 && !constant(j)).then_some(j))
        .collect();
    if continuous.is_empty() {
        return None;
    }
    // A fixed hasher (not a random state): the same count on every run.
    let hasher =
        std::hash::BuildHasherDefault::<std::collections::hash_map::DefaultHasher>::default();
    let mut seen = std::collections::HashSet::with_capacity(n);
    let (mut rows, mut repeats) = (0usize, 0usize);
    for i in 0..n {
        if weights.is_some_and(|w| w[i] <= 0.0) {
            continue;
        }
        let mut h = hasher.build_hasher();
        for &j in &continuous {
            let v = data[i * d + j];
            // 0.0 and -0.0 are one value.
            h.write_u64(if v == 0.0 { 0 } else { v.to_bits() });
        }
        rows += 1;
        if !seen.insert(h.finish()) {
            repeats += 1;
        }
    }
    (rows > 0 && repeats as f64 >= REPEATED_ROWS_WARN * rows as f64).then(|| {
        format!(
            "{repeats} of the {rows} rows repeat an earlier row exactly{}: each repeat counts as \
             another observation at the same place (as a weight does), so a cluster of repeats has \
             no spread and the fit can cut the data into many small clusters; if the repeats are \
             not separate observations, give each row once",
            if continuous.len() < d {
                " (in the coordinates that are not on a lattice)"
            } else {
                ""
            }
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

    #[test]
    fn repeated_rows_warn_unless_few_or_on_a_lattice() {
        let d = 2;
        // 40 distinct continuous rows, then 10 of them again: 20% repeats.
        let mut data: Vec<f64> = (0..80)
            .map(|k| (k as f64 * 0.731).sin() * 3.0 + 0.1)
            .collect();
        data.extend_from_within(..20);
        let msg = repeated_rows_warning(&data, d, None).expect("20% of the rows repeat");
        assert!(msg.starts_with("10 of the 50 rows repeat"), "{msg}");
        // The repeats given weight 0 are left out; 1 repeat in 41 is under 5%.
        let mut w = vec![1.0; 50];
        w[40..].iter_mut().for_each(|v| *v = 0.0);
        assert_eq!(repeated_rows_warning(&data, d, Some(&w)), None);
        w[40] = 1.0;
        assert_eq!(repeated_rows_warning(&data, d, Some(&w)), None);
        // -0.0 repeats 0.0.
        let zeros = [0.0, 1.5, -0.0, 1.5, 2.0, 0.25, 0.3, 0.77];
        assert!(repeated_rows_warning(&zeros, d, None).is_some());
        // Integer data (every coordinate on a lattice) are dequantised: no warning.
        let ints: Vec<f64> = (0..100).map(|k| (k % 7) as f64).collect();
        assert_eq!(repeated_rows_warning(&ints, d, None), None);
        // A constant coordinate beside a lattice one: no continuous coordinate.
        let flat: Vec<f64> = (0..100)
            .map(|k| if k % 2 == 0 { 4.5 } else { (k % 7) as f64 })
            .collect();
        assert_eq!(repeated_rows_warning(&flat, d, None), None);
        // No rows, no warning; weights of the wrong length are the fit's to report.
        assert_eq!(repeated_rows_warning(&[], d, None), None);
        assert_eq!(repeated_rows_warning(&data, d, Some(&[1.0; 3])), None);
    }
}

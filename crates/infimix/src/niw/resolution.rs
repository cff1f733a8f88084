//! The resolution of data recorded on a lattice, and the quantisation noise the
//! fits add to them.
//!
//! **Why.** A Gaussian has a density, so data with exact ties are not data a
//! Gaussian mixture can have produced: a cluster whose points all share one value
//! in a coordinate (a pixel that is 0 in every image of it, a count that is 3)
//! has zero scatter there, its posterior covariance in that coordinate shrinks
//! like Psi_0 / (nu_0 + W), and its marginal likelihood grows without bound as
//! the prior's scale falls. The posterior then prefers clusters that share such
//! patterns of ties to clusters that are there: scikit-learn's digits (8 x 8
//! images with 17 grey levels) became two clusters, "pixel 1 is 0" and "pixel 1
//! is not", ARI 0.03 against the ten digits.
//!
//! **What.** A value recorded on a lattice of step q stands for the cell
//! [x - q/2, x + q/2) that the measurement could not resolve. The fits model
//! the continuous values, as density models of images do (Theis, van den Oord
//! and Bethge 2016, "A note on the evaluation of generative models", section
//! 3.1: the likelihood of uniformly dequantised data is a lower bound on the
//! likelihood of the discrete data under the model integrated over the cells):
//! every coordinate j of the data that is on a lattice gets independent noise
//! U(-q_j/2, q_j/2) once, before the fit, drawn from the fit's generator, and
//! the data-scaled priors take the variance of the dequantised data,
//! v_j + q_j^2 / 12 (the variance of the noise added to that of the values).
//!
//! A coordinate is on a lattice ([`resolution`]) when its values repeat (fewer
//! distinct values than points) and every gap between consecutive distinct
//! values is an integer multiple of the smallest gap q_j, to rounding. Data with
//! no ties (every sample of a continuous distribution, so every policy search's
//! refit) have q = 0 in every coordinate and are fitted as they are, bit for bit,
//! without a draw from the generator; so are continuous data with duplicated
//! rows (their gaps are no lattice), so that integer weights still give the fit
//! of duplicated points.
//!
//! **Limits.** Ties off a lattice (a continuous coordinate with a mass at 0) are
//! not detected and keep the degenerate directions. Noise drawn once is one
//! sample of the continuous values: a different seed gives a different sample.

use rand::{Rng, RngExt};
use std::borrow::Cow;

/// Relative tolerance on a gap's multiple of the smallest gap: |g/q - round(g/q)|
/// must be at most this (plus the values' rounding, see [`column_resolution`]).
const LATTICE_TOL: f64 = 1e-6;

/// The resolution q_j of every coordinate of the data (flat, n x d, finite): the
/// lattice step of a coordinate whose values repeat and lie on a lattice, 0 for
/// every other coordinate (see the [module docs](self)).
pub fn resolution(data: &[f64], d: usize) -> Vec<f64> {
    let n = data.len().checked_div(d).unwrap_or(0);
    let mut column = Vec::with_capacity(n);
    (0..d)
        .map(|j| {
            column.clear();
            column.extend((0..n).map(|i| data[i * d + j]));
            column_resolution(&mut column)
        })
        .collect()
}

/// The lattice step of one coordinate's values (reordered in place), or 0.
///
/// With u_0 < u_1 < ... the distinct values and q = min(u_{i+1} - u_i), the
/// values are on a lattice when every gap g satisfies |g/q - round(g/q)| <=
/// 1e-6 + 16 eps max|u| / q: values read from decimal text, or standardised in
/// floating point, are on their lattice to a few units in the last place of
/// their magnitude. Where q is itself a few units in the last place (values
/// near 1e15, which an f64 resolves to 1/8) the test passes whatever the gaps:
/// the floating-point grid is then the data's lattice.
fn column_resolution(values: &mut [f64]) -> f64 {
    let n = values.len();
    values.sort_unstable_by(f64::total_cmp);
    let mut distinct = 0;
    for i in 0..n {
        if i == 0 || values[i] != values[distinct - 1] {
            values[distinct] = values[i];
            distinct += 1;
        }
    }
    if distinct < 2 || distinct == n {
        return 0.0;
    }
    let u = &values[..distinct];
    let q = u
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let scale = u[0].abs().max(u[distinct - 1].abs());
    let tol = LATTICE_TOL + 16.0 * f64::EPSILON * scale / q;
    let on_lattice = u.windows(2).all(|w| {
        let k = (w[1] - w[0]) / q;
        (k - k.round()).abs() <= tol
    });
    if on_lattice { q } else { 0.0 }
}

/// The data (flat, rows of d) with U(-q_j/2, q_j/2) added to every coordinate j
/// of resolution q_j > 0, drawn row by row; the data themselves, untouched and
/// with no draw, when no coordinate has a resolution.
pub(crate) fn dequantised<'a, R: Rng + ?Sized>(
    data: Cow<'a, [f64]>,
    q: &[f64],
    rng: &mut R,
) -> Cow<'a, [f64]> {
    if q.iter().all(|&v| v == 0.0) {
        return data;
    }
    let mut x = data.into_owned();
    for row in x.chunks_exact_mut(q.len()) {
        for (v, &qj) in row.iter_mut().zip(q) {
            if qj > 0.0 {
                *v += qj * (rng.random::<f64>() - 0.5);
            }
        }
    }
    Cow::Owned(x)
}

/// The variance of U(-q/2, q/2), q^2 / 12: what dequantising adds to the
/// variance of a coordinate of resolution q.
pub(crate) fn noise_variance(q: f64) -> f64 {
    q * q / 12.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

    #[test]
    fn lattices_are_found_and_continuous_data_are_not() {
        // Column 0: grey levels 0..16 with ties; column 1: continuous, no ties;
        // column 2: decimals to 0.1 (iris) with ties; column 3: constant;
        // column 4: continuous values with duplicates (no lattice).
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n = 200;
        let mut data = Vec::new();
        for i in 0..n {
            let cont: f64 = rng.random::<f64>() * 3.0;
            data.extend_from_slice(&[
                (i % 17) as f64,
                cont,
                (i % 23) as f64 * 0.1 + 4.3,
                7.0,
                [0.137, 1.952, 2.0101][i % 3] + if i % 5 == 0 { 0.3371 } else { 0.0 },
            ]);
        }
        let q = resolution(&data, 5);
        assert_eq!(q[0], 1.0);
        assert_eq!(q[1], 0.0);
        assert!((q[2] - 0.1).abs() < 1e-12, "{}", q[2]);
        assert_eq!(q[3], 0.0);
        assert_eq!(q[4], 0.0);
        // Standardised grey levels keep their (scaled) lattice.
        let std: Vec<f64> = (0..n).map(|i| ((i % 17) as f64 - 8.1) / 4.7).collect();
        let q = resolution(&std, 1);
        assert!((q[0] - 1.0 / 4.7).abs() < 1e-12, "{}", q[0]);
        // No points, or one point: nothing to resolve.
        assert!(resolution(&[], 3).iter().all(|&v| v == 0.0));
        assert_eq!(resolution(&[1.0, 2.0], 2), vec![0.0, 0.0]);
    }

    #[test]
    fn dequantising_stays_in_the_cell_and_leaves_continuous_data_alone() {
        let data: Vec<f64> = (0..400).map(|i| (i % 4) as f64).collect();
        let q = [1.0, 0.0];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let x = dequantised(Cow::Borrowed(&data), &q, &mut rng);
        let mut var = 0.0;
        for (i, (&a, &b)) in x.iter().zip(&data).enumerate() {
            if i % 2 == 0 {
                assert!((a - b).abs() <= 0.5 && a != b);
                var += (a - b) * (a - b) / 200.0;
            } else {
                assert_eq!(a, b);
            }
        }
        // The noise's variance, 1/12, to sampling error (sd about 0.006).
        assert!((var - noise_variance(1.0)).abs() < 0.02, "{var}");
        // No resolution: the same slice, and the generator untouched.
        let mut a = ChaCha8Rng::seed_from_u64(3);
        let b = ChaCha8Rng::seed_from_u64(3);
        let y = dequantised(Cow::Borrowed(&data), &[0.0, 0.0], &mut a);
        assert!(matches!(y, Cow::Borrowed(_)));
        assert_eq!(a, b);
    }
}

//! Small dense linear algebra on flat slices: Cholesky factorisation with
//! rank-one updates and downdates, triangular solves and log-determinants.
//!
//! The Gibbs sampler evaluates a posterior predictive density for every point
//! and every cluster in every sweep, and moves points between clusters with
//! rank-one changes of their scatter matrices. nalgebra's `Cholesky` would do
//! the maths, but its solves allocate a new vector per call and its
//! `rank_one_update` does not report a loss of positive definiteness on a
//! downdate; in a loop of 1e5 calls per sweep both matter. These kernels work in
//! place on a row-major `d x d` buffer whose lower triangle holds `L`, with no
//! allocation, and a downdate tells its caller when it must refactorise.

use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// `fn NAME(ARGS) -> RET = INNER`: a function that calls INNER (an
/// `#[inline(always)]` loop) compiled for AVX's four-wide registers where the
/// processor has AVX (chosen at run time), and as compiled elsewhere. AVX without
/// FMA contracts nothing, so both run the same operations in the same order: the
/// same bits on every machine. Doc comments given before `fn` document it.
macro_rules! avx_dispatch {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $inner:ident) => {
        $(#[$meta])*
        #[inline]
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx") {
                #[target_feature(enable = "avx")]
                unsafe fn avx($($arg: $ty),*) $(-> $ret)? {
                    $inner($($arg),*)
                }
                // SAFETY: the processor supports AVX, checked just above.
                return unsafe { avx($($arg),*) };
            }
            $inner($($arg),*)
        }
    };
}

/// A lower-triangular Cholesky factor `L` with `A = L L^T`, stored row-major in
/// a flat `d * d` buffer (the strict upper triangle is kept at zero).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Cholesky {
    d: usize,
    l: Vec<f64>,
}

impl Cholesky {
    /// Factorises the symmetric positive-definite matrix `a` (row-major, `d * d`;
    /// only the lower triangle is read).
    pub fn new(a: &[f64], d: usize) -> Result<Self> {
        if a.len() != d * d {
            return Err(Error::input(format!(
                "matrix has {} entries, expected {d} x {d} = {}",
                a.len(),
                d * d
            )));
        }
        let mut l = a.to_vec();
        cholesky_in_place(&mut l, d)?;
        Ok(Cholesky { d, l })
    }

    /// Factorises a nalgebra matrix.
    pub fn from_matrix(a: &DMatrix<f64>) -> Result<Self> {
        let d = a.nrows();
        if a.ncols() != d {
            return Err(Error::input(format!(
                "matrix is {} x {}, expected a square matrix",
                a.nrows(),
                a.ncols()
            )));
        }
        // nalgebra is column-major; the lower triangle of the row-major copy is
        // the upper triangle of the column-major one, so use the transpose.
        let t = a.transpose();
        Self::new(t.as_slice(), d)
    }

    /// Wraps an existing lower-triangular factor `L` (row-major, `d * d`): checks
    /// that it is lower triangular with a positive, finite diagonal.
    pub fn from_factor(l: Vec<f64>, d: usize) -> Result<Self> {
        if l.len() != d * d {
            return Err(Error::input(format!(
                "factor has {} entries, expected {d} x {d}",
                l.len()
            )));
        }
        for i in 0..d {
            let lii = l[i * d + i];
            if !(lii > 0.0 && lii.is_finite()) {
                return Err(Error::numerical(format!(
                    "factor diagonal entry {i} is {lii:e}, not positive"
                )));
            }
            if l[i * d + i + 1..(i + 1) * d].iter().any(|v| *v != 0.0) {
                return Err(Error::input(format!(
                    "factor row {i} has entries above the diagonal"
                )));
            }
            if l[i * d..i * d + i].iter().any(|v| !v.is_finite()) {
                return Err(Error::numerical(format!(
                    "factor row {i} has non-finite entries"
                )));
            }
        }
        Ok(Cholesky { d, l })
    }

    /// The identity factor of dimension `d`.
    pub fn identity(d: usize) -> Self {
        let mut l = vec![0.0; d * d];
        for i in 0..d {
            l[i * d + i] = 1.0;
        }
        Cholesky { d, l }
    }

    /// The dimension `d`.
    pub fn dim(&self) -> usize {
        self.d
    }

    /// The factor's buffer (row-major, lower triangle).
    pub fn as_slice(&self) -> &[f64] {
        &self.l
    }

    /// ln |A| = 2 sum_i ln L_ii.
    pub fn log_det(&self) -> f64 {
        log_det_from_factor(&self.l, self.d)
    }

    /// Replaces `A` by `A + sigma x x^T` (a downdate when `sigma < 0`).
    ///
    /// `work` must have length `d`; `x` is read only. Returns `false`, with the
    /// factor left in an unspecified state, when a downdate loses positive
    /// definiteness: the caller must then refactorise from the matrix itself.
    pub fn rank_one_update(&mut self, x: &[f64], sigma: f64, work: &mut [f64]) -> bool {
        work.copy_from_slice(x);
        rank_one_update_in_place(&mut self.l, self.d, work, sigma)
    }

    /// ||L^{-1} x||^2 = x^T A^{-1} x, with `work` of length `d` as scratch.
    pub fn inv_quad_form(&self, x: &[f64], work: &mut [f64]) -> f64 {
        forward_solve_sq_norm(&self.l, self.d, x, work)
    }

    /// [`inv_quad_form`](Self::inv_quad_form) of the vector in `x`, which it
    /// overwrites with L^{-1} x (no scratch needed).
    pub fn inv_quad_form_in_place(&self, x: &mut [f64]) -> f64 {
        forward_solve_sq_norm_in_place(&self.l, self.d, x)
    }

    /// y = L z (maps a standard normal draw to one with covariance A).
    pub fn mul_lower(&self, z: &[f64], y: &mut [f64]) {
        let d = self.d;
        for i in 0..d {
            let row = &self.l[i * d..i * d + i + 1];
            y[i] = row.iter().zip(z).map(|(a, b)| a * b).sum();
        }
    }

    /// `z <- L z` in place (rows from the bottom up, so that every `z_j` a row
    /// reads is still the input).
    pub fn mul_lower_in_place(&self, z: &mut [f64]) {
        let d = self.d;
        for i in (0..d).rev() {
            let row = &self.l[i * d..i * d + i + 1];
            z[i] = row.iter().zip(z.iter()).map(|(a, b)| a * b).sum();
        }
    }

    /// The factor `L` as a nalgebra matrix.
    pub fn l_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.d, self.d, &self.l)
    }

    /// The reconstructed `A = L L^T`.
    pub fn reconstruct(&self) -> DMatrix<f64> {
        let l = self.l_matrix();
        &l * l.transpose()
    }
}

/// Factorises the row-major symmetric matrix in `a` in place; on success its
/// lower triangle holds `L` and its strict upper triangle is zeroed.
pub fn cholesky_in_place(a: &mut [f64], d: usize) -> Result<()> {
    for j in 0..d {
        let mut s = a[j * d + j];
        for k in 0..j {
            s -= a[j * d + k] * a[j * d + k];
        }
        if !(s > 0.0) || !s.is_finite() {
            return Err(Error::numerical(format!(
                "matrix is not positive definite (pivot {j} is {s:e})"
            )));
        }
        let ljj = s.sqrt();
        a[j * d + j] = ljj;
        for i in j + 1..d {
            let mut s = a[i * d + j];
            for k in 0..j {
                s -= a[i * d + k] * a[j * d + k];
            }
            a[i * d + j] = s / ljj;
        }
        for k in j + 1..d {
            a[j * d + k] = 0.0;
        }
    }
    Ok(())
}

/// Rank-one update (`sigma > 0`) or downdate (`sigma < 0`) of the factor `l`
/// so that `L' L'^T = L L^T + sigma x x^T`, by the classic sequence of Givens
/// (update) or hyperbolic (downdate) rotations. `x` is overwritten.
/// Returns `false` if a downdate would make the matrix indefinite.
pub fn rank_one_update_in_place(l: &mut [f64], d: usize, x: &mut [f64], sigma: f64) -> bool {
    if sigma == 0.0 {
        return true;
    }
    let sign = sigma.signum();
    let scale = sigma.abs().sqrt();
    for v in x.iter_mut() {
        *v *= scale;
    }
    for k in 0..d {
        let lkk = l[k * d + k];
        let r2 = lkk * lkk + sign * x[k] * x[k];
        if !(r2 > 0.0) || !r2.is_finite() {
            return false;
        }
        let r = r2.sqrt();
        let c = r / lkk;
        let s = x[k] / lkk;
        l[k * d + k] = r;
        for i in k + 1..d {
            let lik = (l[i * d + k] + sign * s * x[i]) / c;
            l[i * d + k] = lik;
            x[i] = c * x[i] - s * lik;
        }
    }
    true
}

/// Solves `L y = x` by forward substitution into `y` and returns `||y||^2`.
#[inline]
pub fn forward_solve_sq_norm(l: &[f64], d: usize, x: &[f64], y: &mut [f64]) -> f64 {
    y[..d].copy_from_slice(&x[..d]);
    forward_solve_sq_norm_in_place(l, d, y)
}

/// [`forward_solve_sq_norm`] with x given in `y`, which the solution overwrites:
/// row i reads x_i and the solved y_0..y_{i-1} before it writes y_i, so no
/// second buffer is needed.
#[inline]
pub fn forward_solve_sq_norm_in_place(l: &[f64], d: usize, y: &mut [f64]) -> f64 {
    forward_solve_rows(l, d, y, |x_i, row, solved| {
        let mut s = x_i;
        for (a, b) in row.iter().zip(solved) {
            s -= a * b;
        }
        s
    })
}

/// The forward substitution of [`forward_solve_sq_norm_in_place`] and
/// [`forward_solve_sq_norm_lanes`]: row by row, y_i = reduce(x_i, L_i,0..i,
/// y_0..i) / L_ii, where `reduce` gives x_i - sum_{k<i} L_ik y_k in an order of
/// its own (the order is the only difference between the two); returns ||y||^2,
/// summed in the order i = 0, 1, ....
#[inline(always)]
fn forward_solve_rows(
    l: &[f64],
    d: usize,
    y: &mut [f64],
    reduce: impl Fn(f64, &[f64], &[f64]) -> f64,
) -> f64 {
    let mut sq = 0.0;
    for i in 0..d {
        let (solved, rest) = y.split_at_mut(i);
        let yi = reduce(rest[0], &l[i * d..i * d + i], solved) / l[i * d + i];
        rest[0] = yi;
        sq += yi * yi;
    }
    sq
}

/// Where column j of a d x d lower-triangular matrix packed by columns starts:
/// column j holds rows j..d, so it starts after sum_{c < j} (d - c) entries.
#[inline]
pub fn packed_column_start(j: usize, d: usize) -> usize {
    j * (2 * d + 1 - j) / 2
}

/// The inverse M = L^{-1} of the lower-triangular factor `l` (row-major d x d, as
/// in [`Cholesky`]), written packed by columns into `out` (length d (d + 1) / 2;
/// column j holds rows j..d, see [`packed_column_start`]). By L M = I, row by
/// row: M_ii = 1 / L_ii and, for j < i,
///
/// ```text
/// M_ij = -(sum_{k=j..i-1} L_ik M_kj) / L_ii,
/// ```
///
/// each sum accumulated from 0 in the order k = j, j + 1, ..., i - 1.
///
/// Row i of M is built as the combination sum_k L_ik (row k of M) of the rows
/// before it: for each k the sums of every j <= k gain L_ik M_kj at once, a loop
/// over a contiguous row with no dependence between its additions, so it
/// vectorises; each sum still receives its terms in the order of k, so the bits
/// are those of the entry-by-entry dot products. (Entry by entry, a chain of
/// dependent additions, the inversion after every move of a point was 67% of a
/// Gibbs fit's time at d = 128.) The rows are built in a scratch buffer kept
/// per thread (no allocation once it has grown to d (d + 1) / 2) and copied to
/// the column packing that [`lower_packed_sq_norm`] reads. With AVX the loop is
/// compiled for AVX and chosen at run time, as in [`lower_packed_sq_norm`].
///
/// Below d = 16 the entries are computed one by one, column by column, straight
/// into `out` (the same sums in the same order, so the same bits): there the
/// chains are short, and the scratch buffer's bookkeeping would cost more than
/// it saves in the inversion after every move of a point.
pub fn invert_lower_packed(l: &[f64], d: usize, out: &mut [f64]) {
    if d < 16 {
        return invert_columns(l, d, out);
    }
    thread_local! {
        static ROWS: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
    }
    ROWS.with_borrow_mut(|rows| {
        rows.clear();
        rows.resize(d * (d + 1) / 2, 0.0);
        invert_rows(l, d, rows);
        scatter_rows_to_columns(rows, d, out);
    });
}

avx_dispatch! {
    /// [`invert_rows_in`], compiled for AVX where the processor has it.
    fn invert_rows(l: &[f64], d: usize, rows: &mut [f64]) = invert_rows_in
}

/// The rows of L^{-1} (see [`invert_lower_packed`]) into `rows`, packed by rows
/// (row i, columns 0..=i, starts at i (i + 1) / 2).
#[inline(always)]
fn invert_rows_in(l: &[f64], d: usize, rows: &mut [f64]) {
    for i in 0..d {
        let (done, rest) = rows.split_at_mut(i * (i + 1) / 2);
        let sums = &mut rest[..=i];
        sums.fill(0.0);
        let mut start = 0;
        for k in 0..i {
            let l_ik = l[i * d + k];
            for (s, &m_kj) in sums[..=k].iter_mut().zip(&done[start..=start + k]) {
                *s += l_ik * m_kj;
            }
            start += k + 1;
        }
        let l_ii = l[i * d + i];
        for s in &mut sums[..i] {
            *s = -*s / l_ii;
        }
        sums[i] = 1.0 / l_ii;
    }
}

/// [`invert_lower_packed`] entry by entry: column j of M by forward
/// substitution, M_jj = 1 / L_jj, M_ij = -(sum_{k=j..i-1} L_ik M_kj) / L_ii.
fn invert_columns(l: &[f64], d: usize, out: &mut [f64]) {
    for j in 0..d {
        let start = packed_column_start(j, d);
        let col = &mut out[start..start + d - j];
        col[0] = 1.0 / l[j * d + j];
        for i in j + 1..d {
            let mut s = 0.0;
            for k in j..i {
                s += l[i * d + k] * col[k - j];
            }
            col[i - j] = -s / l[i * d + i];
        }
    }
}

/// Copies a lower-triangular matrix packed by rows into the packing by columns.
fn scatter_rows_to_columns(rows: &[f64], d: usize, out: &mut [f64]) {
    let mut start = 0;
    for i in 0..d {
        for (j, &m_ij) in rows[start..=start + i].iter().enumerate() {
            out[packed_column_start(j, d) + i - j] = m_ij;
        }
        start += i + 1;
    }
}

avx_dispatch! {
    /// ||M r||^2 for M lower triangular, packed by columns as
    /// [`invert_lower_packed`] writes it; `y` is scratch of length d = r.len().
    ///
    /// y = M r is accumulated column by column, y_i += M_ij r_j for j = 0, 1, ...:
    /// each y_i is the sum sum_{j <= i} M_ij r_j in the order of j, the bits of a
    /// row-by-row dot product, but the inner loop runs down a contiguous column with
    /// no dependence between its additions, so it vectorises (digits, d = 64: row
    /// by row, the Gibbs sampler spent 58% of its time in this product). Then
    /// ||y||^2 in the order i = 0, 1, ....
    ///
    /// On x86-64 processors with AVX the same loop is compiled for AVX's four-wide
    /// registers and chosen at run time: the same operations in the same order
    /// (AVX without FMA contracts nothing), so the same bits on every machine.
    pub fn lower_packed_sq_norm(m: &[f64], r: &[f64], y: &mut [f64]) -> f64 = lower_packed_sq_norm_in
}

/// The loop of [`lower_packed_sq_norm`], inlined into each compiled variant.
#[inline(always)]
fn lower_packed_sq_norm_in(m: &[f64], r: &[f64], y: &mut [f64]) -> f64 {
    let d = r.len();
    let y = &mut y[..d];
    y.fill(0.0);
    let mut start = 0;
    for (j, &rj) in r.iter().enumerate() {
        let col = &m[start..start + d - j];
        for (yi, &mij) in y[j..].iter_mut().zip(col) {
            *yi += mij * rj;
        }
        start += d - j;
    }
    y.iter().fold(0.0, |q, v| q + v * v)
}

avx_dispatch! {
    /// [`forward_solve_sq_norm`] (solves L y = x into `y`, returns ||y||^2) with
    /// each row's sum taken in four interleaved partial sums (k mod 4), added
    /// pairwise, so that it vectorises: the same solve, with other bits in the
    /// last places. For the callers whose bits are not fixed by earlier results:
    /// the cluster caches in high dimension, which solve instead of refreshing
    /// their inverse after each change (see `niw::cache`). With AVX the loop is
    /// compiled for AVX and chosen at run time.
    pub fn forward_solve_sq_norm_lanes(l: &[f64], d: usize, x: &[f64], y: &mut [f64]) -> f64 = forward_solve_sq_norm_lanes_in
}

/// The loop of [`forward_solve_sq_norm_lanes`], inlined into each compiled variant.
#[inline(always)]
fn forward_solve_sq_norm_lanes_in(l: &[f64], d: usize, x: &[f64], y: &mut [f64]) -> f64 {
    y[..d].copy_from_slice(&x[..d]);
    forward_solve_rows(l, d, y, |x_i, row, solved| {
        let mut s = [0.0f64; 4];
        let head = row.chunks_exact(4);
        let rem = head.remainder();
        for (lc, yc) in head.zip(solved.chunks_exact(4)) {
            for lane in 0..4 {
                s[lane] += lc[lane] * yc[lane];
            }
        }
        let mut t = 0.0;
        for (a, b) in rem.iter().zip(&solved[solved.len() - rem.len()..]) {
            t += a * b;
        }
        x_i - ((s[0] + s[1]) + (s[2] + s[3]) + t)
    })
}

/// 2 sum_i ln L_ii for a factor stored as in [`Cholesky`].
pub fn log_det_from_factor(l: &[f64], d: usize) -> f64 {
    (0..d).map(|i| l[i * d + i].ln()).sum::<f64>() * 2.0
}

/// The Euclidean distance ||a - b||.
pub fn euclidean(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// ln |A| of a symmetric positive-definite nalgebra matrix.
pub fn log_det_spd(a: &DMatrix<f64>) -> Result<f64> {
    Ok(Cholesky::from_matrix(a)?.log_det())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn spd(d: usize, seed: u64) -> DMatrix<f64> {
        // A deterministic well-conditioned SPD matrix: B B^T + d I.
        let mut s = seed;
        let b = DMatrix::from_fn(d, d, |_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        });
        &b * b.transpose() + DMatrix::identity(d, d) * d as f64
    }

    #[test]
    fn mul_lower_in_place_matches_mul_lower() {
        let c = Cholesky::from_matrix(&DMatrix::from_row_slice(
            3,
            3,
            &[4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 2.0],
        ))
        .unwrap();
        let z = [0.3, -1.2, 2.0];
        let mut y = [0.0; 3];
        c.mul_lower(&z, &mut y);
        let mut w = z;
        c.mul_lower_in_place(&mut w);
        for (a, b) in w.iter().zip(&y) {
            assert_relative_eq!(a, b, epsilon = 1e-14);
        }
    }

    #[test]
    fn factor_reconstructs_and_matches_nalgebra_log_det() {
        for d in [1, 2, 3, 7] {
            let a = spd(d, d as u64);
            let c = Cholesky::from_matrix(&a).unwrap();
            assert_relative_eq!(c.reconstruct(), a, epsilon = 1e-10);
            let ld = a.clone().cholesky().unwrap().determinant().ln();
            assert_relative_eq!(c.log_det(), ld, epsilon = 1e-10);
        }
    }

    #[test]
    fn packed_inverse_factor_times_factor_is_identity() {
        for d in [1, 2, 3, 6] {
            let c = Cholesky::from_matrix(&spd(d, 11 + d as u64)).unwrap();
            let mut m = vec![0.0; d * (d + 1) / 2];
            invert_lower_packed(c.as_slice(), d, &mut m);
            let minv = DMatrix::from_fn(d, d, |i, j| {
                if j <= i {
                    m[packed_column_start(j, d) + i - j]
                } else {
                    0.0
                }
            });
            assert_relative_eq!(
                &minv * c.l_matrix(),
                DMatrix::identity(d, d),
                epsilon = 1e-12
            );
        }
    }

    #[test]
    fn solved_sq_norm_equals_the_product_with_the_inverse() {
        for d in [1, 2, 3, 4, 5, 7, 8, 9, 33, 64] {
            let c = Cholesky::from_matrix(&spd(d, 21 + d as u64)).unwrap();
            let mut m = vec![0.0; d * (d + 1) / 2];
            invert_lower_packed(c.as_slice(), d, &mut m);
            let r: Vec<f64> = (0..d).map(|i| ((i * 7 % 5) as f64 - 2.0) * 0.9).collect();
            let (mut y, mut z) = (vec![0.0; d], vec![0.0; d]);
            let by_inverse = lower_packed_sq_norm(&m, &r, &mut y);
            let by_solve = forward_solve_sq_norm_lanes(c.as_slice(), d, &r, &mut z);
            assert_relative_eq!(by_solve, by_inverse, max_relative = 1e-12);
            // z is L^{-1} r: L z = r.
            let lz = c.l_matrix() * DMatrix::from_column_slice(d, 1, &z);
            for i in 0..d {
                assert_relative_eq!(lz[i], r[i], epsilon = 1e-12);
            }
        }
    }

    /// The row-by-row inversion (from d = 16) has the bits of the entry-by-entry
    /// one, column by column (below 16, and what `invert_lower_packed` computed
    /// before it was vectorised).
    #[test]
    fn packed_inverse_has_the_bits_of_the_entrywise_dot_products() {
        for d in [1, 2, 3, 5, 8, 15, 16, 17, 40] {
            let c = Cholesky::from_matrix(&spd(d, 5 + d as u64)).unwrap();
            let l = c.as_slice();
            let mut reference = vec![0.0; d * (d + 1) / 2];
            invert_columns(l, d, &mut reference);
            let mut rows = vec![0.0; d * (d + 1) / 2];
            invert_rows(l, d, &mut rows);
            let mut by_rows = vec![f64::NAN; d * (d + 1) / 2];
            scatter_rows_to_columns(&rows, d, &mut by_rows);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&by_rows), bits(&reference), "d = {d}");
            let mut m = vec![f64::NAN; d * (d + 1) / 2];
            invert_lower_packed(l, d, &mut m);
            assert_eq!(bits(&m), bits(&reference), "d = {d}");
        }
    }

    #[test]
    fn rank_one_update_equals_fresh_factorisation() {
        let d = 5;
        let a = spd(d, 3);
        let x: Vec<f64> = (0..d).map(|i| (i as f64 - 2.0) * 0.7).collect();
        let xv = DMatrix::from_column_slice(d, 1, &x);
        let mut work = vec![0.0; d];
        for sigma in [2.5, -0.3] {
            let mut c = Cholesky::from_matrix(&a).unwrap();
            assert!(c.rank_one_update(&x, sigma, &mut work));
            let target = &a + &xv * xv.transpose() * sigma;
            let fresh = Cholesky::from_matrix(&target).unwrap();
            assert_relative_eq!(c.l_matrix(), fresh.l_matrix(), epsilon = 1e-10);
        }
    }

    #[test]
    fn update_then_downdate_is_identity() {
        let d = 4;
        let a = spd(d, 9);
        let x = [1.0, -2.0, 0.5, 3.0];
        let mut work = vec![0.0; d];
        let mut c = Cholesky::from_matrix(&a).unwrap();
        assert!(c.rank_one_update(&x, 1.3, &mut work));
        assert!(c.rank_one_update(&x, -1.3, &mut work));
        assert_relative_eq!(c.reconstruct(), a, epsilon = 1e-10);
    }

    #[test]
    fn downdate_past_definiteness_is_reported() {
        let mut c = Cholesky::identity(2);
        let mut work = vec![0.0; 2];
        assert!(!c.rank_one_update(&[1.0, 0.0], -1.0, &mut work));
    }

    #[test]
    fn inv_quad_form_matches_inverse() {
        let d = 3;
        let a = spd(d, 5);
        let x = [0.3, -1.0, 2.0];
        let c = Cholesky::from_matrix(&a).unwrap();
        let mut work = vec![0.0; d];
        let xv = DMatrix::from_column_slice(d, 1, &x);
        let expect = (xv.transpose() * a.try_inverse().unwrap() * &xv)[(0, 0)];
        assert_relative_eq!(c.inv_quad_form(&x, &mut work), expect, epsilon = 1e-12);
    }

    #[test]
    fn non_pd_matrix_is_an_error() {
        assert!(Cholesky::new(&[1.0, 2.0, 2.0, 1.0], 2).is_err());
        assert!(Cholesky::new(&[f64::NAN], 1).is_err());
        assert!(Cholesky::new(&[1.0, 0.0], 2).is_err());
    }
}

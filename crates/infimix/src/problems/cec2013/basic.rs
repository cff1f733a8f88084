//! The basic functions F1 to F8 of the CEC 2013 niching benchmark, maximised,
//! and their global optima in closed form.
//!
//! Li, Engelbrecht and Epitropakis (2013), "Benchmark Functions for CEC'2013
//! Special Session and Competition on Niching Methods for Multimodal Function
//! Optimization", section 2, in the form of the report's reference code where
//! it differs from the PDF (F5). All functions take a point inside the
//! problem's box; [`super::Cec2013`] clamps points onto the box first.
//!
//! | F | name | optima |
//! |---|---|---|
//! | F1 | five-uneven-peak trap | x = 0 and x = 30 |
//! | F2 | equal maxima | x = 0.1, 0.3, 0.5, 0.7, 0.9 |
//! | F3 | uneven decreasing maxima | x = 0.0796997796... (one) |
//! | F4 | Himmelblau, `200 - f` | the four zeros of Himmelblau's f |
//! | F5 | six-hump camel back | two |
//! | F6 | Shubert | `D 3^D` in `[-10, 10]^D` |
//! | F7 | Vincent | `6^D` in `[0.25, 10]^D` |
//! | F8 | modified Rastrigin | `prod_i k_i` |

use std::f64::consts::PI;

use crate::problems::camel::{SIX_HUMP_CAMEL_OPTIMA, six_hump_camel};
use crate::problems::himmelblau::{HIMMELBLAU_MINIMA, himmelblau};
use crate::problems::points;

/// F1, the five-uneven-peak trap on `[0, 30]` (report eq. (1)): piecewise
/// linear, `80 (2.5 - x)` on `[0, 2.5)`, `64 (x - 2.5)` on `[2.5, 5)`,
/// `64 (7.5 - x)` on `[5, 7.5)`, `28 (x - 7.5)` on `[7.5, 12.5)`,
/// `28 (17.5 - x)` on `[12.5, 17.5)`, `32 (x - 17.5)` on `[17.5, 22.5)`,
/// `32 (27.5 - x)` on `[22.5, 27.5)`, `80 (x - 27.5)` on `[27.5, 30]`.
///
/// Global maxima 200 at 0 and 30. Outside `[0, 30]` (and for NaN) it returns
/// -1, below every value inside the box.
pub fn five_uneven_peak_trap(x: f64) -> f64 {
    if (0.0..2.5).contains(&x) {
        80.0 * (2.5 - x)
    } else if (2.5..5.0).contains(&x) {
        64.0 * (x - 2.5)
    } else if (5.0..7.5).contains(&x) {
        64.0 * (7.5 - x)
    } else if (7.5..12.5).contains(&x) {
        28.0 * (x - 7.5)
    } else if (12.5..17.5).contains(&x) {
        28.0 * (17.5 - x)
    } else if (17.5..22.5).contains(&x) {
        32.0 * (x - 17.5)
    } else if (22.5..27.5).contains(&x) {
        32.0 * (27.5 - x)
    } else if (27.5..=30.0).contains(&x) {
        80.0 * (x - 27.5)
    } else {
        -1.0
    }
}

/// F2, equal maxima (report eq. (2)): `sin^6(5 pi x)` on `[0, 1]`, five global
/// maxima 1 at `x = 0.1, 0.3, 0.5, 0.7, 0.9`.
pub fn equal_maxima(x: f64) -> f64 {
    (5.0 * PI * x).sin().powi(6)
}

/// F3, uneven decreasing maxima (report eq. (3)):
/// `exp(-2 ln 2 ((x - 0.08) / 0.854)^2) sin^6(5 pi (x^0.75 - 0.05))` on
/// `[0, 1]`; one global maximum near 0.0797 (value 1 - 1.7e-7, scored as 1).
/// NaN for `x < 0`.
pub fn uneven_decreasing_maxima(x: f64) -> f64 {
    let t = (x - 0.08) / 0.854;
    (-2.0 * std::f64::consts::LN_2 * t * t).exp() * (5.0 * PI * (x.powf(0.75) - 0.05)).sin().powi(6)
}

/// F4, Himmelblau (report eq. (4)): `200 - (x1^2 + x2 - 11)^2 - (x1 + x2^2 - 7)^2`,
/// four global maxima 200.
pub fn himmelblau_200(x1: f64, x2: f64) -> f64 {
    200.0 - himmelblau(x1, x2)
}

/// F5, six-hump camel back (report eq. (5) in the reference code's form, see
/// [`crate::problems::camel`]).
pub fn camel_back(x1: f64, x2: f64) -> f64 {
    six_hump_camel(x1, x2)
}

/// The 1-D Shubert factor `h(x) = sum_{j=1..5} j cos((j + 1) x + j)`.
fn shubert_factor(x: f64) -> f64 {
    let mut s = 0.0;
    for j in 1..=5 {
        let jf = f64::from(j);
        s += jf * ((jf + 1.0) * x + jf).cos();
    }
    s
}

/// F6, Shubert (report eq. (6)): `-prod_{i=1..D} sum_{j=1..5} j cos((j+1) x_i + j)`
/// on `[-10, 10]^D`; `D 3^D` global maxima (18 in 2-D, 81 in 3-D).
pub fn shubert(x: &[f64]) -> f64 {
    let mut prod = 1.0;
    for &xi in x {
        prod *= shubert_factor(xi);
    }
    -prod
}

/// F7, Vincent (report eq. (7)): `(1/D) sum_i sin(10 ln x_i)` on `[0.25, 10]^D`,
/// `6^D` global maxima 1. NaN for `x_i <= 0`.
pub fn vincent(x: &[f64]) -> f64 {
    let mut s = 0.0;
    for &xi in x {
        s += (10.0 * xi.ln()).sin();
    }
    s / x.len() as f64
}

/// The frequencies `k = (3, 4)` of the 2-D modified Rastrigin function (problem 10).
pub const MODIFIED_RASTRIGIN_K_2D: [f64; 2] = [3.0, 4.0];

/// F8, modified Rastrigin (report eq. (8)): `-sum_i (10 + 9 cos(2 pi k_i x_i))`
/// on `[0, 1]^D`, `prod_i k_i` global maxima `-D`. `k` must have the length of `x`
/// (extra entries of either are ignored).
pub fn modified_rastrigin(x: &[f64], k: &[f64]) -> f64 {
    let mut s = 0.0;
    for (&xi, &ki) in x.iter().zip(k) {
        s += 10.0 + 9.0 * (2.0 * PI * ki * xi).cos();
    }
    -s
}

/// The global maximisers of F1: 0 and 30.
pub fn five_uneven_peak_trap_optima() -> Vec<Vec<f64>> {
    vec![vec![0.0], vec![30.0]]
}

/// The global maximisers of F2: `x = (2m + 1) / 10`, m = 0..4.
pub fn equal_maxima_optima() -> Vec<Vec<f64>> {
    (0..5).map(|m| vec![f64::from(2 * m + 1) / 10.0]).collect()
}

/// The global maximiser of F3, found by bisection on its derivative in 40-digit
/// arithmetic and rounded to `f64` (the data file `F3_opt.dat` agrees to 3e-16).
pub const UNEVEN_DECREASING_MAXIMA_OPTIMUM: f64 = 0.079_699_779_611_795_82;

/// The global maximiser of F3 (see [`UNEVEN_DECREASING_MAXIMA_OPTIMUM`]).
pub fn uneven_decreasing_maxima_optima() -> Vec<Vec<f64>> {
    vec![vec![UNEVEN_DECREASING_MAXIMA_OPTIMUM]]
}

/// The global maximisers of F4: the zeros of Himmelblau's function.
pub fn himmelblau_optima() -> Vec<Vec<f64>> {
    points(&HIMMELBLAU_MINIMA)
}

/// The global maximisers of F5.
pub fn camel_back_optima() -> Vec<Vec<f64>> {
    points(&SIX_HUMP_CAMEL_OPTIMA)
}

/// The three maximisers of the Shubert factor `h` in `[-10, 10]`
/// (`h = 14.508007927195033`), from Newton's method on `h'` in 50-digit
/// arithmetic; they differ by `2 pi`.
pub const SHUBERT_FACTOR_MAXIMISERS: [f64; 3] = [
    -7.083_506_407_651_559_5,
    -0.800_321_100_471_973_1,
    5.482_864_206_707_613,
];

/// The three minimisers of the Shubert factor `h` in `[-10, 10]`
/// (`h = -12.870885497725685`), computed as [`SHUBERT_FACTOR_MAXIMISERS`].
pub const SHUBERT_FACTOR_MINIMISERS: [f64; 3] = [
    -7.708_313_735_499_347,
    -1.425_128_428_319_761,
    4.858_056_878_859_825,
];

/// The global maximisers of F6 in `D` dimensions: `-prod_i h(x_i)` is largest
/// when exactly one factor is at a minimum of `h` (|min h| = 12.87 < max h =
/// 14.51) and the others at maxima: `D 3^D` points. Ordered by the position of
/// the minimised coordinate, then lexicographically.
pub fn shubert_optima(d: usize) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    if d == 0 {
        return out;
    }
    let total = 3usize.pow(d as u32);
    for pos in 0..d {
        for code in 0..total {
            let mut c = code;
            let mut x = vec![0.0; d];
            for i in (0..d).rev() {
                let idx = c % 3;
                c /= 3;
                x[i] = if i == pos {
                    SHUBERT_FACTOR_MINIMISERS[idx]
                } else {
                    SHUBERT_FACTOR_MAXIMISERS[idx]
                };
            }
            out.push(x);
        }
    }
    out
}

/// The six maximisers of `sin(10 ln x)` in `[0.25, 10]`:
/// `exp((pi/2 + 2 pi m) / 10)`, m = -2..3.
pub fn vincent_maximisers_1d() -> [f64; 6] {
    let mut out = [0.0; 6];
    for (i, m) in (-2..=3).enumerate() {
        out[i] = ((PI / 2.0 + 2.0 * PI * f64::from(m)) / 10.0).exp();
    }
    out
}

/// Every point of the grid `values[0] x values[1] x ...`, last coordinate fastest.
fn grid(values: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = vec![Vec::new()];
    for vals in values {
        let mut next = Vec::with_capacity(out.len() * vals.len());
        for prefix in &out {
            for &v in vals {
                let mut p = prefix.clone();
                p.push(v);
                next.push(p);
            }
        }
        out = next;
    }
    out
}

/// The `6^D` global maximisers of F7 in `D` dimensions (a grid of
/// [`vincent_maximisers_1d`]).
pub fn vincent_optima(d: usize) -> Vec<Vec<f64>> {
    if d == 0 {
        return Vec::new();
    }
    let one = vincent_maximisers_1d().to_vec();
    grid(&vec![one; d])
}

/// The global maximisers of F8 with frequencies `k` (positive integers):
/// `x_i = (m + 1/2) / k_i`, m = 0..k_i - 1 (where `cos(2 pi k_i x_i) = -1`).
pub fn modified_rastrigin_optima(k: &[f64]) -> Vec<Vec<f64>> {
    if k.is_empty() {
        return Vec::new();
    }
    let per: Vec<Vec<f64>> = k
        .iter()
        .map(|&ki| {
            let n = ki.round().max(0.0) as u32;
            (0..n).map(|m| (f64::from(m) + 0.5) / ki).collect()
        })
        .collect();
    grid(&per)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_values_at_one() {
        assert_eq!(five_uneven_peak_trap(1.0), 120.0);
        let f2 = equal_maxima(1.0);
        assert!(f2 > 0.0 && (f2 / 5.27e-92 - 1.0).abs() < 1e-2, "{f2}");
        assert!((uneven_decreasing_maxima(1.0) - 0.025_014_719_259_286_1).abs() < 1e-15);
        assert_eq!(himmelblau_200(1.0, 1.0), 94.0);
        assert!((camel_back(1.0, 1.0) + 3.233_333_333_333_33).abs() < 1e-13);
        assert!((shubert(&[1.0, 1.0]) + 3.180_351_204_844_41).abs() < 1e-12);
        assert!((shubert(&[1.0, 1.0, 1.0]) - 5.671_691_788_907_34).abs() < 1e-12);
        assert_eq!(vincent(&[1.0, 1.0]), 0.0);
        assert_eq!(
            modified_rastrigin(&[1.0, 1.0], &MODIFIED_RASTRIGIN_K_2D),
            -38.0
        );
    }

    #[test]
    fn f1_pieces_and_outside() {
        assert_eq!(five_uneven_peak_trap(0.0), 200.0);
        assert_eq!(five_uneven_peak_trap(30.0), 200.0);
        assert_eq!(five_uneven_peak_trap(5.0), 160.0);
        assert_eq!(five_uneven_peak_trap(12.5), 140.0);
        assert_eq!(five_uneven_peak_trap(22.5), 160.0);
        assert_eq!(five_uneven_peak_trap(-0.1), -1.0);
        assert_eq!(five_uneven_peak_trap(30.1), -1.0);
        assert_eq!(five_uneven_peak_trap(f64::NAN), -1.0);
    }

    #[test]
    fn closed_form_optima_are_global_maxima() {
        for o in equal_maxima_optima() {
            assert!((equal_maxima(o[0]) - 1.0).abs() < 1e-15);
        }
        let x = UNEVEN_DECREASING_MAXIMA_OPTIMUM;
        let v = uneven_decreasing_maxima(x);
        assert!((v - 0.999_999_828_454_472_5).abs() < 1e-14, "{v}");
        assert!(uneven_decreasing_maxima(x + 1e-6) < v && uneven_decreasing_maxima(x - 1e-6) < v);
        for o in himmelblau_optima() {
            assert!((himmelblau_200(o[0], o[1]) - 200.0).abs() < 1e-13);
        }
        let s2 = shubert_optima(2);
        assert_eq!(s2.len(), 18);
        for o in &s2 {
            assert!((shubert(o) - 186.730_908_831_023_9).abs() < 1e-11, "{o:?}");
        }
        let s3 = shubert_optima(3);
        assert_eq!(s3.len(), 81);
        for o in &s3 {
            assert!((shubert(o) - 2_709.093_505_572_82).abs() < 1e-10, "{o:?}");
        }
        let v2 = vincent_optima(2);
        assert_eq!(v2.len(), 36);
        for o in &v2 {
            assert!((vincent(o) - 1.0).abs() < 1e-15);
            assert!(o.iter().all(|&c| (0.25..=10.0).contains(&c)));
        }
        assert_eq!(vincent_optima(3).len(), 216);
        let r = modified_rastrigin_optima(&MODIFIED_RASTRIGIN_K_2D);
        assert_eq!(r.len(), 12);
        for o in &r {
            assert!((modified_rastrigin(o, &MODIFIED_RASTRIGIN_K_2D) + 2.0).abs() < 1e-13);
        }
    }

    #[test]
    fn shubert_extremisers_are_global() {
        let hmax = shubert_factor(SHUBERT_FACTOR_MAXIMISERS[1]);
        let hmin = shubert_factor(SHUBERT_FACTOR_MINIMISERS[1]);
        for i in 0..=20_000 {
            let x = -10.0 + 0.001 * f64::from(i);
            let h = shubert_factor(x);
            assert!(h <= hmax + 1e-12 && h >= hmin - 1e-12);
        }
        for x in SHUBERT_FACTOR_MAXIMISERS {
            assert!((shubert_factor(x) - 14.508_007_927_195_033).abs() < 1e-12);
        }
        for x in SHUBERT_FACTOR_MINIMISERS {
            assert!((shubert_factor(x) + 12.870_885_497_725_685).abs() < 1e-12);
        }
    }
}

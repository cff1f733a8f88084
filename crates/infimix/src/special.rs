//! Special functions: ln Gamma, digamma and the multivariate ln Gamma.
//!
//! A thin layer over `statrs` so that the rest of the library names the
//! functions as the papers do.

pub use statrs::function::gamma::{digamma, ln_gamma};

/// ln(pi).
pub const LN_PI: f64 = 1.144_729_885_849_400_2;
/// ln(2 pi).
pub const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// The multivariate log-Gamma function (Murphy 2012, eq. 4.195):
///
/// ln Gamma_d(a) = d (d - 1) / 4 ln(pi) + sum_{j=1..d} ln Gamma(a + (1 - j) / 2).
///
/// Defined for a > (d - 1) / 2.
pub fn ln_mv_gamma(d: usize, a: f64) -> f64 {
    let df = d as f64;
    let mut s = df * (df - 1.0) / 4.0 * LN_PI;
    for j in 1..=d {
        s += ln_gamma(a + (1.0 - j as f64) / 2.0);
    }
    s
}

/// The derivative of [`ln_mv_gamma`] in a: sum_{j=1..d} digamma(a + (1 - j) / 2).
pub fn mv_digamma(d: usize, a: f64) -> f64 {
    (1..=d).map(|j| digamma(a + (1.0 - j as f64) / 2.0)).sum()
}

/// log(sum(exp(v))) computed with the maximum shifted out, so that no term
/// overflows. Returns -inf for an empty slice or one of all -inf.
pub fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return f64::NEG_INFINITY;
    }
    if m == f64::INFINITY {
        return f64::INFINITY;
    }
    m + v.iter().map(|&x| (x - m).exp()).sum::<f64>().ln()
}

/// A lower bound of ln(1 + y) for y >= 0 without a logarithm, at most 0.0597
/// below it, or `None` when 1 + y is not finite (or y is negative or NaN).
///
/// Writing 1 + y = 2^e m with m in [1, 2), the chord of the concave ln on [1, 2]
/// gives ln m >= (m - 1) ln 2 (the gap is largest, ln(1 / ln 2) - 1 + ln 2 < 0.0597,
/// at m = 1 / ln 2), so ln(1 + y) >= (e + m - 1) ln 2. Equality at m = 1 means the
/// bound can exceed libm's ln_1p by rounding, by a few ulps: callers leave a margin.
#[inline]
pub fn ln_1p_lower(y: f64) -> Option<f64> {
    let x = 1.0 + y;
    if !(y >= 0.0) || !x.is_finite() {
        return None;
    }
    let bits = x.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    Some((e as f64 + m - 1.0) * std::f64::consts::LN_2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn mv_gamma_reduces_to_gamma_for_d1() {
        for a in [0.3, 1.0, 2.5, 17.0] {
            assert_relative_eq!(ln_mv_gamma(1, a), ln_gamma(a), epsilon = 1e-14);
        }
    }

    #[test]
    fn mv_gamma_d2_matches_closed_form() {
        // Gamma_2(a) = pi^(1/2) Gamma(a) Gamma(a - 1/2)
        let a = 3.7;
        let expect = 0.5 * LN_PI + ln_gamma(a) + ln_gamma(a - 0.5);
        assert_relative_eq!(ln_mv_gamma(2, a), expect, epsilon = 1e-13);
    }

    #[test]
    fn log_sum_exp_is_shift_safe() {
        let v = [1000.0, 1000.0];
        assert_relative_eq!(log_sum_exp(&v), 1000.0 + 2f64.ln(), epsilon = 1e-12);
        assert_eq!(log_sum_exp(&[]), f64::NEG_INFINITY);
        assert_relative_eq!(log_sum_exp(&[-1e308, 0.0]), 0.0);
    }

    #[test]
    fn ln_1p_lower_is_a_tight_lower_bound() {
        // Every binade of 1 + y and points across each, tiny y where 1 + y rounds
        // to 1, and the largest finite values.
        let mut ys = vec![0.0, 1e-300, 1e-17, 1e-16, 2.3e-16, 1e-12, 1e-8, 1e-4];
        for e in 0..1024 {
            let p = 2f64.powi(e);
            for f in [1.0, 1.0 / std::f64::consts::LN_2, 1.2, 1.7, 1.999] {
                ys.push(p * f - 1.0);
            }
        }
        for i in 0..200_000 {
            ys.push((i as f64 / 1000.0).exp() - 1.0);
        }
        ys.push(f64::MAX);
        let mut worst = 0.0f64;
        for y in ys.into_iter().filter(|&y| (1.0 + y).is_finite()) {
            let lower = ln_1p_lower(y).unwrap();
            let v = y.ln_1p();
            assert!(lower <= v + 1e-15 * v, "y = {y:e}: {lower} > {v}");
            assert!(v - lower < 0.0597, "y = {y:e}: gap {}", v - lower);
            worst = worst.max(v - lower);
        }
        // The gap reaches its maximum (not a bound that is loose everywhere).
        assert!(worst > 0.0596, "largest gap {worst}");
        assert_eq!(ln_1p_lower(-0.5), None);
        assert_eq!(ln_1p_lower(f64::NAN), None);
        assert_eq!(ln_1p_lower(f64::INFINITY), None);
    }
}

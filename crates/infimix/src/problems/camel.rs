//! The six-hump camel back function, maximised.
//!
//! Dixon and Szegö (1978), "The global optimization problem: an introduction";
//! as function F5 (problem 5) of the CEC 2013 niching benchmark (Li,
//! Engelbrecht and Epitropakis 2013, "Benchmark Functions for CEC'2013 Special
//! Session and Competition on Niching Methods for Multimodal Function
//! Optimization"), in the form of its reference code:
//!
//! ```text
//! F5(x) = -[(4 - 2.1 x1^2 + x1^4 / 3) x1^2 + x1 x2 + (4 x2^2 - 4) x2^2]
//! ```
//!
//! on `x1 in [-1.9, 1.9], x2 in [-1.1, 1.1]`. (The report's PDF prints a factor
//! -4 in front; only the code's form has the published optimum value
//! 1.031628453489877.) It has six local maxima, two of them global, at
//! `+-(0.0898420131003..., -0.7126564030207...)`.

use super::{Bounds, Problem, planar, points};

/// The two global maximisers of [`six_hump_camel`], refined by Newton's method
/// on the gradient in 50-digit arithmetic and rounded to `f64`.
pub const SIX_HUMP_CAMEL_OPTIMA: [[f64; 2]; 2] = [
    [0.089_842_013_100_318_06, -0.712_656_403_020_739_6],
    [-0.089_842_013_100_318_06, 0.712_656_403_020_739_6],
];

/// The global maximum of [`six_hump_camel`], 1.0316284534898774 (to `f64`
/// precision; the CEC 2013 report gives 1.031628453489877).
pub const SIX_HUMP_CAMEL_BEST: f64 = 1.031_628_453_489_877_4;

/// Lower bounds `(-1.9, -1.1)` of the camel back's box.
pub const SIX_HUMP_CAMEL_LOWER: [f64; 2] = [-1.9, -1.1];

/// Upper bounds `(1.9, 1.1)` of the camel back's box.
pub const SIX_HUMP_CAMEL_UPPER: [f64; 2] = [1.9, 1.1];

/// The six-hump camel back as a reward (CEC 2013 F5, reference-code form):
/// `-[(4 - 2.1 x1^2 + x1^4/3) x1^2 + x1 x2 + (4 x2^2 - 4) x2^2]`.
pub fn six_hump_camel(x1: f64, x2: f64) -> f64 {
    let x1s = x1 * x1;
    let x2s = x2 * x2;
    let a = (4.0 - 2.1 * x1s + x1s * x1s / 3.0) * x1s;
    let b = x1 * x2;
    let c = (4.0 * x2s - 4.0) * x2s;
    -(a + b + c)
}

/// The six-hump camel back problem: [`six_hump_camel`] on
/// `[-1.9, 1.9] x [-1.1, 1.1]`, two global optima ([`SIX_HUMP_CAMEL_OPTIMA`]),
/// best value [`SIX_HUMP_CAMEL_BEST`].
#[derive(Debug, Clone)]
pub struct SixHumpCamel {
    bounds: Bounds,
}

impl SixHumpCamel {
    /// The problem on its usual box.
    pub fn new() -> Self {
        SixHumpCamel {
            bounds: Bounds {
                lower: SIX_HUMP_CAMEL_LOWER.to_vec(),
                upper: SIX_HUMP_CAMEL_UPPER.to_vec(),
            },
        }
    }
}

impl Default for SixHumpCamel {
    fn default() -> Self {
        Self::new()
    }
}

impl Problem for SixHumpCamel {
    fn name(&self) -> String {
        "camel".to_string()
    }
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    /// [`six_hump_camel`] at `x`; NaN if `x` does not have length 2.
    fn evaluate(&self, x: &[f64]) -> f64 {
        planar(x, six_hump_camel)
    }
    fn known_optima(&self) -> Option<Vec<Vec<f64>>> {
        Some(points(&SIX_HUMP_CAMEL_OPTIMA))
    }
    fn best_value(&self) -> Option<f64> {
        Some(SIX_HUMP_CAMEL_BEST)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient(x1: f64, x2: f64) -> [f64; 2] {
        // d/dx of -(4 x1^2 - 2.1 x1^4 + x1^6/3 + x1 x2 - 4 x2^2 + 4 x2^4)
        [
            -(8.0 * x1 - 8.4 * x1.powi(3) + 2.0 * x1.powi(5) + x2),
            -(x1 - 8.0 * x2 + 16.0 * x2.powi(3)),
        ]
    }

    #[test]
    fn optima_are_stationary_and_best() {
        for [x1, x2] in SIX_HUMP_CAMEL_OPTIMA {
            let g = gradient(x1, x2);
            assert!(g[0].abs() < 1e-14 && g[1].abs() < 1e-14, "{g:?}");
            let v = six_hump_camel(x1, x2);
            assert!((v - SIX_HUMP_CAMEL_BEST).abs() < 1e-15, "{v}");
            // A local maximum: no better point nearby.
            for (d1, d2) in [(1e-6, 0.0), (-1e-6, 0.0), (0.0, 1e-6), (0.0, -1e-6)] {
                assert!(six_hump_camel(x1 + d1, x2 + d2) < v);
            }
        }
        assert!((SIX_HUMP_CAMEL_BEST - 1.031628453489877).abs() < 1e-14);
        // Agrees with the report's 13-digit optimum.
        assert!((SIX_HUMP_CAMEL_OPTIMA[0][0] - 0.0898420131003).abs() < 1e-12);
        assert!((SIX_HUMP_CAMEL_OPTIMA[0][1] + 0.7126564030207).abs() < 1e-12);
    }

    #[test]
    fn problem_interface() {
        let p = SixHumpCamel::new();
        assert_eq!(p.dim(), 2);
        assert_eq!(p.name(), "camel");
        assert!((p.evaluate(&[1.0, 1.0]) + 3.233_333_333_333_33).abs() < 1e-12);
        assert!(p.evaluate(&[1.0, 1.0, 1.0]).is_nan());
        for o in p.known_optima().unwrap() {
            assert!(p.bounds().contains(&o));
        }
        // A coarse grid never beats the best value.
        let mut best = f64::NEG_INFINITY;
        for i in 0..=380 {
            for j in 0..=220 {
                let x1 = -1.9 + 0.01 * f64::from(i);
                let x2 = -1.1 + 0.01 * f64::from(j);
                best = best.max(six_hump_camel(x1, x2));
            }
        }
        assert!(best <= SIX_HUMP_CAMEL_BEST && best > SIX_HUMP_CAMEL_BEST - 1e-3);
    }
}

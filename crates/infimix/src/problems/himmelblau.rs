//! Himmelblau's function and randomly rotated and shifted variants of it.
//!
//! Himmelblau (1972), "Applied Nonlinear Programming", p. 428:
//!
//! ```text
//! f(x) = (x1^2 + x2 - 11)^2 + (x1 + x2^2 - 7)^2,
//! ```
//!
//! a quartic with four global minima, all with `f = 0`, at the four real
//! solutions of `x1^2 + x2 = 11, x1 + x2^2 = 7`: (3, 2) and three irrational
//! points. It is the 2-D multimodal task of the thesis' experiments (chapter 5)
//! and, as `200 - f`, problem 4 of the CEC 2013 niching benchmark.
//!
//! Rewards are maximised, so [`Himmelblau`] returns `-f(x)` (best value 0).
//! [`HimmelblauVariant`] moves the four optima by a seeded random rotation and
//! shift, `x -> -f(R^T (x - s))`, to test that a method does not rely on where
//! the optima of the textbook function happen to lie.

use super::{Bounds, Problem, planar, points};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

/// The four global minimisers of Himmelblau's `f` (all with `f = 0`), in the
/// order (3, 2), upper left, lower left, lower right.
///
/// (3, 2) is exact; the other three are the real roots of
/// `x1^2 + x2 - 11 = 0, x1 + x2^2 - 7 = 0`, computed by Newton's method in
/// 50-digit arithmetic and rounded to the nearest `f64`; evaluating `f` at them
/// in `f64` gives `|f| < 1e-28` (tested).
pub const HIMMELBLAU_MINIMA: [[f64; 2]; 4] = [
    [3.0, 2.0],
    [-2.805_118_086_952_745, 3.131_312_518_250_573],
    [-3.779_310_253_377_747, -3.283_185_991_286_169_6],
    [3.584_428_340_330_491_7, -1.848_126_526_964_403_6],
];

/// Half-width of the search box of Himmelblau's function and its variants,
/// which is `[-6, 6]^2`.
pub const HIMMELBLAU_HALF_WIDTH: f64 = 6.0;

/// The least distance between every optimum of a [`HimmelblauVariant`] and the
/// edge of the box `[-6, 6]^2`.
pub const VARIANT_MARGIN: f64 = 0.5;

/// Himmelblau's function `f(x) = (x1^2 + x2 - 11)^2 + (x1 + x2^2 - 7)^2`
/// (Himmelblau 1972), the form to *minimise*; its minima are 0.
pub fn himmelblau(x1: f64, x2: f64) -> f64 {
    let u = x1 * x1 + x2 - 11.0;
    let v = x1 + x2 * x2 - 7.0;
    u * u + v * v
}

fn himmelblau_bounds() -> Bounds {
    Bounds {
        lower: vec![-HIMMELBLAU_HALF_WIDTH; 2],
        upper: vec![HIMMELBLAU_HALF_WIDTH; 2],
    }
}

/// Himmelblau's function as a reward to maximise: `R(x) = -f(x)` on `[-6, 6]^2`,
/// with four global optima ([`HIMMELBLAU_MINIMA`]) of reward 0.
#[derive(Debug, Clone)]
pub struct Himmelblau {
    bounds: Bounds,
}

impl Himmelblau {
    /// The problem on its usual box `[-6, 6]^2`.
    pub fn new() -> Self {
        Himmelblau {
            bounds: himmelblau_bounds(),
        }
    }
}

impl Default for Himmelblau {
    fn default() -> Self {
        Self::new()
    }
}

impl Problem for Himmelblau {
    fn name(&self) -> String {
        "himmelblau".to_string()
    }
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    /// `-f(x)`; NaN if `x` does not have length 2.
    fn evaluate(&self, x: &[f64]) -> f64 {
        planar(x, |x1, x2| -himmelblau(x1, x2))
    }
    fn known_optima(&self) -> Option<Vec<Vec<f64>>> {
        Some(points(&HIMMELBLAU_MINIMA))
    }
    fn best_value(&self) -> Option<f64> {
        Some(0.0)
    }
}

/// A rotated and shifted Himmelblau function, `R(x) = -f(Q^T (x - s))`, with a
/// rotation `Q` by an angle drawn uniformly from `[0, 2 pi)` and a shift `s`
/// drawn uniformly among those that keep every moved optimum `Q o + s` at least
/// [`VARIANT_MARGIN`] inside `[-6, 6]^2`.
///
/// Such a shift always exists: the optima lie within distance 5.01 of the
/// origin, so every rotation keeps them inside `[-5.5, 5.5]^2` up to a shift.
/// The variant is a function of its seed only (a `ChaCha8Rng` seeded with
/// `seed_from_u64(seed)`), so the same seed gives the same variant everywhere.
#[derive(Debug, Clone)]
pub struct HimmelblauVariant {
    seed: u64,
    angle: f64,
    /// Rotation matrix `Q`, row-major.
    rotation: [[f64; 2]; 2],
    shift: [f64; 2],
    optima: [[f64; 2]; 4],
    bounds: Bounds,
}

impl HimmelblauVariant {
    /// The variant generated from `seed`.
    pub fn from_seed(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let angle = rng.random::<f64>() * std::f64::consts::TAU;
        let (s, c) = angle.sin_cos();
        let rotation = [[c, -s], [s, c]];
        let rotated = HIMMELBLAU_MINIMA.map(|o| {
            [
                rotation[0][0] * o[0] + rotation[0][1] * o[1],
                rotation[1][0] * o[0] + rotation[1][1] * o[1],
            ]
        });
        let inner = HIMMELBLAU_HALF_WIDTH - VARIANT_MARGIN;
        let mut shift = [0.0; 2];
        for (k, shift_k) in shift.iter_mut().enumerate() {
            let lo_o = rotated.iter().map(|o| o[k]).fold(f64::INFINITY, f64::min);
            let hi_o = rotated
                .iter()
                .map(|o| o[k])
                .fold(f64::NEG_INFINITY, f64::max);
            // s_k in [-inner - min, inner - max], a non-empty interval.
            let lo = -inner - lo_o;
            let hi = inner - hi_o;
            *shift_k = lo + (hi - lo) * rng.random::<f64>();
        }
        let optima = rotated.map(|o| [o[0] + shift[0], o[1] + shift[1]]);
        HimmelblauVariant {
            seed,
            angle,
            rotation,
            shift,
            optima,
            bounds: himmelblau_bounds(),
        }
    }

    /// The seed this variant was generated from.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The rotation angle (radians, counter-clockwise) of `Q`.
    pub fn angle(&self) -> f64 {
        self.angle
    }

    /// The rotation matrix `Q` (row-major).
    pub fn rotation(&self) -> [[f64; 2]; 2] {
        self.rotation
    }

    /// The shift `s`.
    pub fn shift(&self) -> [f64; 2] {
        self.shift
    }

    /// The four global optima `Q o + s`, in the order of [`HIMMELBLAU_MINIMA`].
    pub fn optima(&self) -> [[f64; 2]; 4] {
        self.optima
    }
}

impl Problem for HimmelblauVariant {
    fn name(&self) -> String {
        format!("himmelblau-variant:{}", self.seed)
    }
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    /// `-f(Q^T (x - s))`; NaN if `x` does not have length 2.
    fn evaluate(&self, x: &[f64]) -> f64 {
        planar(x, |x1, x2| {
            let d0 = x1 - self.shift[0];
            let d1 = x2 - self.shift[1];
            let q = &self.rotation;
            let y0 = q[0][0] * d0 + q[1][0] * d1;
            let y1 = q[0][1] * d0 + q[1][1] * d1;
            -himmelblau(y0, y1)
        })
    }
    fn known_optima(&self) -> Option<Vec<Vec<f64>>> {
        Some(points(&self.optima))
    }
    fn best_value(&self) -> Option<f64> {
        Some(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minima_are_zeros_to_machine_precision() {
        for o in HIMMELBLAU_MINIMA {
            let f = himmelblau(o[0], o[1]);
            assert!(f < 1e-28, "f({o:?}) = {f}");
        }
        let p = Himmelblau::new();
        for o in p.known_optima().unwrap() {
            assert!(p.evaluate(&o).abs() < 1e-20);
            assert!(p.bounds().contains(&o));
        }
    }

    #[test]
    fn minima_solve_the_gradient_system() {
        // The four zeros are the real roots of u = v = 0.
        for [x1, x2] in HIMMELBLAU_MINIMA {
            assert!((x1 * x1 + x2 - 11.0).abs() < 1e-14);
            assert!((x1 + x2 * x2 - 7.0).abs() < 1e-14);
        }
    }

    #[test]
    fn values_and_wrong_dimension() {
        let p = Himmelblau::default();
        assert_eq!(p.evaluate(&[0.0, 0.0]), -(121.0 + 49.0));
        assert_eq!(p.evaluate(&[1.0, 1.0]), -106.0);
        assert!(p.evaluate(&[1.0]).is_nan());
        assert_eq!(p.name(), "himmelblau");
        assert_eq!(p.best_value(), Some(0.0));
    }

    #[test]
    fn variant_optima_have_reward_zero_inside_the_margin() {
        for seed in 0..200 {
            let v = HimmelblauVariant::from_seed(seed);
            let optima = v.known_optima().unwrap();
            assert_eq!(optima.len(), 4);
            for o in &optima {
                let r = v.evaluate(o);
                assert!(r <= 0.0 && r > -1e-20, "seed {seed}: reward {r} at {o:?}");
                for &c in o {
                    assert!(c.abs() <= HIMMELBLAU_HALF_WIDTH - VARIANT_MARGIN + 1e-12);
                }
                assert!(v.bounds().contains(o));
            }
            // Rotation: orthogonal with determinant 1.
            let q = v.rotation();
            let det = q[0][0] * q[1][1] - q[0][1] * q[1][0];
            assert!((det - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn variant_is_a_function_of_its_seed() {
        let a = HimmelblauVariant::from_seed(42);
        let b = HimmelblauVariant::from_seed(42);
        let c = HimmelblauVariant::from_seed(43);
        assert_eq!(a.optima(), b.optima());
        assert_eq!(a.shift(), b.shift());
        assert_ne!(a.optima(), c.optima());
        assert_eq!(a.name(), "himmelblau-variant:42");
        let x = [0.3, -1.7];
        assert_eq!(a.evaluate(&x), b.evaluate(&x));
    }

    #[test]
    fn variant_is_a_moved_himmelblau() {
        // R(Q y + s) = -f(y) for any y.
        let v = HimmelblauVariant::from_seed(7);
        let q = v.rotation();
        let s = v.shift();
        for y in [[0.0, 0.0], [1.0, -2.0], [2.5, 0.5]] {
            let x = [
                q[0][0] * y[0] + q[0][1] * y[1] + s[0],
                q[1][0] * y[0] + q[1][1] * y[1] + s[1],
            ];
            let expected = -himmelblau(y[0], y[1]);
            assert!((v.evaluate(&x) - expected).abs() < 1e-10 * expected.abs().max(1.0));
        }
    }
}

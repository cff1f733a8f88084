//! Objectives to maximise: each knows its dimension, its box bounds and, when
//! known, its global optima.

use crate::error::{Error, Result};

/// An axis-aligned box `lower <= x <= upper`. Read (deserialised) boxes are
/// checked as [`Bounds::new`] checks them, so that a box read from a file is
/// never empty, inverted or infinite.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "BoundsRead")]
pub struct Bounds {
    /// Lower bound of each coordinate.
    pub lower: Vec<f64>,
    /// Upper bound of each coordinate.
    pub upper: Vec<f64>,
}

/// A [`Bounds`] as read, before its check.
#[derive(serde::Deserialize)]
struct BoundsRead {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl TryFrom<BoundsRead> for Bounds {
    type Error = Error;
    fn try_from(b: BoundsRead) -> Result<Self> {
        Bounds::new(b.lower, b.upper)
    }
}

impl Bounds {
    /// A checked box: same lengths, at least one dimension, finite, `lower < upper`.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self> {
        if lower.is_empty() {
            return Err(Error::input("bounds need at least one dimension"));
        }
        if lower.len() != upper.len() {
            return Err(Error::input(format!(
                "lower bounds have {} values but upper bounds have {}; give one pair per dimension",
                lower.len(),
                upper.len()
            )));
        }
        for (i, (l, u)) in lower.iter().zip(&upper).enumerate() {
            if !l.is_finite() || !u.is_finite() {
                return Err(Error::input(format!("bound {i} is not finite: [{l}, {u}]")));
            }
            if l >= u {
                return Err(Error::input(format!(
                    "bound {i} is empty: lower {l} must be below upper {u}"
                )));
            }
        }
        Ok(Bounds { lower, upper })
    }

    /// The same interval `[lo, hi]` in each of `d` dimensions.
    pub fn cube(d: usize, lo: f64, hi: f64) -> Result<Self> {
        Self::new(vec![lo; d], vec![hi; d])
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.lower.len()
    }

    /// Whether `x` lies inside the box (inclusive).
    pub fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.dim()
            && x.iter()
                .zip(self.lower.iter().zip(&self.upper))
                .all(|(v, (l, u))| *v >= *l && *v <= *u)
    }

    /// Clamps `x` into the box in place.
    pub fn clamp(&self, x: &mut [f64]) {
        for (v, (l, u)) in x.iter_mut().zip(self.lower.iter().zip(&self.upper)) {
            *v = v.clamp(*l, *u);
        }
    }

    /// The centre of the box.
    pub fn center(&self) -> Vec<f64> {
        self.lower
            .iter()
            .zip(&self.upper)
            .map(|(l, u)| 0.5 * (l + u))
            .collect()
    }

    /// The width `upper - lower` of each coordinate.
    pub fn widths(&self) -> Vec<f64> {
        self.lower
            .iter()
            .zip(&self.upper)
            .map(|(l, u)| u - l)
            .collect()
    }
}

/// An objective to maximise: a user's own, or one of the built-in problems.
///
/// `evaluate` returns the reward of one parameter vector of length `dim()`;
/// callers check its finiteness (a NaN reward is reported, not used).
pub trait Problem: Send + Sync {
    /// A short name, e.g. `himmelblau` or `cec2013:4`.
    fn name(&self) -> String;
    /// The number of parameters: the box's dimension.
    fn dim(&self) -> usize {
        self.bounds().dim()
    }
    /// The search box.
    fn bounds(&self) -> &Bounds;
    /// The reward (to be maximised) at `x`, with `x.len() == dim()`.
    fn evaluate(&self, x: &[f64]) -> f64;
    /// The global optima, when known.
    fn known_optima(&self) -> Option<Vec<Vec<f64>>> {
        None
    }
    /// The best reachable reward, when known.
    fn best_value(&self) -> Option<f64> {
        None
    }
    /// The name of the solution class `x` falls in, for problems whose good
    /// solutions come in classes (the elbow of `arm-reach`, the sides of the
    /// obstacles of `via-obstacle`); `None` otherwise or for a wrong length.
    fn solution_class(&self, _x: &[f64]) -> Option<String> {
        None
    }
}

/// `f(x1, x2)` at a point of length 2, NaN otherwise: the reward of a
/// problem of two parameters.
pub(crate) fn planar(x: &[f64], f: impl FnOnce(f64, f64) -> f64) -> f64 {
    match x {
        [x1, x2] => f(*x1, *x2),
        _ => f64::NAN,
    }
}

/// Points written as arrays, as the vectors [`Problem::known_optima`] returns.
pub(crate) fn points<const D: usize>(p: &[[f64; D]]) -> Vec<Vec<f64>> {
    p.iter().map(|o| o.to_vec()).collect()
}

pub mod arm;
pub mod camel;
pub mod cec2013;
pub mod funnels;
pub mod himmelblau;
pub mod movement_primitive;
pub mod registry;
pub mod via_obstacle;

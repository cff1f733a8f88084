//! `arm-reach`: a planar arm of N revolute joints reaches for a target.
//!
//! The parameters are the joint angles `q_1 .. q_N` in `[-pi, pi]` (each
//! relative to the previous link; the base sits at the origin, the first link
//! points along `q_1` from the x axis). With unit link lengths `l_i` (unless
//! set) the end effector is
//!
//! ```text
//! e(q) = sum_i l_i (cos(q_1 + .. + q_i), sin(q_1 + .. + q_i)),
//! ```
//!
//! and the reward is minus the squared distance to the target `t`, minus a
//! small joint-effort term:
//!
//! ```text
//! R(q) = -|e(q) - t|^2 - c |q|^2,   c = 1e-4.
//! ```
//!
//! The default target is `(0.6 L, 0)`, `L = sum l_i` the arm's reach: (1.2, 0)
//! for two links.
//!
//! # Two links: two solutions in closed form
//!
//! For N = 2 the inverse kinematics has two solutions (Craig 2005, section 4.4):
//! with `r^2 = |t|^2`,
//!
//! ```text
//! cos q_2 = (r^2 - l_1^2 - l_2^2) / (2 l_1 l_2),   q_2 = -+ acos(.),
//! q_1     = atan2(t_y, t_x) - atan2(l_2 sin q_2, l_1 + l_2 cos q_2),
//! ```
//!
//! elbow up (`q_2 < 0`: the elbow to the left of the line from the base to the
//! target) and elbow down (`q_2 > 0`); [`ArmReach::elbow_solutions`]. The effort
//! term moves each maximiser of R off the closed form by `O(c)` (4.4e-4 for the
//! default arm, in joint space); [`ArmReach::known_optima`] gives the exact
//! maximisers (the closed form refined by BFGS), and their rewards are equal,
//! because with the target on the x axis `q -> -q` maps one to the other.
//!
//! # More links: a continuum
//!
//! For N >= 3 the arm is redundant: the solutions of `e(q) = t` form an
//! (N - 2)-dimensional set, along which the effort term changes the reward by
//! less than `c |q|^2` (about 1e-3). There is no short list of optima;
//! [`ArmReach::bend_pattern`] labels a configuration by the signs of its
//! joints 2..N, and the robot-skills experiment reports how many patterns the
//! solutions found cover.

use super::via_obstacle::maximise_locally;
use super::{Bounds, Problem};
use crate::error::{Error, Result, check_non_negative};
use std::f64::consts::PI;

/// The default weight `c` of the joint-effort term.
pub const ARM_EFFORT: f64 = 1e-4;

/// Which way the elbow of a two-link arm bends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Elbow {
    /// `sin q_2 < 0`: the elbow to the left of the line from base to target.
    Up,
    /// `sin q_2 >= 0`.
    Down,
}

/// The planar reaching task; see the module documentation.
#[derive(Debug, Clone)]
pub struct ArmReach {
    name: String,
    links: Vec<f64>,
    target: [f64; 2],
    effort: f64,
    bounds: Bounds,
    /// For two links: the exact maximisers, elbow up first.
    optima: Option<[Vec<f64>; 2]>,
}

impl ArmReach {
    /// `n` unit links, the default target `(0.6 n, 0)` and effort weight
    /// [`ARM_EFFORT`]; named `arm-reach` for two links and `arm-reach:N` otherwise.
    pub fn new(n: usize) -> Result<Self> {
        let name = if n == 2 {
            "arm-reach".to_string()
        } else {
            format!("arm-reach:{n}")
        };
        Self::with(name, vec![1.0; n], [0.6 * n as f64, 0.0], ARM_EFFORT)
    }

    /// An arm with the given link lengths, target and effort weight `c >= 0`.
    pub fn with(
        name: impl Into<String>,
        links: Vec<f64>,
        target: [f64; 2],
        effort: f64,
    ) -> Result<Self> {
        if links.is_empty() {
            return Err(Error::input("arm-reach: the arm needs at least one link"));
        }
        if let Some(i) = links.iter().position(|l| !(l.is_finite() && *l > 0.0)) {
            return Err(Error::input(format!(
                "arm-reach: link {i} has length {}; lengths must be finite and > 0",
                links[i]
            )));
        }
        if !target.iter().all(|v| v.is_finite()) {
            return Err(Error::input("arm-reach: the target must be finite"));
        }
        check_non_negative("arm-reach: the effort weight", effort)?;
        let n = links.len();
        let bounds = Bounds::cube(n, -PI, PI)?;
        let mut arm = ArmReach {
            name: name.into(),
            links,
            target,
            effort,
            bounds,
            optima: None,
        };
        if let Some(ik) = arm.elbow_solutions() {
            let f = |q: &[f64]| arm.evaluate(q);
            let [up, down] = ik.map(|q| maximise_locally(&f, &q, &arm.bounds, 200).0);
            arm.optima = Some([up, down]);
        }
        Ok(arm)
    }

    /// The link lengths.
    pub fn links(&self) -> &[f64] {
        &self.links
    }

    /// The target.
    pub fn target(&self) -> [f64; 2] {
        self.target
    }

    /// The effort weight `c`.
    pub fn effort(&self) -> f64 {
        self.effort
    }

    /// The base, the joints and the end effector: `N + 1` points.
    pub fn joint_positions(&self, q: &[f64]) -> Vec<[f64; 2]> {
        let mut p = [0.0, 0.0];
        let mut angle = 0.0;
        let mut out = vec![p];
        for (l, qi) in self.links.iter().zip(q) {
            angle += qi;
            p = [p[0] + l * angle.cos(), p[1] + l * angle.sin()];
            out.push(p);
        }
        out
    }

    /// The end effector `e(q)`.
    pub fn end_effector(&self, q: &[f64]) -> [f64; 2] {
        *self.joint_positions(q).last().unwrap_or(&[0.0, 0.0])
    }

    /// For two links and a reachable target, the closed-form inverse kinematics
    /// `[elbow up, elbow down]` (module documentation); `None` otherwise.
    pub fn elbow_solutions(&self) -> Option<[Vec<f64>; 2]> {
        let [l1, l2] = self.links[..] else {
            return None;
        };
        let [tx, ty] = self.target;
        let c2 = (tx * tx + ty * ty - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if !(-1.0..=1.0).contains(&c2) {
            return None;
        }
        let phi = ty.atan2(tx);
        let sol = |q2: f64| {
            let q1 = phi - (l2 * q2.sin()).atan2(l1 + l2 * q2.cos());
            vec![wrap(q1), q2]
        };
        let a = c2.acos();
        Some([sol(-a), sol(a)])
    }

    /// For two links: which way the elbow of `q` bends; `None` for other arms.
    pub fn elbow(&self, q: &[f64]) -> Option<Elbow> {
        match (self.links.len(), q) {
            (2, [_, q2]) => Some(if q2.sin() < 0.0 {
                Elbow::Up
            } else {
                Elbow::Down
            }),
            _ => None,
        }
    }

    /// The bend pattern of `q`: bit i - 2 set when joint i (2..N) has `sin q_i
    /// < 0`. For two links, 1 is elbow up and 0 elbow down.
    pub fn bend_pattern(&self, q: &[f64]) -> usize {
        q.iter()
            .skip(1)
            .enumerate()
            .map(|(i, qi)| usize::from(qi.sin() < 0.0) << i)
            .sum()
    }
}

/// `a` wrapped into `(-pi, pi]`.
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI { w - 2.0 * PI } else { w }
}

impl Problem for ArmReach {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    /// `-|e(q) - t|^2 - c |q|^2`; NaN if `q` has the wrong length.
    fn evaluate(&self, q: &[f64]) -> f64 {
        if q.len() != self.links.len() {
            return f64::NAN;
        }
        let e = self.end_effector(q);
        let miss = (e[0] - self.target[0]).powi(2) + (e[1] - self.target[1]).powi(2);
        -miss - self.effort * q.iter().map(|v| v * v).sum::<f64>()
    }
    /// For two links, the two exact maximisers (elbow up, elbow down); `None`
    /// for a redundant arm.
    fn known_optima(&self) -> Option<Vec<Vec<f64>>> {
        self.optima.as_ref().map(|o| o.to_vec())
    }
    /// "elbow up" or "elbow down" for two links; otherwise the bend pattern
    /// ([`ArmReach::bend_pattern`]) as bits, joint N first, e.g. "bends 0101".
    fn solution_class(&self, q: &[f64]) -> Option<String> {
        if q.len() != self.links.len() {
            return None;
        }
        Some(match self.elbow(q) {
            Some(Elbow::Up) => "elbow up".to_string(),
            Some(Elbow::Down) => "elbow down".to_string(),
            None => format!(
                "bends {:0w$b}",
                self.bend_pattern(q),
                w = self.links.len().saturating_sub(1).max(1)
            ),
        })
    }
    fn best_value(&self) -> Option<f64> {
        self.optima.as_ref().map(|o| {
            o.iter()
                .map(|q| self.evaluate(q))
                .fold(f64::NEG_INFINITY, f64::max)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_reaches_the_target_and_optima_are_close_and_equal() {
        let arm = ArmReach::new(2).unwrap();
        let ik = arm.elbow_solutions().unwrap();
        for q in &ik {
            let e = arm.end_effector(q);
            assert!((e[0] - 1.2).abs() < 1e-12 && e[1].abs() < 1e-12, "{e:?}");
        }
        assert_eq!(arm.elbow(&ik[0]), Some(Elbow::Up));
        assert_eq!(arm.elbow(&ik[1]), Some(Elbow::Down));
        let opt = arm.known_optima().unwrap();
        for (o, q) in opt.iter().zip(&ik) {
            let d = o
                .iter()
                .zip(q)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(d > 1e-5 && d < 5e-4, "distance to the closed form {d}");
            assert!(arm.evaluate(o) > arm.evaluate(q));
        }
        let (r0, r1) = (arm.evaluate(&opt[0]), arm.evaluate(&opt[1]));
        assert!((r0 - r1).abs() < 1e-12, "{r0} {r1}");
        assert_eq!(arm.best_value(), Some(r0.max(r1)));
    }

    #[test]
    fn redundant_arm_has_no_list_of_optima() {
        let arm = ArmReach::new(5).unwrap();
        assert_eq!(arm.name(), "arm-reach:5");
        assert_eq!(arm.dim(), 5);
        assert!(arm.known_optima().is_none() && arm.elbow_solutions().is_none());
        assert_eq!(arm.joint_positions(&[0.0; 5]).last(), Some(&[5.0, 0.0]));
        assert_eq!(arm.bend_pattern(&[0.0, -1.0, 1.0, -1.0, 1.0]), 0b0101);
        assert!(arm.evaluate(&[0.0; 4]).is_nan());
        assert!(ArmReach::with("x", vec![1.0, -1.0], [1.0, 0.0], 0.0).is_err());
        assert!(ArmReach::with("x", vec![], [1.0, 0.0], 0.0).is_err());
    }
}

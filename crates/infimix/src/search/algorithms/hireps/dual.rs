//! The HiREPS dual: REPS with a KL bound *and* a bound on the expected entropy
//! of the responsibilities (thesis 3.2.3; Daniel, Neumann, Kroemer and Peters,
//! "Hierarchical Relative Entropy Policy Search", JMLR 2016), solved through
//! its dual in the two multipliers `eta` (KL bound) and `xi` (entropy bound).
//!
//! # The problem on a sample
//!
//! The items `j = 1..M` carry a base probability `b_j` (the old distribution;
//! `sum_j b_j = 1`), a reward `r_j` and a feature `a_j`. For HiREPS an item is a
//! (sample, option) pair `(i, o)` with `b_io = q(theta_i) p~(o | theta_i) = p~_io / N`,
//! `r_io = R(theta_i)` and `a_io = ln p~(o | theta_i)`, the log responsibility of
//! the old mixture; for one option of `ladips` an item is a sample. The new
//! distribution `p` over the items solves
//!
//! ```text
//! max_p   sum_j p_j r_j
//! s.t.    KL(p || b) = sum_j p_j ln(p_j / b_j) <= epsilon,
//!         H(p) = -sum_j p_j a_j               <= kappa,     sum_j p_j = 1.
//! ```
//!
//! With `a_j = ln p~(o | theta_i)`, `H(p)` is the expected entropy of the
//! responsibilities `E_p[H(p~(o | theta))]` with `p~` held at the old mixture's
//! value (the EM step of HiREPS that makes the bound linear in `p`); at `p = b`
//! it is the current expected entropy `E_q[H(q(o | theta))]`, and the thesis's
//! bound is `kappa = kappa_rel E_q[H(q(o | theta))]`.
//!
//! # The solution and the dual
//!
//! Stationarity of the Lagrangian `sum p r + eta (epsilon - KL) + xi (kappa - H)
//! + lambda (1 - sum p)` gives, for `eta > 0`, `xi >= 0`,
//!
//! ```text
//! p_j = b_j exp((r_j + xi a_j) / eta) / Z,   Z = sum_j b_j exp((r_j + xi a_j) / eta),
//! ```
//!
//! (for HiREPS: `p_io ∝ q(theta_i) p~_io^(1 + xi/eta) exp(R_i / eta)`), and, on
//! substituting back, the dual
//!
//! ```text
//! g(eta, xi) = eta epsilon + xi kappa + eta ln sum_j b_j exp((r_j + xi a_j) / eta),
//! ```
//!
//! jointly convex (it is the perspective of a log-sum-exp), with, writing
//! `X = r + xi a` and moments under `p`,
//!
//! ```text
//! dg/deta = epsilon - KL(p || b),          dg/dxi = kappa - H(p),
//! d2g/deta2 = Var(X) / eta^3,  d2g/deta dxi = -Cov(a, X) / eta^2,  d2g/dxi2 = Var(a) / eta.
//! ```
//!
//! # How it is solved
//!
//! By partial minimisation: for a fixed `xi` the inner problem is REPS with the
//! non-uniform base `b` and rewards `X`; its `eta(xi)` (where `KL = epsilon`) is
//! found by safeguarded Newton in `s = ln eta` as in [`crate::search::reps::RepsDual`].
//! `h(xi) = min_eta g(eta, xi)` is convex with `h'(xi) = kappa - H(xi)`, so the
//! entropy along the path `H(xi)` does not increase, and
//!
//! ```text
//! dH/dxi = -(Var(a) - Cov(a, X)^2 / Var(X)) / eta <= 0
//! ```
//!
//! (minus the Schur complement of the Hessian). If `H(0) <= kappa` the entropy
//! bound is inactive and `xi = 0`: the update is REPS on the items. Otherwise
//! the root of `H(xi) = kappa` is bracketed (doubling `xi`) and found by Newton
//! steps in `xi` safeguarded by bisection.
//!
//! **Reachability.** As `xi -> inf` along the path, `(r + xi a) / eta -> a / c`:
//! the entropy decreases to `H_inf`, the entropy of the KL-bounded distribution
//! that ignores the rewards and only sharpens the responsibilities. The bound is
//! reachable iff `kappa > H_inf`; otherwise the primal is infeasible and the dual
//! unbounded. infimix then relaxes the bound to
//! `kappa_eff = H_inf + 0.1 (H(0) - H_inf)` (a tenth of the way from the least
//! reachable entropy to the entropy of the plain REPS update) and reports
//! [`EntropyRegime::Relaxed`]: the update reduces the entropy as far as the KL
//! budget allows while still following the rewards.
//!
//! **Greedy limit.** When `epsilon >= -ln(sum of b over the maximisers of X)` no
//! finite `eta` reaches the KL bound (e.g. all rewards equal with `xi = 0`): the
//! inner solution is the limit `eta -> 0` (the base restricted to the maximisers
//! of `X`), as in REPS.
//!
//! # Numerics
//!
//! Rewards are shifted by their maximum and divided by their range; `eta` and `xi`
//! are solved in those units and converted back. Every exponential is max-shifted.
//! Tolerances: `|KL - epsilon| <= 1e-10 epsilon` (or `1e-6 epsilon` when the
//! bracket on `ln eta` shrinks to floating-point resolution first, as it can when
//! a few items hold almost all the weight) and, for an active bound,
//! `|H - kappa| <= 1e-9 max(kappa, 1e-3)`.

use crate::error::{Error, Result};
use crate::search::reps::{NewtonBracket, RepsRegime, check_kl_bound, reward_range};

/// Relative tolerance of the KL bound.
const KL_TOL: f64 = 1e-10;
/// The KL tolerance accepted when rounding stops the solver short of [`KL_TOL`].
const LOOSE_KL_TOL: f64 = 1e-6;
/// Tolerance of the entropy bound, relative to `max(kappa, 1e-3)`.
const H_TOL: f64 = 1e-9;
/// Iteration limit of each solver (inner and outer).
const MAX_ITER: usize = 200;
/// Fraction of the way from `H_inf` to `H(0)` an unreachable bound is relaxed to.
const RELAX: f64 = 0.1;

/// What the entropy bound did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EntropyRegime {
    /// No entropy bound was given, or the KL-bounded REPS update already meets
    /// it: `xi = 0`.
    Inactive,
    /// The bound holds with equality, `xi > 0`.
    Active,
    /// The bound was below the least reachable entropy `H_inf`; it was relaxed to
    /// `H_inf + 0.1 (H(0) - H_inf)` (see the module documentation) and holds with
    /// equality at that value.
    Relaxed,
}

/// The solution of the HiREPS dual.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HiRepsSolution {
    /// The KL multiplier (temperature) `eta` in reward units; 0 in the greedy limit.
    pub eta: f64,
    /// The entropy multiplier `xi >= 0` in reward units.
    pub xi: f64,
    /// The new probabilities `p_j` of the items (sum 1; 0 for items of zero base).
    pub weights: Vec<f64>,
    /// `KL(p || b)`.
    pub kl: f64,
    /// `H(p) = -sum_j p_j a_j`.
    pub entropy: f64,
    /// `H(b) = -sum_j b_j a_j`, the entropy before the update.
    pub base_entropy: f64,
    /// The entropy bound in force (the given one, or the relaxed one); `None`
    /// without a bound.
    pub entropy_bound: Option<f64>,
    /// The KL regime (a finite `eta`, or the greedy limit).
    pub regime: RepsRegime,
    /// What the entropy bound did.
    pub entropy_regime: EntropyRegime,
    /// Inner (Newton) iterations, summed over the outer iterations.
    pub iterations: usize,
    /// Outer iterations on `xi` (0 when the bound is inactive).
    pub outer_iterations: usize,
}

/// The sample HiREPS dual for fixed items (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct HiRepsDual {
    /// Positions (in the input) of the items with a positive base.
    index: Vec<usize>,
    /// Length of the input.
    len: usize,
    /// Normalised `ln b_j` of the kept items (log-sum-exp 0).
    lb: Vec<f64>,
    /// `(r_j - max r) / scale` of the kept items.
    r: Vec<f64>,
    /// Features of the kept items.
    a: Vec<f64>,
    r_max: f64,
    scale: f64,
}

/// Moments of `p` at one `(s, xi)` in normalised units.
#[derive(Debug, Clone, Copy)]
struct Moments {
    kl: f64,
    /// `E_p[a]` (so `H = -mean_a`).
    mean_a: f64,
    /// `Var_p(beta X)`.
    var_bx: f64,
    /// `Var_p(a)`.
    var_a: f64,
    /// `Cov_p(a, X)`.
    cov_ax: f64,
    /// `Var_p(X)`.
    var_x: f64,
    /// `Var(a) - Cov(a, X)^2 / Var(X)` (0 <= it <= Var(a)).
    schur: f64,
}

/// The inner solution at one `xi`.
#[derive(Debug, Clone, Copy)]
struct Inner {
    /// `ln eta` (normalised), or `None` in the greedy limit.
    s: Option<f64>,
    m: Moments,
    iterations: usize,
}

/// The outer iterations of [`HiRepsDual::solve`] along the path `xi -> eta(xi)`:
/// each inner problem starts from the last solved `ln eta`.
struct Path<'a> {
    dual: &'a HiRepsDual,
    epsilon: f64,
    /// The last solved `ln eta`.
    s_prev: Option<f64>,
    /// Inner iterations so far.
    iterations: usize,
    /// Outer iterations so far.
    outer: usize,
}

impl Path<'_> {
    /// One outer iteration: the values `X` at `xi`, the inner solution there
    /// and its entropy `H(xi)`.
    fn at(&mut self, xi: f64) -> Result<(Vec<f64>, Inner, f64)> {
        self.outer += 1;
        let x = self.dual.x(xi);
        let inn = self.dual.inner(&x, self.epsilon, self.s_prev)?;
        self.iterations += inn.iterations;
        self.s_prev = inn.s.or(self.s_prev);
        Ok((x, inn, -inn.m.mean_a))
    }
}

fn log_sum_exp(v: impl Iterator<Item = f64> + Clone) -> f64 {
    let m = v.clone().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + v.map(|x| (x - m).exp()).sum::<f64>().ln()
}

impl HiRepsDual {
    /// The dual of the items with log base probabilities `log_base` (any scale:
    /// they are normalised; `-inf` excludes an item), rewards `rewards` and
    /// features `features` (finite where the base is positive), all of one length.
    pub fn new(log_base: &[f64], rewards: &[f64], features: &[f64]) -> Result<Self> {
        let len = log_base.len();
        if len == 0 {
            return Err(Error::input("the HiREPS dual needs at least one item"));
        }
        if rewards.len() != len || features.len() != len {
            return Err(Error::input(format!(
                "the HiREPS dual got {len} base weights, {} rewards and {} features; \
                 give one of each per item",
                rewards.len(),
                features.len()
            )));
        }
        if let Some(j) = log_base
            .iter()
            .position(|v| v.is_nan() || *v == f64::INFINITY)
        {
            return Err(Error::input(format!(
                "log base weight {j} is {}; it must be finite or -infinity",
                log_base[j]
            )));
        }
        crate::error::check_finite("rewards", rewards)?;
        let index: Vec<usize> = (0..len).filter(|&j| log_base[j].is_finite()).collect();
        if index.is_empty() {
            return Err(Error::input(
                "every base weight is zero; at least one item needs a positive base weight",
            ));
        }
        if let Some(&j) = index.iter().find(|&&j| !features[j].is_finite()) {
            return Err(Error::input(format!(
                "feature {j} is {}; features must be finite where the base weight is positive",
                features[j]
            )));
        }
        let lse = log_sum_exp(index.iter().map(|&j| log_base[j]));
        let lb: Vec<f64> = index.iter().map(|&j| log_base[j] - lse).collect();
        let r_max = index
            .iter()
            .map(|&j| rewards[j])
            .fold(f64::NEG_INFINITY, f64::max);
        let r_min = index
            .iter()
            .map(|&j| rewards[j])
            .fold(f64::INFINITY, f64::min);
        let range = reward_range(r_min, r_max)?;
        let scale = if range > 0.0 { range } else { 1.0 };
        let r = index
            .iter()
            .map(|&j| (rewards[j] - r_max) / scale)
            .collect();
        let a = index.iter().map(|&j| features[j]).collect();
        Ok(HiRepsDual {
            index,
            len,
            lb,
            r,
            a,
            r_max,
            scale,
        })
    }

    /// The number of items (including those of zero base).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no items (never true for a constructed dual).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// `H(b) = -sum_j b_j a_j`, the entropy before the update.
    pub fn base_entropy(&self) -> f64 {
        -self
            .lb
            .iter()
            .zip(&self.a)
            .map(|(l, a)| l.exp() * a)
            .sum::<f64>()
    }

    /// `X_j = r_j + xi a_j` (normalised units).
    fn x(&self, xi: f64) -> Vec<f64> {
        self.r
            .iter()
            .zip(&self.a)
            .map(|(r, a)| r + xi * a)
            .collect()
    }

    /// The log-probabilities `ln p_j` (kept items) at `beta = 1 / eta` for the
    /// values `x`, and their log normaliser.
    fn log_p(&self, x: &[f64], beta: f64) -> Vec<f64> {
        let x_max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let t: Vec<f64> = self
            .lb
            .iter()
            .zip(x)
            .map(|(l, v)| l + beta * (v - x_max))
            .collect();
        let l = log_sum_exp(t.iter().copied());
        t.into_iter().map(|v| v - l).collect()
    }

    /// Moments of `p` given its log-probabilities and the values `x`.
    fn moments_of(&self, lp: &[f64], x: &[f64], beta: f64) -> Moments {
        // Centred on the maximum and scaled by beta: y = beta (x - x_max). The
        // differences of nearby values are exact, so a spread of one ulp in x is
        // not drowned by the rounding of a mean (Var(beta x) computed as
        // beta^2 Var(x) would be, at beta ~ 1e16).
        let x_max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let c = if beta > 0.0 { beta } else { 1.0 };
        let mut kl = 0.0;
        let (mut ma, mut my) = (0.0, 0.0);
        for ((&l, &lb), (&a, &v)) in lp.iter().zip(&self.lb).zip(self.a.iter().zip(x)) {
            let p = l.exp();
            if p == 0.0 {
                continue;
            }
            kl += p * (l - lb);
            ma += p * a;
            my += p * c * (v - x_max);
        }
        let (mut va, mut vy, mut cay) = (0.0, 0.0, 0.0);
        for (&l, (&a, &v)) in lp.iter().zip(self.a.iter().zip(x)) {
            let p = l.exp();
            if p == 0.0 {
                continue;
            }
            let (da, dy) = (a - ma, c * (v - x_max) - my);
            va += p * da * da;
            vy += p * dy * dy;
            cay += p * da * dy;
        }
        let schur = if vy > 0.0 {
            (va - cay * cay / vy).max(0.0)
        } else {
            va
        };
        Moments {
            kl: kl.max(0.0),
            mean_a: ma,
            var_bx: if beta > 0.0 { vy } else { 0.0 },
            var_a: va,
            cov_ax: cay / c,
            var_x: vy / (c * c),
            schur,
        }
    }

    /// The greedy limit for the values `x`: the base restricted to the maximisers.
    fn greedy_log_p(&self, x: &[f64]) -> Vec<f64> {
        let x_max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lse = log_sum_exp(
            self.lb
                .iter()
                .zip(x)
                .filter(|(_, v)| **v == x_max)
                .map(|(l, _)| *l),
        );
        self.lb
            .iter()
            .zip(x)
            .map(|(l, v)| {
                if *v == x_max {
                    l - lse
                } else {
                    f64::NEG_INFINITY
                }
            })
            .collect()
    }

    /// Solves the inner REPS problem (base `b`, values `x`) for `KL = epsilon`,
    /// starting from `s0` when given.
    fn inner(&self, x: &[f64], epsilon: f64, s0: Option<f64>) -> Result<Inner> {
        let x_max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let x_min = x.iter().copied().fold(f64::INFINITY, f64::min);
        let max_kl = -log_sum_exp(
            self.lb
                .iter()
                .zip(x)
                .filter(|(_, v)| **v == x_max)
                .map(|(l, _)| *l),
        );
        if epsilon >= max_kl || x_max == x_min {
            let lp = self.greedy_log_p(x);
            return Ok(Inner {
                s: None,
                m: self.moments_of(&lp, x, 0.0),
                iterations: 0,
            });
        }
        let ln_range = (x_max - x_min).ln();
        let (s_min, s_max) = (ln_range - 600.0, ln_range + 600.0);
        let s_init = s0.filter(|s| s.is_finite()).unwrap_or_else(|| {
            // KL ≈ Var_b(X) / (2 eta^2) for large eta.
            let mb: f64 = self.lb.iter().zip(x).map(|(l, v)| l.exp() * v).sum();
            let vb: f64 = self
                .lb
                .iter()
                .zip(x)
                .map(|(l, v)| l.exp() * (v - mb) * (v - mb))
                .sum();
            0.5 * (vb / (2.0 * epsilon)).ln()
        });
        let mut s = if s_init.is_finite() {
            s_init.clamp(s_min, s_max)
        } else {
            ln_range
        };
        let tol = KL_TOL * epsilon;
        let mut bracket = NewtonBracket::new();
        let mut best: Option<(f64, f64, Moments)> = None;
        for it in 1..=MAX_ITER {
            let beta = (-s).exp();
            let lp = self.log_p(x, beta);
            let m = self.moments_of(&lp, x, beta);
            let phi = epsilon - m.kl;
            if best.is_none_or(|(e, _, _)| phi.abs() < e) {
                best = Some((phi.abs(), s, m));
            }
            if phi.abs() <= tol {
                return Ok(Inner {
                    s: Some(s),
                    m,
                    iterations: it,
                });
            }
            let Some(mut next) = bracket.next(s, phi, m.var_bx) else {
                break;
            };
            if next <= s_min {
                if s == s_min {
                    // KL < epsilon even at the smallest temperature: the greedy limit.
                    let lp = self.greedy_log_p(x);
                    return Ok(Inner {
                        s: None,
                        m: self.moments_of(&lp, x, 0.0),
                        iterations: it,
                    });
                }
                next = s_min;
            }
            if next >= s_max {
                if s == s_max {
                    return Err(Error::param(format!(
                        "the KL bound epsilon = {epsilon:e} is too small to be resolved for \
                         these rewards; use a larger epsilon"
                    )));
                }
                next = s_max;
            }
            s = next;
        }
        let (err, s, m) = best.expect("at least one iteration");
        // The bracket reached floating-point resolution first (a KL that rounding
        // cannot resolve to KL_TOL): accept the best iterate within 1e-6 epsilon.
        if err <= LOOSE_KL_TOL * epsilon {
            return Ok(Inner {
                s: Some(s),
                m,
                iterations: MAX_ITER,
            });
        }
        Err(Error::numerical(format!(
            "the HiREPS dual (inner REPS problem) did not converge for epsilon = {}: \
             |KL - epsilon| = {err:e}; use an epsilon nearer the default",
            crate::error::number(epsilon)
        )))
    }

    /// The dual `g(eta, xi)` in reward units, for the bounds `epsilon` and `kappa`.
    pub fn value(&self, eta: f64, xi: f64, epsilon: f64, kappa: f64) -> f64 {
        // g = eta eps + xi kappa + r_max + eta ln sum b exp((r - r_max + xi a) / eta).
        let (etan, xin) = (eta / self.scale, xi / self.scale);
        let x = self.x(xin);
        let l = log_sum_exp(self.lb.iter().zip(&x).map(|(l, v)| l + v / etan));
        eta * epsilon + xi * kappa + self.r_max + eta * l
    }

    /// The gradient `(dg/deta, dg/dxi) = (epsilon - KL, kappa - H)`.
    pub fn gradient(&self, eta: f64, xi: f64, epsilon: f64, kappa: f64) -> [f64; 2] {
        let m = self.moments(eta, xi);
        [epsilon - m.kl, kappa + m.mean_a]
    }

    /// The Hessian of `g` in reward units (see the module documentation).
    pub fn hessian(&self, eta: f64, xi: f64) -> [[f64; 2]; 2] {
        let m = self.moments(eta, xi);
        // Normalised moments: Var(X_n) with X_n = X / scale.
        let s = self.scale;
        let var_x = m.var_x * s * s;
        let cov = m.cov_ax * s;
        let h_ee = var_x / eta.powi(3);
        let h_ex = -cov / (eta * eta);
        let h_xx = m.var_a / eta;
        [[h_ee, h_ex], [h_ex, h_xx]]
    }

    fn moments(&self, eta: f64, xi: f64) -> Moments {
        let x = self.x(xi / self.scale);
        let beta = self.scale / eta;
        let lp = self.log_p(&x, beta);
        self.moments_of(&lp, &x, beta)
    }

    /// `KL(p || b)` at `(eta, xi)` (reward units).
    pub fn kl(&self, eta: f64, xi: f64) -> f64 {
        self.moments(eta, xi).kl
    }

    /// `H(p) = -sum_j p_j a_j` at `(eta, xi)` (reward units).
    pub fn entropy(&self, eta: f64, xi: f64) -> f64 {
        -self.moments(eta, xi).mean_a
    }

    /// The probabilities `p_j` at `(eta, xi)` (reward units), one per input item.
    pub fn weights(&self, eta: f64, xi: f64) -> Vec<f64> {
        let x = self.x(xi / self.scale);
        let lp = self.log_p(&x, self.scale / eta);
        self.expand(&lp)
    }

    fn expand(&self, lp: &[f64]) -> Vec<f64> {
        let mut w = vec![0.0; self.len];
        let mut total = 0.0;
        for (&j, &l) in self.index.iter().zip(lp) {
            w[j] = l.exp();
            total += w[j];
        }
        if total > 0.0 {
            for v in &mut w {
                *v /= total;
            }
        }
        w
    }

    /// Minimises the dual for the KL bound `epsilon > 0` and, when given, the
    /// entropy bound `kappa >= 0` (see the module documentation for the regimes).
    pub fn solve(&self, epsilon: f64, kappa: Option<f64>) -> Result<HiRepsSolution> {
        check_kl_bound(epsilon)?;
        if let Some(k) = kappa
            && !(k.is_finite() && k >= 0.0)
        {
            return Err(Error::param(format!(
                "the entropy bound kappa must be a finite number >= 0, got {k}"
            )));
        }
        let base_entropy = self.base_entropy();
        let x0 = self.x(0.0);
        let at0 = self.inner(&x0, epsilon, None)?;
        let h0 = -at0.m.mean_a;
        // The REPS update on the items (xi = 0) under the entropy bound `bound`.
        let inactive = |bound: Option<f64>| {
            let counts = (at0.iterations, 0);
            self.finish(
                0.0,
                &x0,
                at0,
                bound,
                EntropyRegime::Inactive,
                counts,
                base_entropy,
            )
        };
        let Some(kappa) = kappa else {
            return Ok(inactive(None));
        };
        let tol_h = H_TOL * kappa.max(1e-3);
        if h0 <= kappa + tol_h {
            return Ok(inactive(Some(kappa)));
        }
        // The least reachable entropy: the limit xi -> inf (values a only).
        let h_inf = -self.inner(&self.a, epsilon, None)?.m.mean_a;
        let (target, regime) = if kappa > h_inf + tol_h {
            (kappa, EntropyRegime::Active)
        } else {
            (h_inf + RELAX * (h0 - h_inf), EntropyRegime::Relaxed)
        };
        let tol_h = H_TOL * target.max(1e-3);
        let mut path = Path {
            dual: self,
            epsilon,
            s_prev: at0.s,
            iterations: at0.iterations,
            outer: 0,
        };
        let bounded = |xi: f64, x: &[f64], inn: Inner, path: &Path| {
            let counts = (path.iterations, path.outer);
            self.finish(xi, x, inn, Some(target), regime, counts, base_entropy)
        };
        // Bracket: H(lo) > target > H(hi).
        let (mut lo, mut hi) = (0.0f64, f64::NAN);
        let mut xi = 1.0;
        let mut cur: Option<(f64, Inner)> = None;
        for _ in 0..400 {
            let (x, inn, h) = path.at(xi)?;
            if (h - target).abs() <= tol_h {
                return Ok(bounded(xi, &x, inn, &path));
            }
            if h > target {
                lo = xi;
                xi *= 4.0;
                if xi > 1e250 {
                    break;
                }
            } else {
                hi = xi;
                cur = Some((xi, inn));
                break;
            }
        }
        let Some((mut xi_c, mut inn_c)) = cur else {
            return Err(Error::numerical(format!(
                "the HiREPS dual could not bracket the entropy bound {target:e} \
                 (H(0) = {h0:e}, H_inf = {h_inf:e})"
            )));
        };
        // The feasible end of the bracket (H < target), kept as the fallback.
        let mut feasible = (hi, inn_c);
        let mut last_step = f64::INFINITY;
        for _ in 0..MAX_ITER {
            let h = -inn_c.m.mean_a;
            let psi = h - target;
            // dH/dxi in normalised units.
            let dh = match inn_c.s {
                Some(s) => -inn_c.m.schur / s.exp(),
                None => f64::NAN,
            };
            let newton = xi_c - psi / dh;
            let mid = if lo > 0.0 && hi / lo > 4.0 {
                (lo * hi).sqrt()
            } else {
                0.5 * (lo + hi)
            };
            let slow = (newton - xi_c).abs() > 0.5 * last_step.abs();
            let next = if newton.is_finite() && newton > lo && newton < hi && !slow {
                newton
            } else {
                mid
            };
            if hi - lo <= 4.0 * f64::EPSILON * hi {
                break;
            }
            last_step = next - xi_c;
            xi_c = next;
            let (x, inn, h) = path.at(xi_c)?;
            inn_c = inn;
            if (h - target).abs() <= tol_h {
                return Ok(bounded(xi_c, &x, inn_c, &path));
            }
            if h > target {
                lo = xi_c;
            } else {
                hi = xi_c;
                feasible = (xi_c, inn_c);
            }
        }
        // Not resolved to the tolerance: return the feasible end of the bracket
        // (KL = epsilon, H < target).
        let (xi_f, inn_f) = feasible;
        Ok(bounded(xi_f, &self.x(xi_f), inn_f, &path))
    }

    #[allow(clippy::too_many_arguments)]
    fn finish(
        &self,
        xi: f64,
        x: &[f64],
        inn: Inner,
        bound: Option<f64>,
        entropy_regime: EntropyRegime,
        (iterations, outer): (usize, usize),
        base_entropy: f64,
    ) -> HiRepsSolution {
        let (lp, eta, regime) = match inn.s {
            Some(s) => (self.log_p(x, (-s).exp()), s.exp(), RepsRegime::Solved),
            None => (self.greedy_log_p(x), 0.0, RepsRegime::Greedy),
        };
        HiRepsSolution {
            eta: eta * self.scale,
            xi: xi * self.scale,
            weights: self.expand(&lp),
            kl: inn.m.kl,
            entropy: -inn.m.mean_a,
            base_entropy,
            entropy_bound: bound,
            regime,
            entropy_regime,
            iterations,
            outer_iterations: outer,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toy() -> HiRepsDual {
        let lb = [-1.0, -2.0, -0.5, -1.5, f64::NEG_INFINITY, -0.7];
        let r = [1.0, -2.0, 0.5, 3.0, 9.0, 2.9];
        let a = [-0.1, -1.2, -0.7, -0.05, 0.0, -2.0];
        HiRepsDual::new(&lb, &r, &a).unwrap()
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let d = toy();
        let (eps, kappa) = (0.3, 0.4);
        for (eta, xi) in [(0.5, 0.0), (1.0, 0.7), (3.0, 2.0)] {
            let g = d.gradient(eta, xi, eps, kappa);
            let h = d.hessian(eta, xi);
            let (he, hx) = (1e-6 * eta, 1e-6);
            let fe = (d.value(eta + he, xi, eps, kappa) - d.value(eta - he, xi, eps, kappa))
                / (2.0 * he);
            let fx = (d.value(eta, xi + hx, eps, kappa) - d.value(eta, xi - hx, eps, kappa))
                / (2.0 * hx);
            assert!((fe - g[0]).abs() < 1e-6, "{fe} {}", g[0]);
            assert!((fx - g[1]).abs() < 1e-6, "{fx} {}", g[1]);
            let ge = d.gradient(eta + he, xi, eps, kappa);
            let gm = d.gradient(eta - he, xi, eps, kappa);
            let gx = d.gradient(eta, xi + hx, eps, kappa);
            let gy = d.gradient(eta, xi - hx, eps, kappa);
            let tol = |v: f64| 1e-5 * (1.0 + v.abs());
            assert!(((ge[0] - gm[0]) / (2.0 * he) - h[0][0]).abs() < tol(h[0][0]));
            assert!(((ge[1] - gm[1]) / (2.0 * he) - h[1][0]).abs() < tol(h[1][0]));
            assert!(((gx[0] - gy[0]) / (2.0 * hx) - h[0][1]).abs() < tol(h[0][1]));
            assert!(((gx[1] - gy[1]) / (2.0 * hx) - h[1][1]).abs() < tol(h[1][1]));
        }
    }

    #[test]
    fn excluded_items_get_zero_weight() {
        let d = toy();
        let s = d.solve(0.2, Some(0.3)).unwrap();
        assert_eq!(s.weights[4], 0.0);
        assert!((s.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn values_one_ulp_apart_are_resolved() {
        // From a ladips run on CEC 2013 P3 (inner problem at some xi > 0): the
        // maximum of X has a tiny base and lies one ulp above eleven values near
        // -2/3 that hold most of the base, so KL(eta) is flat at 0.26 until
        // eta ~ 1e-18 and then jumps. Var(beta X) computed as beta^2 Var(X) was
        // rounding noise there, and Newton crawled for 200 iterations.
        let top = -0.6666666666666665;
        let tie = -0.6666666666666666;
        assert_eq!(top - tie, 2f64.powi(-53));
        let mut lb = vec![-53.377, -51.707, -53.213];
        let mut x = vec![top, -0.978, -0.998];
        lb.extend([-2.5649; 11]);
        x.extend([tie; 11]);
        lb.extend([-2.5649, -2.5649, -50.866, -53.318]);
        x.extend([-1.0, -1.0, -1.634, -1.666]);
        let a = vec![0.0; x.len()];
        let d = HiRepsDual::new(&lb, &x, &a).unwrap();
        // The values as the inner problem sees them at xi > 0 (not normalised).
        let inner = d.inner(&x, 0.5, None).unwrap();
        assert!((inner.m.kl - 0.5).abs() < 1e-9, "{}", inner.m.kl);
        assert!(inner.iterations < 60, "{}", inner.iterations);
    }
}

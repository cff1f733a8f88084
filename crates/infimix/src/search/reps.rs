//! The REPS dual and weights (thesis section 3.1; Peters, Mülling and Altün,
//! "Relative Entropy Policy Search", AAAI 2010), and the weighted Gaussian fit
//! of section 3.1.3.
//!
//! # The problem (thesis 3.1.1)
//!
//! REPS maximises the expected reward of the new search distribution `pi`
//! subject to a bound on its KL divergence from the old one, `q`:
//!
//! ```text
//! max_pi  int pi(theta) R(theta) dtheta
//! s.t.    KL(pi || q) <= epsilon,   int pi = 1,
//! ```
//!
//! whose solution is `pi(theta) ∝ q(theta) exp(R(theta) / eta)`. With `N`
//! samples `theta_i ~ q` the new distribution is the weighted sample with
//! weights `p_i ∝ exp(R_i / eta)`.
//!
//! # The dual (thesis 3.1.2)
//!
//! The temperature `eta > 0` minimises the sample dual
//!
//! ```text
//! g(eta) = eta epsilon + eta ln( (1/N) sum_i exp(R_i / eta) ).
//! ```
//!
//! With `p_i = exp(R_i/eta) / sum_j exp(R_j/eta)` its derivatives are
//!
//! ```text
//! g'(eta)  = epsilon - KL(p || u),          KL(p || u) = sum_i p_i ln(N p_i),
//! g''(eta) = Var_p(R) / eta^3  >= 0,
//! ```
//!
//! (the first because `KL = E_p[R]/eta - ln((1/N) sum_j exp(R_j/eta))`, the second
//! from `d KL / d(1/eta) = (1/eta) Var_p(R)`), so `g` is convex and its
//! minimiser is the temperature at which the KL divergence of the weights from
//! the uniform weights `u` equals `epsilon`. `KL(eta)` decreases from
//! `ln(N / M)` (as `eta -> 0`, all mass uniformly on the `M` maximal rewards) to
//! `0` (as `eta -> inf`). [`RepsDual::solve`] finds the root of
//! `phi(s) = g'(e^s) = epsilon - KL(e^s)` in `s = ln eta` by Newton's method with
//! `phi'(s) = eta g''(eta) = Var_p(R / eta)`, safeguarded by a bracket
//! `[s_lo, s_hi]` with `phi(s_lo) < 0 < phi(s_hi)`: a Newton step that leaves the
//! bracket (or is not finite) is replaced by bisection. It stops when
//! `|KL - epsilon| <= 1e-9 epsilon` ([`KL_TOLERANCE`]), typically within 5 to
//! 15 iterations. Should the bracket shrink to floating-point resolution first
//! (a KL that rounding cannot resolve to that accuracy), the best iterate is
//! returned if it is within `1e-6 epsilon`, and an [`Error::Numerical`]
//! otherwise.
//!
//! # Numerics
//!
//! Rewards are shifted by their maximum and divided by their range,
//! `r_i = (R_i - max R) / (max R - min R) ∈ [-1, 0]`, and the solver works with
//! the normalised temperature `eta / (max R - min R)`. Every exponential is
//! `exp(r_i / eta) <= 1` (max-shifted log-sum-exp; `exp(R/eta)` is never formed),
//! and the mean `(1/N) sum_i exp(r_i/eta)` is accumulated as
//! `1 + mean(expm1(r_i/eta))` and logged with `ln_1p`, so that the small-KL
//! regime (large `eta`) keeps its relative accuracy. Shifting the rewards by a
//! constant does not change the weights; scaling them by `c > 0` multiplies
//! `eta` by `c` and does not change the weights (both up to rounding).
//!
//! # Degenerate cases
//!
//! When `epsilon >= ln(N / M)` — in particular for a single sample (`N = 1`) and
//! for rewards that are all equal (`M = N`) — no finite `eta` reaches the bound:
//! `g'(eta) = epsilon - KL(eta) > 0` for every `eta > 0`, so the dual is
//! minimised in the limit `eta -> 0+`. The solution is that limit: uniform
//! weights `1/M` on the maximal rewards, zero on the others, `eta = 0`, and
//! `KL = ln(N / M)` (so `0` for one sample or equal rewards). Its
//! [`RepsSolution::regime`] is [`RepsRegime::Greedy`]. A reported `eta = 0` is
//! a sentinel for that limit: use [`RepsSolution::log_weights`], never
//! `exp(R / eta)`.

use crate::error::{Error, Result, check_finite};
use crate::linalg::Cholesky;

/// Relative tolerance of the dual solution: `|KL - epsilon| <= KL_TOLERANCE * epsilon`.
pub const KL_TOLERANCE: f64 = 1e-9;

/// The most Newton (or bisection) iterations [`RepsDual::solve`] takes.
pub const MAX_DUAL_ITERATIONS: usize = 200;

/// Bounds of the normalised log-temperature `s = ln(eta / (max R - min R))`
/// searched by the solver. `exp(-700)` is far below any temperature at which a
/// reward gap that is representable relative to the range still matters.
const S_MIN: f64 = -700.0;
const S_MAX: f64 = 700.0;
/// Bisection steps of [`RepsDual::solve_with_min_ess`] on `s = ln eta_n`: from
/// a bracket of width at most 1400 to about 1e-12.
const ESS_BISECTIONS: usize = 50;

/// How the dual was solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RepsRegime {
    /// A finite `eta > 0` with `KL = epsilon` (to [`KL_TOLERANCE`]).
    Solved,
    /// `epsilon >= ln(N / M)`, where `M` is the number of samples with the
    /// maximal reward (this includes `N = 1` and all-equal rewards): the limit
    /// `eta -> 0+`, all mass shared equally by the maximal rewards, `eta`
    /// reported as `0`, `KL = ln(N / M)`.
    Greedy,
}

/// The solution of the REPS dual for one batch of rewards.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RepsSolution {
    /// The temperature `eta` in reward units (the Lagrange multiplier of the
    /// KL bound). `0` in the [`RepsRegime::Greedy`] limit.
    pub eta: f64,
    /// The normalised weights `p_i = exp(R_i/eta) / sum_j exp(R_j/eta)`; they sum to 1.
    pub weights: Vec<f64>,
    /// `ln p_i` (`-inf` for samples with zero weight in the greedy limit).
    pub log_weights: Vec<f64>,
    /// `KL(p || u) = sum_i p_i ln(N p_i)`, the divergence of the weights from uniform.
    pub kl: f64,
    /// The effective sample size `(sum p)^2 / sum p^2 = 1 / sum p^2`, in `[1, N]`.
    pub ess: f64,
    /// The number of Newton (or bisection) iterations taken (0 in the greedy limit).
    pub iterations: usize,
    /// Which case the solution is in.
    pub regime: RepsRegime,
}

/// The sample REPS dual `g(eta) = eta epsilon + eta ln((1/N) sum_i exp(R_i/eta))`
/// (thesis eq. of section 3.1.2) for a fixed batch of rewards, with its
/// analytic derivatives. See the module documentation for the derivation.
#[derive(Debug, Clone, PartialEq)]
pub struct RepsDual {
    /// `R_i - max R` divided by the range (all in `[-1, 0]`), or all `0` when
    /// the rewards are equal.
    r: Vec<f64>,
    /// `max R`.
    r_max: f64,
    /// `max R - min R` (taken as 1 when all rewards are equal).
    scale: f64,
    /// The number of samples with the maximal reward.
    n_max: usize,
}

/// Statistics of the weights at one normalised temperature.
struct Moments {
    /// `ln((1/N) sum_i exp(r_i / eta))`.
    log_mean: f64,
    /// `E_p[r / eta]`.
    mean_scaled: f64,
    /// `Var_p(r / eta)`.
    var_scaled: f64,
}

impl RepsDual {
    /// Checks the rewards (at least one, all finite; the error names the first
    /// bad index) and prepares the shifted, scaled rewards.
    pub fn new(rewards: &[f64]) -> Result<Self> {
        if rewards.is_empty() {
            return Err(Error::input(
                "REPS needs at least one reward; the batch of rewards is empty",
            ));
        }
        check_finite("rewards", rewards)?;
        let r_max = rewards.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let r_min = rewards.iter().copied().fold(f64::INFINITY, f64::min);
        let range = reward_range(r_min, r_max)?;
        let (scale, r) = if range == 0.0 {
            (1.0, vec![0.0; rewards.len()])
        } else {
            (
                range,
                rewards.iter().map(|&v| (v - r_max) / range).collect(),
            )
        };
        let n_max = r.iter().filter(|&&v| v == 0.0).count();
        Ok(RepsDual {
            r,
            r_max,
            scale,
            n_max,
        })
    }

    /// The number of samples `N`.
    pub fn len(&self) -> usize {
        self.r.len()
    }

    /// Whether there are no samples (never true for a constructed dual).
    pub fn is_empty(&self) -> bool {
        self.r.is_empty()
    }

    /// The largest reachable KL divergence, `ln(N / M)`, with `M` the number of
    /// samples with the maximal reward (attained as `eta -> 0`).
    pub fn max_kl(&self) -> f64 {
        (self.r.len() as f64 / self.n_max as f64).ln()
    }

    /// Moments of the weights at the normalised temperature `eta_n = exp(s)`.
    fn moments(&self, s: f64) -> Moments {
        let beta = (-s).exp(); // 1 / eta_n, finite for s in [S_MIN, S_MAX]
        let n = self.r.len() as f64;
        // sum_i exp(beta r_i) with every term <= 1 (r_i <= 0): max-shifted.
        let mut sum_em1 = 0.0; // sum expm1(beta r_i)
        let mut sum_w = 0.0;
        let mut sum_wx = 0.0;
        for &ri in &self.r {
            let x = beta * ri;
            let em1 = x.exp_m1();
            sum_em1 += em1;
            let w = 1.0 + em1;
            sum_w += w;
            sum_wx += w * x;
        }
        let mean_scaled = sum_wx / sum_w;
        let mut var = 0.0;
        for &ri in &self.r {
            let x = beta * ri;
            let w = x.exp();
            var += w * (x - mean_scaled) * (x - mean_scaled);
        }
        Moments {
            log_mean: (sum_em1 / n).ln_1p(),
            mean_scaled,
            var_scaled: var / sum_w,
        }
    }

    /// `KL(p || u)` of the weights at the temperature `eta > 0` (reward units).
    pub fn kl(&self, eta: f64) -> f64 {
        self.kl_at(self.s_of(eta))
    }

    fn kl_at(&self, s: f64) -> f64 {
        let m = self.moments(s);
        (m.mean_scaled - m.log_mean).max(0.0)
    }

    /// `s = ln(eta / scale)`, clamped to the searched range.
    fn s_of(&self, eta: f64) -> f64 {
        (eta / self.scale).ln().clamp(S_MIN, S_MAX)
    }

    /// The dual `g(eta) = eta epsilon + eta ln((1/N) sum_i exp(R_i/eta))`, computed
    /// as `eta epsilon + max R + eta ln((1/N) sum_i exp((R_i - max R)/eta))`.
    pub fn value(&self, eta: f64, epsilon: f64) -> f64 {
        let m = self.moments(self.s_of(eta));
        eta * epsilon + self.r_max + eta * m.log_mean
    }

    /// `g'(eta) = epsilon - KL(p || u)`.
    pub fn gradient(&self, eta: f64, epsilon: f64) -> f64 {
        epsilon - self.kl(eta)
    }

    /// `g''(eta) = Var_p(R) / eta^3`.
    pub fn hessian(&self, eta: f64) -> f64 {
        // Var_p(R) / eta^3 = Var_p(R / eta) / eta.
        self.moments(self.s_of(eta)).var_scaled / eta
    }

    /// The normalised weights, log-weights, KL and ESS at normalised `s`.
    fn weights_at(&self, s: f64) -> (Vec<f64>, Vec<f64>, f64, f64) {
        let beta = (-s).exp();
        let m = self.moments(s);
        let ln_sum = m.log_mean + (self.r.len() as f64).ln();
        let log_w: Vec<f64> = self.r.iter().map(|&ri| beta * ri - ln_sum).collect();
        let w: Vec<f64> = log_w.iter().map(|&l| l.exp()).collect();
        let total: f64 = w.iter().sum();
        // Renormalise so that the weights sum to 1 to rounding.
        let w: Vec<f64> = w.iter().map(|&v| v / total).collect();
        let log_w: Vec<f64> = log_w.iter().map(|&l| l - total.ln()).collect();
        let kl = (m.mean_scaled - m.log_mean).max(0.0);
        let ess = 1.0 / w.iter().map(|v| v * v).sum::<f64>();
        (w, log_w, kl, ess)
    }

    /// The greedy limit `eta -> 0+`: weight `1/M` on each maximal reward.
    fn greedy(&self) -> RepsSolution {
        let m = self.n_max as f64;
        let weights: Vec<f64> = self
            .r
            .iter()
            .map(|&ri| if ri == 0.0 { 1.0 / m } else { 0.0 })
            .collect();
        let log_weights = weights
            .iter()
            .map(|&w| if w > 0.0 { w.ln() } else { f64::NEG_INFINITY })
            .collect();
        RepsSolution {
            eta: 0.0,
            weights,
            log_weights,
            kl: self.max_kl(),
            ess: m,
            iterations: 0,
            regime: RepsRegime::Greedy,
        }
    }

    /// Minimises the dual for the KL bound `epsilon > 0` (finite): returns the
    /// temperature with `KL(p || u) = epsilon` and its weights, or the greedy
    /// limit when `epsilon >= ln(N / M)` (see the module documentation).
    pub fn solve(&self, epsilon: f64) -> Result<RepsSolution> {
        check_kl_bound(epsilon)?;
        if epsilon >= self.max_kl() {
            return Ok(self.greedy());
        }
        let tol = KL_TOLERANCE * epsilon;
        // Initial guess from the small-KL expansion KL ≈ Var_u(r) / (2 eta^2).
        let n = self.r.len() as f64;
        let mean_u = self.r.iter().sum::<f64>() / n;
        let var_u = self
            .r
            .iter()
            .map(|v| (v - mean_u) * (v - mean_u))
            .sum::<f64>()
            / n;
        let mut s = (0.5 * (var_u / (2.0 * epsilon)).ln()).clamp(S_MIN, S_MAX);
        if !s.is_finite() {
            s = 0.0;
        }
        let mut bracket = NewtonBracket::new();
        let mut best: Option<(f64, f64)> = None; // (|KL - eps|, s)
        for it in 1..=MAX_DUAL_ITERATIONS {
            let m = self.moments(s);
            let kl = (m.mean_scaled - m.log_mean).max(0.0);
            let phi = epsilon - kl;
            let err = phi.abs();
            if best.is_none_or(|(e, _)| err < e) {
                best = Some((err, s));
            }
            if err <= tol {
                return Ok(self.solution_at(s, it));
            }
            // Newton step on phi(s) = epsilon - KL(e^s), phi'(s) = Var_p(r / eta).
            let Some(mut next) = bracket.next(s, phi, m.var_scaled) else {
                break;
            };
            if next < S_MIN {
                if s == S_MIN {
                    // Even at the smallest temperature KL < epsilon: epsilon is
                    // within rounding of ln(N / M); the greedy limit is the answer.
                    return Ok(self.greedy());
                }
                next = S_MIN;
            }
            if next > S_MAX {
                if s == S_MAX {
                    return Err(Error::param(format!(
                        "the KL bound epsilon = {epsilon:e} is too small to be resolved \
                         for these rewards (KL at the largest temperature is {kl:e}); \
                         use a larger epsilon"
                    )));
                }
                next = S_MAX;
            }
            s = next;
        }
        let (err, s) = best.expect("at least one iteration");
        if err <= 1e3 * tol.max(f64::EPSILON * epsilon) {
            return Ok(self.solution_at(s, MAX_DUAL_ITERATIONS));
        }
        Err(Error::numerical(format!(
            "the REPS dual did not converge for epsilon = {}: |KL - epsilon| = {err:e} \
             after {MAX_DUAL_ITERATIONS} iterations; a KL bound this small or large cannot be \
             met, use an epsilon nearer the default",
            crate::error::number(epsilon)
        )))
    }

    /// The effective sample size `(sum_i w_i)^2 / sum_i w_i^2` of the weights
    /// `w_i = exp(r_i / eta_n)` at `eta_n = exp(s)`; it grows with `s`.
    fn ess_at(&self, s: f64) -> f64 {
        let beta = (-s).exp();
        let (mut sum_w, mut sum_w2) = (0.0, 0.0);
        for &ri in &self.r {
            let w = (beta * ri).exp();
            sum_w += w;
            sum_w2 += w * w;
        }
        sum_w * sum_w / sum_w2
    }

    /// [`RepsDual::solve`] with a floor on the effective sample size: when the
    /// KL bound `epsilon` leaves an ESS below `min_ess`, the temperature is
    /// raised (the KL bound lowered) until the ESS is `min_ess`, by bisection
    /// on `ln eta` (the ESS grows with eta: `d ln ESS / d(1/eta) = 2 (E_p[R] -
    /// E_{p^2}[R]) <= 0`, with `p^2` the weights squared and renormalised). A
    /// floor above `N` is taken as `N`.
    pub fn solve_with_min_ess(&self, epsilon: f64, min_ess: f64) -> Result<RepsSolution> {
        let sol = self.solve(epsilon)?;
        if sol.ess >= min_ess {
            return Ok(sol);
        }
        let target = min_ess.min(self.r.len() as f64);
        // ess_at(lo) < target <= ess_at(hi).
        let mut lo = if sol.eta > 0.0 {
            self.s_of(sol.eta)
        } else {
            S_MIN
        };
        let mut hi = S_MAX;
        for _ in 0..ESS_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if self.ess_at(mid) >= target {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Ok(self.solution_at(hi, ESS_BISECTIONS))
    }

    fn solution_at(&self, s: f64, iterations: usize) -> RepsSolution {
        let (weights, log_weights, kl, ess) = self.weights_at(s);
        RepsSolution {
            eta: s.exp() * self.scale,
            weights,
            log_weights,
            kl,
            ess,
            iterations,
            regime: RepsRegime::Solved,
        }
    }
}

/// Solves the REPS dual (thesis section 3.1.2) for a batch of rewards
/// (maximised) and the KL bound `epsilon`: the shorthand for
/// `RepsDual::new(rewards)?.solve(epsilon)`.
///
/// Errors: empty rewards or a NaN/inf reward (naming its index) is
/// [`Error::InvalidInput`]; `epsilon <= 0` or non-finite is
/// [`Error::InvalidParameter`].
pub fn solve_reps(rewards: &[f64], epsilon: f64) -> Result<RepsSolution> {
    check_kl_bound(epsilon)?;
    RepsDual::new(rewards)?.solve(epsilon)
}

/// The error unless the KL bound `epsilon` of a dual is finite and `> 0`.
pub(crate) fn check_kl_bound(epsilon: f64) -> Result<()> {
    if epsilon.is_finite() && epsilon > 0.0 {
        Ok(())
    } else {
        Err(Error::param(format!(
            "the KL bound epsilon must be a positive finite number, got {epsilon}"
        )))
    }
}

/// `max R - min R`, or the error when that range overflows.
pub(crate) fn reward_range(r_min: f64, r_max: f64) -> Result<f64> {
    let range = r_max - r_min;
    if !range.is_finite() {
        return Err(Error::input(format!(
            "the rewards span [{r_min:e}, {r_max:e}], a range that overflows f64; \
             rescale the rewards"
        )));
    }
    Ok(range)
}

/// The safeguarded Newton iteration on the root of `phi(s) = epsilon - KL(e^s)`
/// in `s = ln eta` (`phi` increases with `s`) that the REPS and HiREPS duals
/// share: the bracket `[lo, hi]` with `phi(lo) < 0 < phi(hi)` seen so far and
/// the last step.
pub(crate) struct NewtonBracket {
    /// `phi(lo) < 0`: KL too large, eta too small.
    lo: f64,
    /// `phi(hi) > 0`: KL too small, eta too large.
    hi: f64,
    last_step: f64,
}

impl NewtonBracket {
    /// No bracket yet.
    pub(crate) fn new() -> Self {
        NewtonBracket {
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
            last_step: f64::INFINITY,
        }
    }

    /// The iterate after `s`, where `phi(s) = phi` and `phi'(s) = slope`: the
    /// Newton step, clamped to `[-8, 8]` (8 towards the root when it is not
    /// finite), replaced by bisection once the root is bracketed if it leaves
    /// the bracket or does not at least halve the previous step (as in
    /// Numerical Recipes' rtsafe, which stops Newton from ping-ponging across a
    /// bend of KL(s)). `None` when the bracket is at floating-point resolution.
    pub(crate) fn next(&mut self, s: f64, phi: f64, slope: f64) -> Option<f64> {
        if phi < 0.0 {
            self.lo = s;
        } else {
            self.hi = s;
        }
        let (lo, hi) = (self.lo, self.hi);
        let step = -phi / slope;
        let mut next = if step.is_finite() {
            s + step.clamp(-8.0, 8.0)
        } else if phi < 0.0 {
            s + 8.0
        } else {
            s - 8.0
        };
        if lo.is_finite() && hi.is_finite() {
            if hi - lo <= 4.0 * f64::EPSILON * hi.abs().max(lo.abs()).max(1.0) {
                return None;
            }
            let slow = (next - s).abs() > 0.5 * self.last_step.abs();
            if !(next > lo && next < hi) || slow {
                next = 0.5 * (lo + hi);
            }
        }
        self.last_step = next - s;
        Some(next)
    }
}

/// A Gaussian fitted to weighted samples.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GaussianFit {
    /// The weighted mean `mu = sum_i d_i x_i / sum_i d_i`.
    pub mean: Vec<f64>,
    /// The covariance, row-major `d x d`, positive definite (its Cholesky
    /// factorisation succeeded), including any ridge that was added.
    pub cov: Vec<f64>,
    /// The Cholesky factor of `cov`.
    pub chol: Cholesky,
    /// The multiple of the `ridge` argument that was added to the diagonal
    /// (0 when the weighted covariance was positive definite as it was).
    pub ridge_multiplier: f64,
    /// The effective sample size `(sum d)^2 / sum d^2` of the weights.
    pub ess: f64,
}

/// Weighted maximum-likelihood Gaussian of thesis section 3.1.3:
///
/// ```text
/// mu    = sum_i d_i x_i / sum_i d_i,
/// Sigma = sum_i d_i (x_i - mu)(x_i - mu)^T / Z,
/// Z     = ((sum_i d_i)^2 - sum_i d_i^2) / sum_i d_i   (unbiased normaliser).
/// ```
///
/// `points` holds `n` points of dimension `d` one after another (a `d x n`
/// column-major matrix); `weights` has length `n` (finite, `>= 0`, positive
/// sum; their scale does not matter).
///
/// Regularisation: when `Sigma` is not numerically positive definite (its
/// Cholesky factorisation fails: fewer effective points than dimensions,
/// collinear points, or all the weight on one point, where `Z = 0` and the
/// scatter is taken as zero), `diag(ridge)` is added, then `10 diag(ridge)`,
/// `100 diag(ridge)`, ... (up to `1e12 diag(ridge)`) until it is. `ridge` has
/// length `d`, entries `>= 0` and finite; a natural choice is a small multiple
/// of the squared widths of the search box, e.g. `(1e-12 * width_j)^2`. The
/// multiple used is reported in [`GaussianFit::ridge_multiplier`]. A zero ridge
/// makes a singular covariance an [`Error::Numerical`].
pub fn weighted_gaussian_fit(
    points: &[f64],
    d: usize,
    weights: &[f64],
    ridge: &[f64],
) -> Result<GaussianFit> {
    if d == 0 {
        return Err(Error::input("the dimension d must be at least 1"));
    }
    let n = weights.len();
    if n == 0 {
        return Err(Error::input("a Gaussian fit needs at least one point"));
    }
    if points.len() != n * d {
        return Err(Error::input(format!(
            "points hold {} values but {n} weights and dimension {d} need {}",
            points.len(),
            n * d
        )));
    }
    if ridge.len() != d {
        return Err(Error::input(format!(
            "the ridge has {} values, expected one per dimension ({d})",
            ridge.len()
        )));
    }
    check_finite("point coordinates", points)?;
    check_finite("weights", weights)?;
    check_finite("ridge values", ridge)?;
    if let Some(i) = weights.iter().position(|&w| w < 0.0) {
        return Err(Error::input(format!(
            "weights must be non-negative, but weight {i} is {}",
            weights[i]
        )));
    }
    if let Some(j) = ridge.iter().position(|&r| r < 0.0) {
        return Err(Error::input(format!(
            "ridge values must be non-negative, but ridge {j} is {}",
            ridge[j]
        )));
    }
    let w_max = weights.iter().copied().fold(0.0, f64::max);
    if w_max <= 0.0 {
        return Err(Error::input(
            "the weights sum to zero; at least one point needs a positive weight",
        ));
    }
    // Normalise by the largest weight first (no overflow), then to sum 1.
    let sum_scaled: f64 = weights.iter().map(|&w| w / w_max).sum();
    let p: Vec<f64> = weights.iter().map(|&w| w / w_max / sum_scaled).collect();
    let sum_p2: f64 = p.iter().map(|v| v * v).sum();
    let ess = 1.0 / sum_p2;
    // With sum p = 1, Z = 1 - sum p^2.
    let z = 1.0 - sum_p2;

    let mut mean = vec![0.0; d];
    for (i, &pi) in p.iter().enumerate() {
        if pi == 0.0 {
            continue;
        }
        for (m, &x) in mean.iter_mut().zip(&points[i * d..(i + 1) * d]) {
            *m += pi * x;
        }
    }
    let mut cov = vec![0.0; d * d];
    if z > 4.0 * f64::EPSILON {
        let mut diff = vec![0.0; d];
        for (i, &pi) in p.iter().enumerate() {
            if pi == 0.0 {
                continue;
            }
            for ((df, &x), &m) in diff.iter_mut().zip(&points[i * d..(i + 1) * d]).zip(&mean) {
                *df = x - m;
            }
            for a in 0..d {
                let pa = pi * diff[a];
                for b in 0..=a {
                    cov[a * d + b] += pa * diff[b];
                }
            }
        }
        for a in 0..d {
            for b in 0..=a {
                let v = cov[a * d + b] / z;
                cov[a * d + b] = v;
                cov[b * d + a] = v;
            }
        }
    }
    check_finite("fitted covariance entries", &cov)?;
    if let Ok(chol) = Cholesky::new(&cov, d) {
        return Ok(GaussianFit {
            mean,
            cov,
            chol,
            ridge_multiplier: 0.0,
            ess,
        });
    }
    let mut mult = 1.0;
    while mult <= 1e12 {
        let mut reg = cov.clone();
        for (j, &r) in ridge.iter().enumerate() {
            reg[j * d + j] += mult * r;
        }
        if let Ok(chol) = Cholesky::new(&reg, d) {
            return Ok(GaussianFit {
                mean,
                cov: reg,
                chol,
                ridge_multiplier: mult,
                ess,
            });
        }
        mult *= 10.0;
    }
    Err(Error::numerical(format!(
        "the weighted covariance of {n} points in dimension {d} (effective sample size \
         {ess:.3}) is singular and a ridge of up to 1e12 times the given ridge did not \
         make it positive definite; give a positive ridge"
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ess_floor_lowers_the_kl_bound_until_it_is_met() {
        // Heavy-tailed rewards: two samples far above the rest take the weight.
        let mut rewards: Vec<f64> = (0..200).map(|i| (i % 17) as f64 * 0.01).collect();
        rewards[3] = 50.0;
        rewards[150] = 49.0;
        let dual = RepsDual::new(&rewards).unwrap();
        let plain = dual.solve(1.5).unwrap();
        assert!(plain.ess < 20.0, "{}", plain.ess);
        let floored = dual.solve_with_min_ess(1.5, 50.0).unwrap();
        assert!((floored.ess - 50.0).abs() < 1e-6, "{}", floored.ess);
        assert!(floored.kl < plain.kl && floored.eta > plain.eta);
        // It is the temperature whose KL bound the plain solver would give.
        let same = dual.solve(floored.kl).unwrap();
        assert!((same.ess - 50.0).abs() < 1e-3, "{}", same.ess);
        // A floor already met changes nothing; one above N is taken as N.
        assert_eq!(dual.solve_with_min_ess(1.5, 1.0).unwrap(), plain);
        let all = dual.solve_with_min_ess(1.5, 500.0).unwrap();
        assert!((all.ess - 200.0).abs() < 1e-6, "{}", all.ess);
        // The greedy limit (epsilon beyond ln N / M) is floored too.
        let greedy = dual.solve_with_min_ess(100.0, 20.0).unwrap();
        assert!((greedy.ess - 20.0).abs() < 1e-6, "{}", greedy.ess);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let rewards = [1.0, -2.0, 0.5, 3.0, 2.9, -7.0];
        let dual = RepsDual::new(&rewards).unwrap();
        let eps = 0.3;
        for eta in [0.3, 1.0, 4.0] {
            let h = 1e-5 * eta;
            let fd = (dual.value(eta + h, eps) - dual.value(eta - h, eps)) / (2.0 * h);
            assert!((fd - dual.gradient(eta, eps)).abs() < 1e-6, "{fd}");
            let fd2 = (dual.gradient(eta + h, eps) - dual.gradient(eta - h, eps)) / (2.0 * h);
            assert!(
                (fd2 - dual.hessian(eta)).abs() < 1e-5 * (1.0 + fd2.abs()),
                "{fd2}"
            );
        }
    }

    #[test]
    fn direct_value_matches_shifted_value() {
        let rewards = [1.0, -2.0, 0.5, 3.0];
        let dual = RepsDual::new(&rewards).unwrap();
        let (eta, eps) = (1.7, 0.2);
        let direct =
            eta * eps + eta * (rewards.iter().map(|r| (r / eta).exp()).sum::<f64>() / 4.0).ln();
        assert!((dual.value(eta, eps) - direct).abs() < 1e-12);
    }
}

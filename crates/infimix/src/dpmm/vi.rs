//! Mean-field variational inference for the Dirichlet-process mixture of Gaussians
//! with a Normal-inverse-Wishart base measure, truncated stick-breaking
//! (Blei and Jordan 2006, "Variational inference for Dirichlet process mixtures",
//! Bayesian Analysis 1(1)), with real sample weights.
//!
//! **Model** (truncated at T components, Blei and Jordan section 3):
//!
//! ```text
//! alpha ~ Gamma(a, b)                      (or fixed)
//! v_k | alpha ~ Beta(1, alpha),  k < T,    v_T = 1
//! pi_k = v_k prod_{j<k} (1 - v_j)
//! (mu_k, Sigma_k) ~ NIW(mu_0, kappa_0, Psi_0, nu_0)
//! z_i | v ~ Categorical(pi),   x_i | z_i = k ~ N(mu_k, Sigma_k)
//! ```
//!
//! **Weights.** Point i's factor p(x_i, z_i | v, theta) is raised to the power w_i
//! (a real multiplicity, [`crate::niw`]). Under the mean-field family the optimal
//! q(z_i) of m copies of a point are all equal, so integer weight m gives exactly the
//! fit and the ELBO of m duplicated points.
//!
//! **Variational family.** q(alpha) q(v) q(theta) q(z) with q(v_k) = Beta(gamma_k1,
//! gamma_k2), q(mu_k, Sigma_k) = NIW(mu_k', kappa_k, Psi_k, nu_k) (the Normal-Wishart
//! of Bishop 2006, PRML 10.2, with W_k = Psi_k^{-1}), q(z_i) = Categorical(r_i.) and
//! q(alpha) = Gamma(s_1, s_2). With N_k = sum_i w_i r_ik, the weighted mean
//! x_bar_k and scatter S_k = sum_i w_i r_ik (x_i - x_bar_k)(x_i - x_bar_k)^T, the
//! coordinate updates are (Blei and Jordan eqs. 18-19 and section 4; Bishop
//! 10.58-10.67):
//!
//! ```text
//! gamma_k1 = 1 + N_k,   gamma_k2 = E[alpha] + sum_{j>k} N_j
//! q(theta_k) = the NIW posterior of the statistics (N_k, x_bar_k, S_k)
//! s_1 = a + T - 1,      s_2 = b - sum_{k<T} E[ln(1 - v_k)]
//! ln r_ik = E[ln pi_k] + E[ln N(x_i | mu_k, Sigma_k)] + const
//! E[ln pi_k] = E[ln v_k] + sum_{j<k} E[ln(1 - v_j)]
//! E[ln N(x | mu_k, Sigma_k)] = 1/2 E ln|Lambda_k| - d/2 ln(2 pi) - d / (2 kappa_k)
//!                              - nu_k / 2 (x - mu_k')^T Psi_k^{-1} (x - mu_k')
//! E ln|Lambda_k| = sum_{j=1..d} digamma((nu_k + 1 - j) / 2) + d ln 2 - ln|Psi_k|
//! ```
//!
//! **ELBO.** Computed exactly, with every constant, right after the update of q(z),
//! so it is a true lower bound on ln p(X) of the truncated, weighted model:
//!
//! ```text
//! L = sum_i w_i ln sum_k exp(rho_ik)                (likelihood + E ln p(z|v) + H[q(z)])
//!   + sum_{k<T} (E ln p(v_k | alpha) - E ln q(v_k))
//!   - sum_k KL(q(theta_k) || NIW_0) - KL(q(alpha) || Gamma(a, b))
//! ```
//!
//! where rho_ik = E\[ln pi_k\] + E\[ln N(x_i | theta_k)\] (the first line equals
//! sum_i w_i sum_k r_ik (rho_ik - ln r_ik) because r_i. is the softmax of rho_i.).
//! One iteration ([`ViState::step`]) updates q(theta), q(v), q(alpha) and then
//! q(z); each is an exact coordinate maximisation, so L never decreases.
//!
//! **Merge moves.** From an over-segmented start (T centres on fewer clusters)
//! coordinate ascent stops in local optima where a cluster is shared by several
//! components. [`ViState::merge_round`] proposes relabelling the components by
//! decreasing N_k and merging close pairs (closest first by the Bhattacharyya
//! distance of their expected Gaussians); a move is kept only if the ELBO after one
//! iteration from it exceeds the ELBO before it by more than the last plain
//! iteration gained (and than tol |L|), so the trace stays non-decreasing and moves
//! worth only rounding noise are refused. A move that falls short after one
//! iteration by less than [`MOVE_RETRY`] |L| is judged after a second one (at N =
//! 1e5 one Gaussian left in three overlapping components had its merges refused
//! at -1.1 and -3.8 nats after one iteration, and was merged with the second).
//!
//! **Fitted mixture.** Components with N_k <= `prune_fraction` W (default 1e-3 of
//! the total weight W) are left out; the others get weights E\[pi_k\] renormalised
//! over them, means mu_k' and covariances E\[Sigma_k\] = Psi_k / (nu_k - d - 1), in
//! order of decreasing E\[pi_k\]. Labels are each point's most responsible kept
//! component.
//!
//! **Stopping.** After iteration t >= 2 the coordinate ascent has converged when
//! |L_t - L_{t-1}| <= tol |L_t| (a relative change; `tol = 0` runs `max_iter`
//! iterations). [`fit_vi`] runs a merge round once the relative change is below
//! min(100 tol, 1e-3), after each round that accepted a move, and when converged;
//! it stops when converged and a merge round accepts nothing, or after `max_iter`
//! iterations (accepted moves count as iterations).
//!
//! **Initialisation** ([`ViInit`]): by default k-means++ seeding (Arthur and
//! Vassilvitskii 2007) of T centres, each drawn with probability proportional to
//! w_i D(x_i)^2, in the metric of Psi_0^{-1} (so that it does not depend on the
//! units of the coordinates), then Lloyd iterations with weighted centres, then hard
//! responsibilities to the nearest centre; components are numbered by decreasing
//! weight so that the biggest ones get the first sticks. The random draws are per
//! centre, not per point, so a point of integer weight m and m adjacent copies of it
//! start from the same responsibilities.
//!
//! **Parallelism.** q(z) and the weighted sums are computed with rayon over fixed
//! chunks of [`CHUNK`] points; each chunk is summed sequentially and the chunk
//! sums are reduced in chunk order, so results are bit-identical for any number of
//! threads.

use super::concentration::Concentration;
use super::mixture::Mixture;
use crate::error::{Error, Result};
use crate::linalg::{Cholesky, forward_solve_sq_norm};
use crate::niw::{NiwPosterior, NiwPrior, check_data};
use crate::special::{LN_2PI, digamma, ln_gamma, ln_mv_gamma, mv_digamma};
use rand::{Rng, RngExt};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Points per parallel work unit. Fixed, so that sums do not depend on the number
/// of threads.
pub const CHUNK: usize = 512;

/// A move whose first iteration leaves the ELBO below its target by less than
/// this fraction of |L| is given a second iteration before it is judged
/// ([`ViState::merge_round`]).
pub const MOVE_RETRY: f64 = 1e-4;

/// How the responsibilities start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViInit {
    /// k-means++ seeding of T centres (weighted, in the metric of Psi_0^{-1}),
    /// `lloyd_iters` weighted Lloyd iterations, then hard assignment to the nearest
    /// centre; components numbered by decreasing weight.
    KMeansPlusPlus {
        /// Lloyd iterations after the seeding (0: seeding only).
        lloyd_iters: usize,
    },
    /// Responsibilities drawn per point from a flat Dirichlet(1, ..., 1).
    Random,
    /// Given responsibilities, n x T row-major; each row is renormalised to sum 1
    /// (rows must be finite, >= 0 and not all zero).
    Responsibilities(Vec<f64>),
}

impl Default for ViInit {
    fn default() -> Self {
        ViInit::KMeansPlusPlus { lloyd_iters: 10 }
    }
}

/// Settings of variational inference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ViParams {
    /// The truncation level T >= 1 (number of components of q).
    pub truncation: usize,
    /// The maximum number of iterations (>= 1).
    pub max_iter: usize,
    /// Relative tolerance on the ELBO change: stop when
    /// |L_t - L_{t-1}| <= tol |L_t| (>= 0; 0 runs `max_iter` iterations).
    pub tol: f64,
    /// alpha fixed, or a Gamma(shape, rate) prior with q(alpha) = Gamma updated
    /// variationally; `initial` is E\[alpha\] for the first stick update.
    pub concentration: Concentration,
    /// How the responsibilities start.
    pub init: ViInit,
    /// Components with N_k <= `prune_fraction` W (W the total weight) are left out
    /// of the fitted mixture; in [0, 1).
    pub prune_fraction: f64,
    /// Merge proposals per round (0: plain coordinate ascent, no moves). See
    /// [`ViState::merge_round`].
    pub merge_trials: usize,
}

impl Default for ViParams {
    fn default() -> Self {
        ViParams {
            truncation: 20,
            max_iter: 200,
            tol: 1e-6,
            concentration: Concentration::default(),
            init: ViInit::default(),
            prune_fraction: 1e-3,
            merge_trials: 10,
        }
    }
}

impl ViParams {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        if self.truncation == 0 {
            return Err(Error::param(
                "the truncation level T must be at least 1 (e.g. 20, or 5 x the expected number of clusters)",
            ));
        }
        if self.max_iter == 0 {
            return Err(Error::param("max_iter must be at least 1"));
        }
        if !(self.tol >= 0.0 && self.tol.is_finite()) {
            return Err(Error::param(format!(
                "tol = {} must be a finite number >= 0",
                self.tol
            )));
        }
        if !(self.prune_fraction >= 0.0 && self.prune_fraction < 1.0) {
            return Err(Error::param(format!(
                "prune_fraction = {} must be in [0, 1)",
                self.prune_fraction
            )));
        }
        self.concentration.validate()
    }
}

/// What one iteration did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViStepStats {
    /// Iteration number, from 1.
    pub iter: usize,
    /// The ELBO after the iteration.
    pub elbo: f64,
    /// L_t - L_{t-1} (`None` on the first iteration).
    pub change: Option<f64>,
    /// E\[alpha\] under q (alpha itself when fixed).
    pub alpha: f64,
    /// Components with N_k > prune_fraction W.
    pub active: usize,
    /// Whether the stopping rule holds after this iteration.
    pub converged: bool,
    /// What preceded the coordinate updates of this iteration.
    pub kind: ViMove,
}

/// What an iteration started from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViMove {
    /// A plain coordinate-ascent iteration.
    Iteration,
    /// An accepted merge: the responsibilities of component `from` were added to
    /// those of `into` before the iteration.
    Merge {
        /// The component that kept the merged responsibilities.
        into: usize,
        /// The component emptied.
        from: usize,
    },
    /// An accepted relabelling of the components by decreasing N_k.
    Reorder,
}

/// The part of the state that a rejected move restores.
#[derive(Debug, Clone)]
struct Snapshot {
    resp: Vec<f64>,
    nk: Vec<f64>,
    sx: Vec<f64>,
    posteriors: Vec<NiwPosterior>,
    terms: Vec<ComponentTerms>,
    gamma1: Vec<f64>,
    gamma2: Vec<f64>,
    alpha_shape: f64,
    alpha_rate: f64,
    global_terms: f64,
    converged: bool,
}

/// Per component: what the update of q(z) needs.
#[derive(Debug, Clone)]
struct ComponentTerms {
    chol: Cholesky,
    /// E\[ln pi_k\] + 1/2 E ln|Lambda_k| - d/2 ln(2 pi) - d / (2 kappa_k).
    constant: f64,
    /// nu_k / 2.
    half_nu: f64,
}

/// Sums of one chunk of points.
struct ChunkSums {
    lse: f64,
    nk: Vec<f64>,
    sx: Vec<f64>,
}

/// The state of variational inference: data, weights, q(z), q(v), q(theta),
/// q(alpha) and the ELBO trace. A state machine: each [`step`](Self::step) is one
/// `&mut self` iteration.
#[derive(Debug, Clone)]
pub struct ViState {
    prior: NiwPrior,
    params: ViParams,
    d: usize,
    n: usize,
    t: usize,
    data: Vec<f64>,
    weights: Vec<f64>,
    total_weight: f64,
    /// r_ik, n x T row-major.
    resp: Vec<f64>,
    /// N_k = sum_i w_i r_ik.
    nk: Vec<f64>,
    /// sum_i w_i r_ik x_i, T x d.
    sx: Vec<f64>,
    posteriors: Vec<NiwPosterior>,
    terms: Vec<ComponentTerms>,
    /// q(v_k) = Beta(gamma1_k, gamma2_k), k < T - 1.
    gamma1: Vec<f64>,
    gamma2: Vec<f64>,
    /// q(alpha) = Gamma(shape, rate) (unused when alpha is fixed).
    alpha_shape: f64,
    alpha_rate: f64,
    /// The ELBO terms that do not involve q(z), from the last update.
    global_terms: f64,
    elbo: Vec<f64>,
    converged: bool,
}

impl ViState {
    /// A state for the points `data` (flat, n x d, point i at `data[i*d..(i+1)*d]`)
    /// with optional weights (finite, >= 0, not all zero), initialised as
    /// `params.init` says with draws from `rng`.
    pub fn new<R: Rng + ?Sized>(
        prior: NiwPrior,
        data: &[f64],
        weights: Option<&[f64]>,
        params: &ViParams,
        rng: &mut R,
    ) -> Result<Self> {
        params.validate()?;
        let d = prior.dim();
        let n = check_data(data, d, weights)?;
        let weights: Vec<f64> = weights.map_or_else(|| vec![1.0; n], |w| w.to_vec());
        let total_weight: f64 = weights.iter().sum();
        if !(total_weight > 0.0 && total_weight.is_finite()) {
            return Err(Error::input(format!(
                "the sample weights sum to {total_weight}; give finite weights with a positive sum"
            )));
        }
        let t = params.truncation;
        let resp = match &params.init {
            ViInit::KMeansPlusPlus { lloyd_iters } => {
                kmeans_pp_responsibilities(&prior, data, &weights, t, *lloyd_iters, rng)
            }
            ViInit::Random => random_responsibilities(n, t, rng),
            ViInit::Responsibilities(r) => given_responsibilities(r, n, t)?,
        };
        let empty = empty_posterior(&prior);
        let alpha0 = params.concentration.initial();
        let (alpha_shape, alpha_rate) = match params.concentration {
            Concentration::Fixed(a) => (a, 1.0),
            Concentration::GammaPrior { shape, .. } => {
                let s = shape + (t - 1) as f64;
                (s, s / alpha0)
            }
        };
        let mut st = ViState {
            d,
            n,
            t,
            data: data.to_vec(),
            weights,
            total_weight,
            resp,
            nk: vec![0.0; t],
            sx: vec![0.0; t * d],
            posteriors: vec![empty; t],
            terms: Vec::new(),
            gamma1: vec![1.0; t - 1],
            gamma2: vec![alpha0; t - 1],
            alpha_shape,
            alpha_rate,
            global_terms: 0.0,
            elbo: Vec::new(),
            converged: false,
            prior,
            params: params.clone(),
        };
        st.first_moments();
        Ok(st)
    }

    /// One iteration: q(theta), q(v), q(alpha) from the current q(z), then q(z),
    /// then the ELBO.
    pub fn step(&mut self) -> Result<ViStepStats> {
        self.step_after(ViMove::Iteration)
    }

    fn step_after(&mut self, kind: ViMove) -> Result<ViStepStats> {
        self.update_globals()?;
        let lse = self.update_responsibilities();
        let elbo = lse + self.global_terms;
        if !elbo.is_finite() {
            return Err(Error::numerical(format!(
                "the ELBO is {elbo} at iteration {}; check the data scale and the prior",
                self.elbo.len() + 1
            )));
        }
        let change = self.elbo.last().map(|prev| elbo - prev);
        self.converged = self.params.tol > 0.0
            && change.is_some_and(|c| c.abs() <= self.params.tol * elbo.abs());
        self.elbo.push(elbo);
        Ok(ViStepStats {
            iter: self.elbo.len(),
            elbo,
            change,
            alpha: self.expected_alpha(),
            active: self.active_components().len(),
            converged: self.converged,
            kind,
        })
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot {
            resp: self.resp.clone(),
            nk: self.nk.clone(),
            sx: self.sx.clone(),
            posteriors: self.posteriors.clone(),
            terms: self.terms.clone(),
            gamma1: self.gamma1.clone(),
            gamma2: self.gamma2.clone(),
            alpha_shape: self.alpha_shape,
            alpha_rate: self.alpha_rate,
            global_terms: self.global_terms,
            converged: self.converged,
        }
    }

    fn restore(&mut self, s: Snapshot) {
        self.resp = s.resp;
        self.nk = s.nk;
        self.sx = s.sx;
        self.posteriors = s.posteriors;
        self.terms = s.terms;
        self.gamma1 = s.gamma1;
        self.gamma2 = s.gamma2;
        self.alpha_shape = s.alpha_shape;
        self.alpha_rate = s.alpha_rate;
        self.global_terms = s.global_terms;
        self.converged = s.converged;
    }

    /// Applies `change` to the responsibilities, runs one iteration and keeps the
    /// result only if the ELBO increased by more than `min_gain`; otherwise
    /// restores the state. A move whose first iteration falls short by less than
    /// [`MOVE_RETRY`] |L| gets one more iteration and is judged on that one (the
    /// first is then a step of the proposal, not kept in the trace): a merged
    /// component needs an iteration or two to take its shape, and one Gaussian cut
    /// into three overlapping pieces is only left by merging two of them first,
    /// which one iteration can judge slightly worse.
    fn try_move(
        &mut self,
        kind: ViMove,
        min_gain: f64,
        change: impl FnOnce(&mut [f64], usize),
    ) -> Result<Option<ViStepStats>> {
        let Some(&before) = self.elbo.last() else {
            return Ok(None);
        };
        let len = self.elbo.len();
        let saved = self.snapshot();
        change(&mut self.resp, self.t);
        self.first_moments();
        let mut result = self.step_after(kind);
        if let Ok(st) = &result
            && st.elbo - before <= min_gain
            && st.elbo - before > -MOVE_RETRY * before.abs()
        {
            result = self.step_after(kind).map(|mut st| {
                // The first iteration was part of the proposal.
                self.elbo.remove(len);
                st.iter = len + 1;
                st.change = Some(st.elbo - before);
                st
            });
        }
        match result {
            Ok(st) if st.elbo - before > min_gain => Ok(Some(st)),
            // A move that lowers the ELBO, or breaks the numerics, is rejected.
            _ => {
                self.elbo.truncate(len);
                self.restore(saved);
                Ok(None)
            }
        }
    }

    /// One round of moves that coordinate ascent cannot make (Ueda et al. 2000,
    /// SMEM; Hughes and Sudderth 2013, merge moves for memoized VI), each kept only
    /// if the ELBO after one iteration from it is higher than before by more than
    /// max(the last change of the ELBO, tol |L|, 1e-12 |L|) (what a plain iteration
    /// would roughly have gained), so the ELBO trace stays non-decreasing:
    ///
    /// 1. relabel the active components by decreasing N_k, the others after them in
    ///    index order (the stick-breaking prior favours
    ///    big components on early sticks; Kurihara, Welling and Teh 2007);
    /// 2. up to `merge_trials` merges of pairs of active components, closest pairs
    ///    first by the Bhattacharyya distance of their expected Gaussians, a
    ///    component taking part in at most one accepted merge per round: the
    ///    responsibilities of the later stick are added to the earlier one's.
    ///
    /// Returns the accepted iterations (each also appended to the ELBO trace). Does
    /// nothing before the first [`step`](Self::step).
    pub fn merge_round(&mut self) -> Result<Vec<ViStepStats>> {
        let mut accepted = Vec::new();
        if self.elbo.is_empty() {
            return Ok(accepted);
        }
        let t = self.t;
        let len = self.elbo.len();
        let last = self.elbo[len - 1];
        let last_change = if len >= 2 {
            (last - self.elbo[len - 2]).max(0.0)
        } else {
            0.0
        };
        let min_gain = last_change
            .max(self.params.tol * last.abs())
            .max(1e-12 * last.abs());
        // Active components by decreasing N_k, then the others in index order.
        let mut order = self.active_components();
        order.sort_by(|&a, &b| self.nk[b].total_cmp(&self.nk[a]).then(a.cmp(&b)));
        let mut is_active = vec![false; t];
        for &k in &order {
            is_active[k] = true;
        }
        order.extend((0..t).filter(|&k| !is_active[k]));
        if order.iter().enumerate().any(|(r, &k)| r != k) {
            let perm = order.clone();
            let moved = self.try_move(ViMove::Reorder, min_gain, |resp, t| {
                let mut row = vec![0.0; t];
                for chunk in resp.chunks_exact_mut(t) {
                    for (r, &k) in perm.iter().enumerate() {
                        row[r] = chunk[k];
                    }
                    chunk.copy_from_slice(&row);
                }
            })?;
            accepted.extend(moved);
        }
        let mut pairs = self.merge_candidates()?;
        pairs.truncate(self.params.merge_trials);
        let mut touched = vec![false; t];
        for (into, from) in pairs {
            if self.elbo.len() >= self.params.max_iter {
                break;
            }
            if touched[into] || touched[from] {
                continue;
            }
            let moved = self.try_move(ViMove::Merge { into, from }, min_gain, |resp, t| {
                for chunk in resp.chunks_exact_mut(t) {
                    chunk[into] += chunk[from];
                    chunk[from] = 0.0;
                }
            })?;
            if let Some(st) = moved {
                touched[into] = true;
                touched[from] = true;
                accepted.push(st);
            }
        }
        Ok(accepted)
    }

    /// Pairs (into, from) of active components with into < from, by increasing
    /// Bhattacharyya distance of N(mu_k', E\[Sigma_k\]).
    fn merge_candidates(&self) -> Result<Vec<(usize, usize)>> {
        let mut active = self.active_components();
        active.sort_unstable();
        let d = self.d;
        let gauss: Vec<(Vec<f64>, nalgebra::DMatrix<f64>, f64)> = active
            .iter()
            .map(|&k| {
                let p = &self.posteriors[k];
                let cov = p.expected_covariance();
                let ld = Cholesky::from_matrix(&cov)?.log_det();
                Ok((p.mu_n.clone(), cov, ld))
            })
            .collect::<Result<_>>()?;
        let mut scored = Vec::new();
        let mut diff = vec![0.0; d];
        let mut work = vec![0.0; d];
        for a in 0..active.len() {
            for b in a + 1..active.len() {
                let (ma, ca, la) = &gauss[a];
                let (mb, cb, lb) = &gauss[b];
                let avg = (ca + cb) * 0.5;
                let chol = Cholesky::from_matrix(&avg)?;
                for j in 0..d {
                    diff[j] = ma[j] - mb[j];
                }
                let q = chol.inv_quad_form(&diff, &mut work);
                let db = 0.125 * q + 0.5 * (chol.log_det() - 0.5 * (la + lb));
                scored.push((db, active[a], active[b]));
            }
        }
        scored.sort_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
        Ok(scored.into_iter().map(|(_, a, b)| (a, b)).collect())
    }

    /// The number of points n.
    pub fn n(&self) -> usize {
        self.n
    }
    /// The dimension d.
    pub fn dim(&self) -> usize {
        self.d
    }
    /// The truncation level T.
    pub fn truncation(&self) -> usize {
        self.t
    }
    /// Iterations done.
    pub fn n_iter(&self) -> usize {
        self.elbo.len()
    }
    /// The ELBO after each iteration.
    pub fn elbo(&self) -> &[f64] {
        &self.elbo
    }
    /// Whether the stopping rule held after the last iteration.
    pub fn converged(&self) -> bool {
        self.converged
    }
    /// The responsibilities r_ik, n x T row-major.
    pub fn responsibilities(&self) -> &[f64] {
        &self.resp
    }
    /// N_k = sum_i w_i r_ik for k = 0..T.
    pub fn component_weights(&self) -> &[f64] {
        &self.nk
    }
    /// q(theta_k) = NIW(mu_k', kappa_k, Psi_k, nu_k), as of the last iteration
    /// (the prior before the first).
    pub fn posteriors(&self) -> &[NiwPosterior] {
        &self.posteriors
    }
    /// The parameters (gamma_k1, gamma_k2) of q(v_k) for k < T - 1.
    pub fn sticks(&self) -> (&[f64], &[f64]) {
        (&self.gamma1, &self.gamma2)
    }
    /// E\[alpha\] under q(alpha) (alpha itself when fixed).
    pub fn expected_alpha(&self) -> f64 {
        match self.params.concentration {
            Concentration::Fixed(a) => a,
            Concentration::GammaPrior { .. } => self.alpha_shape / self.alpha_rate,
        }
    }
    /// q(alpha) = Gamma(shape, rate), or `None` when alpha is fixed.
    pub fn alpha_posterior(&self) -> Option<(f64, f64)> {
        match self.params.concentration {
            Concentration::Fixed(_) => None,
            Concentration::GammaPrior { .. } => Some((self.alpha_shape, self.alpha_rate)),
        }
    }

    /// E\[pi_k\] = E\[v_k\] prod_{j<k} E\[1 - v_j\] (v independent under q), k = 0..T.
    pub fn expected_weights(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.t);
        let mut rest = 1.0;
        for k in 0..self.t {
            if k + 1 < self.t {
                let (a, b) = (self.gamma1[k], self.gamma2[k]);
                out.push(rest * a / (a + b));
                rest *= b / (a + b);
            } else {
                out.push(rest);
            }
        }
        out
    }

    /// The components kept in the fitted mixture: N_k > prune_fraction W (the
    /// largest one if none passes), ordered by decreasing E\[pi_k\] (ties by index).
    pub fn active_components(&self) -> Vec<usize> {
        let thr = self.params.prune_fraction * self.total_weight;
        let ew = self.expected_weights();
        let mut keep: Vec<usize> = (0..self.t).filter(|&k| self.nk[k] > thr).collect();
        if keep.is_empty() {
            let best = (0..self.t)
                .max_by(|&a, &b| self.nk[a].total_cmp(&self.nk[b]).then(b.cmp(&a)))
                .unwrap_or(0);
            keep.push(best);
        }
        keep.sort_by(|&a, &b| ew[b].total_cmp(&ew[a]).then(a.cmp(&b)));
        keep
    }

    /// The fitted mixture: the [active components](Self::active_components), with
    /// weights E\[pi_k\] renormalised over them, means mu_k' and covariances the
    /// expectation Psi_k / (nu_k - d - 1) under q (the mode when it does not exist).
    pub fn mixture(&self) -> Result<Mixture> {
        let keep = self.active_components();
        let ew = self.expected_weights();
        let weights = keep.iter().map(|&k| ew[k]).collect();
        let means = keep
            .iter()
            .map(|&k| self.posteriors[k].mu_n.clone())
            .collect();
        let covs = keep
            .iter()
            .map(|&k| self.posteriors[k].expected_covariance())
            .collect();
        Mixture::new(weights, means, covs)
    }

    /// Labels 0..K-1 in the order of [`mixture`](Self::mixture): each point's most
    /// responsible active component (ties to the lower label); a point with zero
    /// responsibility for every active component is labelled by the mixture.
    pub fn labels(&self) -> Result<Vec<usize>> {
        let keep = self.active_components();
        let mixture = self.mixture()?;
        let t = self.t;
        Ok((0..self.n)
            .map(|i| {
                let r = &self.resp[i * t..(i + 1) * t];
                let mut best = (0, f64::NEG_INFINITY);
                for (j, &k) in keep.iter().enumerate() {
                    if r[k] > best.1 {
                        best = (j, r[k]);
                    }
                }
                if best.1 > 0.0 {
                    best.0
                } else {
                    mixture.predict(&self.data[i * self.d..(i + 1) * self.d])
                }
            })
            .collect())
    }

    /// N_k and sum_i w_i r_ik x_i from the current responsibilities (chunked,
    /// fixed-order reduction).
    fn first_moments(&mut self) {
        let (d, t) = (self.d, self.t);
        let sums: Vec<(Vec<f64>, Vec<f64>)> = self
            .resp
            .par_chunks(CHUNK * t)
            .zip(self.data.par_chunks(CHUNK * d))
            .zip(self.weights.par_chunks(CHUNK))
            .map(|((r, x), w)| {
                let mut nk = vec![0.0; t];
                let mut sx = vec![0.0; t * d];
                for (i, &wi) in w.iter().enumerate() {
                    accumulate(
                        &r[i * t..(i + 1) * t],
                        &x[i * d..(i + 1) * d],
                        wi,
                        &mut nk,
                        &mut sx,
                    );
                }
                (nk, sx)
            })
            .collect();
        self.nk.iter_mut().for_each(|v| *v = 0.0);
        self.sx.iter_mut().for_each(|v| *v = 0.0);
        for (nk, sx) in &sums {
            add_into(&mut self.nk, nk);
            add_into(&mut self.sx, sx);
        }
    }

    /// Updates q(theta), q(v) and q(alpha) from the current q(z), and the ELBO terms
    /// that do not involve q(z).
    fn update_globals(&mut self) -> Result<()> {
        let (d, t) = (self.d, self.t);
        // Weighted means and scatters (second pass, around the means).
        let xbar: Vec<f64> = (0..t * d)
            .map(|kj| {
                let k = kj / d;
                if self.nk[k] > 0.0 {
                    self.sx[kj] / self.nk[k]
                } else {
                    0.0
                }
            })
            .collect();
        let tri = d * (d + 1) / 2;
        let partial: Vec<Vec<f64>> = self
            .resp
            .par_chunks(CHUNK * t)
            .zip(self.data.par_chunks(CHUNK * d))
            .zip(self.weights.par_chunks(CHUNK))
            .map(|((r, x), w)| {
                let mut s = vec![0.0; t * tri];
                let mut diff = vec![0.0; d];
                for (i, &wi) in w.iter().enumerate() {
                    let xi = &x[i * d..(i + 1) * d];
                    for k in 0..t {
                        let c = wi * r[i * t + k];
                        if c == 0.0 {
                            continue;
                        }
                        for j in 0..d {
                            diff[j] = xi[j] - xbar[k * d + j];
                        }
                        let sk = &mut s[k * tri..(k + 1) * tri];
                        let mut p = 0;
                        for a in 0..d {
                            let ca = c * diff[a];
                            for b in 0..=a {
                                sk[p] += ca * diff[b];
                                p += 1;
                            }
                        }
                    }
                }
                s
            })
            .collect();
        let mut scatter = vec![0.0; t * tri];
        for s in &partial {
            add_into(&mut scatter, s);
        }

        // q(theta_k): the NIW posterior (Murphy 2012, 4.210-4.213, n replaced by N_k).
        let prior = &self.prior;
        let (kappa_0, nu_0, mu_0, psi_0) =
            (prior.kappa_0(), prior.nu_0(), prior.mu_0(), prior.psi_0());
        for k in 0..t {
            let w = self.nk[k];
            let kappa_n = kappa_0 + w;
            let nu_n = nu_0 + w;
            let xb = &xbar[k * d..(k + 1) * d];
            let mu_n: Vec<f64> = (0..d)
                .map(|j| (kappa_0 * mu_0[j] + self.sx[k * d + j]) / kappa_n)
                .collect();
            let c = if w > 0.0 { kappa_0 * w / kappa_n } else { 0.0 };
            let mut psi_n = psi_0.to_vec();
            let sk = &scatter[k * tri..(k + 1) * tri];
            let mut p = 0;
            for a in 0..d {
                for b in 0..=a {
                    let v = sk[p] + c * (xb[a] - mu_0[a]) * (xb[b] - mu_0[b]);
                    psi_n[a * d + b] += v;
                    if a != b {
                        psi_n[b * d + a] += v;
                    }
                    p += 1;
                }
            }
            self.posteriors[k] = NiwPosterior {
                d,
                mu_n,
                kappa_n,
                psi_n,
                nu_n,
            };
        }

        // q(v) with E[alpha] from the current q(alpha), then q(alpha) from q(v).
        let e_alpha = self.expected_alpha();
        let mut tail = 0.0;
        for k in (0..t.saturating_sub(1)).rev() {
            tail += self.nk[k + 1];
            self.gamma1[k] = 1.0 + self.nk[k];
            self.gamma2[k] = e_alpha + tail;
        }
        let e_ln_1mv: Vec<f64> = (0..t - 1)
            .map(|k| digamma(self.gamma2[k]) - digamma(self.gamma1[k] + self.gamma2[k]))
            .collect();
        let e_ln_v: Vec<f64> = (0..t - 1)
            .map(|k| digamma(self.gamma1[k]) - digamma(self.gamma1[k] + self.gamma2[k]))
            .collect();
        let mut alpha_term = 0.0;
        let (e_alpha, e_ln_alpha) = match self.params.concentration {
            Concentration::Fixed(a) => (a, a.ln()),
            Concentration::GammaPrior { shape, rate, .. } => {
                let s1 = shape + (t - 1) as f64;
                let s2 = rate - e_ln_1mv.iter().sum::<f64>();
                self.alpha_shape = s1;
                self.alpha_rate = s2;
                alpha_term = -kl_gamma(s1, s2, shape, rate);
                (s1 / s2, digamma(s1) - s2.ln())
            }
        };

        // Stick terms: E ln p(v_k | alpha) - E ln q(v_k).
        let mut stick_term = 0.0;
        for k in 0..t - 1 {
            let (g1, g2) = (self.gamma1[k], self.gamma2[k]);
            let ln_beta = ln_gamma(g1) + ln_gamma(g2) - ln_gamma(g1 + g2);
            stick_term += e_ln_alpha + (e_alpha - 1.0) * e_ln_1mv[k] + ln_beta
                - (g1 - 1.0) * e_ln_v[k]
                - (g2 - 1.0) * e_ln_1mv[k];
        }

        // Per component: E-step constants and KL(q(theta_k) || NIW_0).
        let df = d as f64;
        let mut kl_sum = 0.0;
        let mut terms = Vec::with_capacity(t);
        let mut e_ln_pi_prefix = 0.0;
        let mut work = vec![0.0; d];
        let mut col = vec![0.0; d];
        let mut diff = vec![0.0; d];
        let c0 = prior.chol_psi_0().as_slice();
        let ln_mv_gamma_0 = ln_mv_gamma(d, nu_0 / 2.0);
        for k in 0..t {
            let post = &self.posteriors[k];
            let chol = Cholesky::new(&post.psi_n, d).map_err(|e| {
                Error::numerical(format!(
                    "the scale matrix Psi of component {k} is not positive definite ({e})"
                ))
            })?;
            let log_det_psi = chol.log_det();
            let (beta, nu) = (post.kappa_n, post.nu_n);
            let e_ln_lambda = mv_digamma(d, nu / 2.0) + df * std::f64::consts::LN_2 - log_det_psi;
            let e_ln_pi = if k + 1 < t {
                let v = e_ln_pi_prefix + e_ln_v[k];
                e_ln_pi_prefix += e_ln_1mv[k];
                v
            } else {
                e_ln_pi_prefix
            };
            let constant = e_ln_pi + 0.5 * e_ln_lambda - 0.5 * df * LN_2PI - 0.5 * df / beta;
            // KL(NW(m, beta, Psi^{-1}, nu) || NW(m0, beta0, Psi0^{-1}, nu0)).
            for j in 0..d {
                diff[j] = post.mu_n[j] - mu_0[j];
            }
            let quad = forward_solve_sq_norm(chol.as_slice(), d, &diff, &mut work);
            let mut trace = 0.0;
            for j in 0..d {
                for i in 0..d {
                    col[i] = if i >= j { c0[i * d + j] } else { 0.0 };
                }
                trace += forward_solve_sq_norm(chol.as_slice(), d, &col, &mut work);
            }
            let ln_b = 0.5 * nu * log_det_psi
                - 0.5 * nu * df * std::f64::consts::LN_2
                - ln_mv_gamma(d, nu / 2.0);
            let ln_b0 = 0.5 * nu_0 * prior.log_det_psi_0()
                - 0.5 * nu_0 * df * std::f64::consts::LN_2
                - ln_mv_gamma_0;
            let kl = 0.5 * df * (beta / kappa_0).ln() - 0.5 * df
                + 0.5 * df * kappa_0 / beta
                + 0.5 * kappa_0 * nu * quad
                + ln_b
                - ln_b0
                + 0.5 * (nu - nu_0) * e_ln_lambda
                - 0.5 * nu * df
                + 0.5 * nu * trace;
            kl_sum += kl;
            terms.push(ComponentTerms {
                chol,
                constant,
                half_nu: 0.5 * nu,
            });
        }
        self.terms = terms;
        self.global_terms = stick_term + alpha_term - kl_sum;
        Ok(())
    }

    /// Updates q(z) in parallel over chunks and returns sum_i w_i ln sum_k exp(rho_ik);
    /// refreshes N_k and sum_i w_i r_ik x_i.
    ///
    /// rho_ik = constant_k - (nu_k / 2) ||L_k^{-1} (x_i - m_k)||^2 with the inverse
    /// factors packed once per iteration into one contiguous table (mean, packed
    /// L^{-1}, constant, nu_k / 2 per component), so the inner loop multiplies only.
    /// One exponential per (point, component): e_ik = exp(rho_ik - max_k rho_ik),
    /// r_ik = e_ik / sum_k e_ik, ln sum_k exp(rho_ik) = max + ln sum_k e_ik; the call
    /// is skipped below -745.14, where exp is exactly 0.
    fn update_responsibilities(&mut self) -> f64 {
        let (d, t) = (self.d, self.t);
        let tri = d * (d + 1) / 2;
        let stride = d + tri + 2;
        let mut table = vec![0.0; t * stride];
        for (k, row) in table.chunks_mut(stride).enumerate() {
            row[..d].copy_from_slice(&self.posteriors[k].mu_n);
            crate::linalg::invert_lower_packed(
                self.terms[k].chol.as_slice(),
                d,
                &mut row[d..d + tri],
            );
            row[d + tri] = self.terms[k].constant;
            row[d + tri + 1] = self.terms[k].half_nu;
        }
        let table = &table;
        let sums: Vec<ChunkSums> = self
            .resp
            .par_chunks_mut(CHUNK * t)
            .zip(self.data.par_chunks(CHUNK * d))
            .zip(self.weights.par_chunks(CHUNK))
            .map(|((r, x), w)| {
                let mut out = ChunkSums {
                    lse: 0.0,
                    nk: vec![0.0; t],
                    sx: vec![0.0; t * d],
                };
                let mut diff = vec![0.0; d];
                for (i, &wi) in w.iter().enumerate() {
                    let xi = &x[i * d..(i + 1) * d];
                    let ri = &mut r[i * t..(i + 1) * t];
                    let mut max = f64::NEG_INFINITY;
                    for (rk, row) in ri.iter_mut().zip(table.chunks_exact(stride)) {
                        let q = inv_factor_quad(xi, &row[..d], &row[d..d + tri], &mut diff);
                        let rho = row[d + tri] - row[d + tri + 1] * q;
                        max = max.max(rho);
                        *rk = rho;
                    }
                    let mut sum = 0.0;
                    for rk in ri.iter_mut() {
                        let v = *rk - max;
                        *rk = if v > -746.0 { v.exp() } else { 0.0 };
                        sum += *rk;
                    }
                    let inv = 1.0 / sum;
                    for rk in ri.iter_mut() {
                        *rk *= inv;
                    }
                    if wi != 0.0 {
                        out.lse += wi * (max + sum.ln());
                    }
                    accumulate(ri, xi, wi, &mut out.nk, &mut out.sx);
                }
                out
            })
            .collect();
        self.nk.iter_mut().for_each(|v| *v = 0.0);
        self.sx.iter_mut().for_each(|v| *v = 0.0);
        let mut lse = 0.0;
        for s in &sums {
            lse += s.lse;
            add_into(&mut self.nk, &s.nk);
            add_into(&mut self.sx, &s.sx);
        }
        lse
    }
}

/// ||M (x - m)||^2 for M = L^{-1} packed by rows (see
/// [`crate::linalg::invert_lower_packed`]); `diff` is scratch of length d.
#[inline(always)]
fn inv_factor_quad(x: &[f64], m: &[f64], inv_l: &[f64], diff: &mut [f64]) -> f64 {
    match x.len() {
        2 => {
            let (a, b) = (x[0] - m[0], x[1] - m[1]);
            let (y0, y1) = (inv_l[0] * a, inv_l[1] * a + inv_l[2] * b);
            y0 * y0 + y1 * y1
        }
        d => {
            for ((r, &xj), &mj) in diff.iter_mut().zip(x).zip(m) {
                *r = xj - mj;
            }
            let mut q = 0.0;
            let mut start = 0;
            for i in 0..d {
                let y: f64 = inv_l[start..start + i + 1]
                    .iter()
                    .zip(&diff[..=i])
                    .map(|(a, b)| a * b)
                    .sum();
                q += y * y;
                start += i + 1;
            }
            q
        }
    }
}

/// nk += w r, sx += w r x for one point.
#[inline]
fn accumulate(r: &[f64], x: &[f64], w: f64, nk: &mut [f64], sx: &mut [f64]) {
    if w == 0.0 {
        return;
    }
    let d = x.len();
    for (k, &rk) in r.iter().enumerate() {
        let c = w * rk;
        if c == 0.0 {
            continue;
        }
        nk[k] += c;
        for j in 0..d {
            sx[k * d + j] += c * x[j];
        }
    }
}

fn add_into(acc: &mut [f64], v: &[f64]) {
    for (a, b) in acc.iter_mut().zip(v) {
        *a += b;
    }
}

/// The prior as a posterior of no data.
fn empty_posterior(prior: &NiwPrior) -> NiwPosterior {
    NiwPosterior {
        d: prior.dim(),
        mu_n: prior.mu_0().to_vec(),
        kappa_n: prior.kappa_0(),
        psi_n: prior.psi_0().to_vec(),
        nu_n: prior.nu_0(),
    }
}

/// KL(Gamma(a_p, b_p) || Gamma(a_q, b_q)), shape-rate parametrisation.
fn kl_gamma(ap: f64, bp: f64, aq: f64, bq: f64) -> f64 {
    (ap - aq) * digamma(ap) - ln_gamma(ap)
        + ln_gamma(aq)
        + aq * (bp.ln() - bq.ln())
        + ap * (bq - bp) / bp
}

/// Weighted k-means++ seeding of t centres in the metric of Psi_0^{-1}, Lloyd
/// iterations, hard assignment; columns ordered by decreasing weight.
fn kmeans_pp_responsibilities<R: Rng + ?Sized>(
    prior: &NiwPrior,
    data: &[f64],
    weights: &[f64],
    t: usize,
    lloyd_iters: usize,
    rng: &mut R,
) -> Vec<f64> {
    let d = prior.dim();
    let n = weights.len();
    // Whitened points y_i = C^{-1} x_i with Psi_0 = C C^T.
    let c0 = prior.chol_psi_0().as_slice();
    let mut y = vec![0.0; n * d];
    for i in 0..n {
        forward_solve_sq_norm(c0, d, &data[i * d..(i + 1) * d], &mut y[i * d..(i + 1) * d]);
    }
    let sq_dist =
        |a: &[f64], b: &[f64]| -> f64 { a.iter().zip(b).map(|(u, v)| (u - v) * (u - v)).sum() };
    let draw = |p: &[f64], rng: &mut R| -> Option<usize> {
        let total: f64 = p.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        let u = rng.random::<f64>() * total;
        let mut acc = 0.0;
        let mut last = None;
        for (i, &v) in p.iter().enumerate() {
            if v > 0.0 {
                acc += v;
                last = Some(i);
                if u < acc {
                    return Some(i);
                }
            }
        }
        last
    };
    let mut centres: Vec<f64> = Vec::with_capacity(t * d);
    let mut dist2 = vec![f64::INFINITY; n];
    let mut p: Vec<f64> = weights.to_vec();
    while centres.len() < t * d {
        let Some(i) = draw(&p, rng) else { break };
        let c = y[i * d..(i + 1) * d].to_vec();
        for j in 0..n {
            dist2[j] = dist2[j].min(sq_dist(&y[j * d..(j + 1) * d], &c));
            p[j] = weights[j] * dist2[j];
        }
        centres.extend_from_slice(&c);
    }
    let kc = centres.len() / d;
    let nearest = |yi: &[f64], centres: &[f64]| -> usize {
        let mut best = (0, f64::INFINITY);
        for k in 0..kc {
            let dd = sq_dist(yi, &centres[k * d..(k + 1) * d]);
            if dd < best.1 {
                best = (k, dd);
            }
        }
        best.0
    };
    let mut assign: Vec<usize> = (0..n)
        .map(|i| nearest(&y[i * d..(i + 1) * d], &centres))
        .collect();
    for _ in 0..lloyd_iters {
        let mut sum = vec![0.0; kc * d];
        let mut wk = vec![0.0; kc];
        for i in 0..n {
            let k = assign[i];
            wk[k] += weights[i];
            for j in 0..d {
                sum[k * d + j] += weights[i] * y[i * d + j];
            }
        }
        for k in 0..kc {
            if wk[k] > 0.0 {
                for j in 0..d {
                    centres[k * d + j] = sum[k * d + j] / wk[k];
                }
            }
        }
        let new: Vec<usize> = (0..n)
            .map(|i| nearest(&y[i * d..(i + 1) * d], &centres))
            .collect();
        let done = new == assign;
        assign = new;
        if done {
            break;
        }
    }
    let mut wk = vec![0.0; kc];
    for i in 0..n {
        wk[assign[i]] += weights[i];
    }
    let mut order: Vec<usize> = (0..kc).collect();
    order.sort_by(|&a, &b| wk[b].total_cmp(&wk[a]).then(a.cmp(&b)));
    let mut rank = vec![0; kc];
    for (r, &k) in order.iter().enumerate() {
        rank[k] = r;
    }
    let mut resp = vec![0.0; n * t];
    for i in 0..n {
        resp[i * t + rank[assign[i]]] = 1.0;
    }
    resp
}

/// Responsibilities from a flat Dirichlet, one row per point.
fn random_responsibilities<R: Rng + ?Sized>(n: usize, t: usize, rng: &mut R) -> Vec<f64> {
    let mut resp = vec![0.0; n * t];
    for row in resp.chunks_exact_mut(t) {
        let mut s = 0.0;
        for v in row.iter_mut() {
            // Exp(1) draws, normalised: Dirichlet(1, ..., 1).
            *v = -(1.0 - rng.random::<f64>()).ln();
            s += *v;
        }
        for v in row.iter_mut() {
            *v /= s;
        }
    }
    resp
}

/// Checks and row-normalises given responsibilities.
fn given_responsibilities(r: &[f64], n: usize, t: usize) -> Result<Vec<f64>> {
    if r.len() != n * t {
        return Err(Error::input(format!(
            "the initial responsibilities have {} values; expected n x T = {n} x {t}",
            r.len()
        )));
    }
    let mut out = r.to_vec();
    for (i, row) in out.chunks_exact_mut(t).enumerate() {
        if row.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(Error::input(format!(
                "the initial responsibilities of point {i} must be finite and >= 0"
            )));
        }
        let s: f64 = row.iter().sum();
        if !(s > 0.0) {
            return Err(Error::input(format!(
                "the initial responsibilities of point {i} are all zero; give each point a positive row"
            )));
        }
        for v in row.iter_mut() {
            *v /= s;
        }
    }
    Ok(out)
}

/// The result of [`fit_vi`].
#[derive(Debug, Clone)]
pub struct ViFit {
    /// The fitted mixture of the active components ([`ViState::mixture`]).
    pub mixture: Mixture,
    /// Labels 0..K-1 in mixture order, one per point ([`ViState::labels`]).
    pub labels: Vec<usize>,
    /// The ELBO after each iteration (non-decreasing).
    pub elbo: Vec<f64>,
    /// Whether the stopping rule was met before `max_iter`.
    pub converged: bool,
    /// Iterations run.
    pub n_iter: usize,
    /// E\[alpha\] at the end.
    pub alpha: f64,
    /// For each mixture component, its index k in 0..T.
    pub components: Vec<usize>,
    /// The final responsibilities r_ik over all T components, n x T row-major.
    pub responsibilities: Vec<f64>,
    /// Per-iteration diagnostics.
    pub trace: Vec<ViStepStats>,
}

/// Fits the DP mixture by variational inference: [`ViState::new`], then
/// iterations and merge rounds as the module docs say (stop when the ELBO's relative
/// change is at most `params.tol` and no merge is accepted, or after
/// `params.max_iter` iterations), and returns the fitted mixture of the final state.
pub fn fit_vi<R: Rng + ?Sized>(
    prior: NiwPrior,
    data: &[f64],
    weights: Option<&[f64]>,
    params: &ViParams,
    rng: &mut R,
) -> Result<ViFit> {
    ViState::new(prior, data, weights, params, rng)?.fit()
}

impl ViState {
    /// What [`fit_vi`] does after [`ViState::new`]: iterations and merge rounds
    /// until the stopping rule (or `max_iter` iterations in all), then the fitted
    /// mixture of the final state. Separate so that a caller can time the
    /// initialisation apart from the iterations.
    pub fn fit(mut self) -> Result<ViFit> {
        let params = self.params.clone();
        let st = &mut self;
        let mut trace = Vec::with_capacity(params.max_iter);
        // Merge rounds are tried once the ELBO has nearly settled (relative change
        // <= min(100 tol, 1e-3)), again after each round that accepted a move, and
        // always before stopping.
        let merges = params.merge_trials > 0;
        let loose = (100.0 * params.tol).min(1e-3).max(params.tol);
        let mut armed = merges;
        while st.n_iter() < params.max_iter {
            let s = st.step()?;
            let settled = s.change.is_some_and(|c| c.abs() <= loose * s.elbo.abs());
            let converged = s.converged;
            trace.push(s);
            if merges && (converged || (armed && settled)) {
                let moved = st.merge_round()?;
                if !moved.is_empty() {
                    st.converged = false;
                    trace.extend(moved);
                    armed = true;
                    continue;
                }
                armed = false;
            }
            if converged {
                break;
            }
        }
        Ok(ViFit {
            mixture: st.mixture()?,
            labels: st.labels()?,
            elbo: st.elbo.clone(),
            converged: st.converged,
            n_iter: st.n_iter(),
            alpha: st.expected_alpha(),
            components: st.active_components(),
            responsibilities: std::mem::take(&mut st.resp),
            trace,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::niw::WeightedStats;
    use crate::special::log_sum_exp;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

    fn params(t: usize, alpha: f64) -> ViParams {
        ViParams {
            truncation: t,
            max_iter: 200,
            tol: 0.0,
            concentration: Concentration::Fixed(alpha),
            ..ViParams::default()
        }
    }

    /// With T = 1 the variational family holds the exact posterior (one NIW), so the
    /// ELBO is ln m(X) exactly: this checks every constant of the bound.
    #[test]
    fn single_component_elbo_is_the_log_marginal_likelihood() {
        let data = [0.3, -1.2, 1.5, 0.4, -0.7, 2.2, 0.1, 0.0, 2.5, -1.0];
        let weights = [1.0, 0.5, 2.0, 3.0, 0.25];
        let prior = NiwPrior::from_data(&data, 2, None).unwrap();
        for w in [None, Some(&weights[..])] {
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            for conc in [Concentration::Fixed(0.7), Concentration::default()] {
                let p = ViParams {
                    concentration: conc,
                    ..params(1, 1.0)
                };
                let mut st = ViState::new(prior.clone(), &data, w, &p, &mut rng).unwrap();
                let e1 = st.step().unwrap().elbo;
                let e2 = st.step().unwrap().elbo;
                let lml = prior
                    .log_marginal_likelihood(&WeightedStats::from_points(&data, 2, w))
                    .unwrap();
                assert!((e1 - lml).abs() < 1e-10 * lml.abs(), "{e1} vs {lml}");
                assert!((e2 - lml).abs() < 1e-10 * lml.abs(), "{e2} vs {lml}");
            }
        }
    }

    /// ln p(X) of the T = 2 truncated model by enumerating all 2^n labellings:
    /// p(z) = B(1 + W_1, alpha + W_2) / B(1, alpha), times m(X_1) m(X_2).
    fn exact_log_evidence_t2(
        prior: &NiwPrior,
        data: &[f64],
        w: &[f64],
        d: usize,
        alpha: f64,
    ) -> f64 {
        let n = w.len();
        let ln_beta = |a: f64, b: f64| ln_gamma(a) + ln_gamma(b) - ln_gamma(a + b);
        let mut terms = Vec::new();
        for mask in 0u32..(1 << n) {
            let mut s = [WeightedStats::new(d), WeightedStats::new(d)];
            for i in 0..n {
                s[((mask >> i) & 1) as usize].observe(&data[i * d..(i + 1) * d], w[i]);
            }
            let lp = ln_beta(1.0 + s[0].weight(), alpha + s[1].weight()) - ln_beta(1.0, alpha);
            terms.push(
                lp + prior.log_marginal_likelihood(&s[0]).unwrap()
                    + prior.log_marginal_likelihood(&s[1]).unwrap(),
            );
        }
        log_sum_exp(&terms)
    }

    /// The ELBO is a lower bound on the exact evidence, and a tight one for two
    /// well-separated pairs (the gap is mostly the label symmetry, about ln 2).
    #[test]
    fn elbo_bounds_the_exact_evidence() {
        let data = [0.0, 0.1, 0.2, -0.1, 5.0, 5.2, 5.1, 4.9, 2.4, 2.6];
        let prior = NiwPrior::thesis(2).unwrap();
        for w in [[1.0; 5], [1.0, 2.0, 0.5, 1.5, 0.3]] {
            for seed in 0..4 {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let p = ViParams {
                    init: ViInit::Random,
                    ..params(2, 1.3)
                };
                let fit = fit_vi(prior.clone(), &data, Some(&w), &p, &mut rng).unwrap();
                let elbo = *fit.elbo.last().unwrap();
                let exact = exact_log_evidence_t2(&prior, &data, &w, 2, 1.3);
                assert!(elbo <= exact + 1e-9, "ELBO {elbo} above ln p(X) = {exact}");
                assert!(
                    elbo > exact - 1.5,
                    "ELBO {elbo} far below ln p(X) = {exact}"
                );
            }
        }
    }

    #[test]
    fn expected_weights_sum_to_one() {
        let data: Vec<f64> = (0..40).map(|i| (i as f64 * 0.37).sin() * 3.0).collect();
        let prior = NiwPrior::from_data(&data, 2, None).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut st = ViState::new(prior, &data, None, &params(7, 1.0), &mut rng).unwrap();
        for _ in 0..5 {
            st.step().unwrap();
        }
        let s: f64 = st.expected_weights().iter().sum();
        assert!((s - 1.0).abs() < 1e-12);
        let nk: f64 = st.component_weights().iter().sum();
        assert!((nk - 20.0).abs() < 1e-9);
    }
}

//! The state of variational inference, [`ViState`]: the data, q and the ELBO
//! trace, one coordinate-ascent iteration per [`step`](ViState::step) (the
//! updates themselves are in the child module `updates`), the transaction that
//! keeps or undoes a move, and what the fit reads off the state.

mod updates;

use super::MOVE_RETRY;
use super::init::initial_responsibilities;
use super::params::ViParams;
use crate::dpmm::concentration::Concentration;
use crate::dpmm::mixture::Mixture;
use crate::dpmm::shift::Shift;
use crate::dpmm::{checked_weights, prepared_data};
use crate::error::{Error, Result};
use crate::linalg::Cholesky;
use crate::niw::{BaseMeasure, HyperPoint, NiwHyperprior, NiwPosterior, NiwPrior};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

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
    /// An accepted merge of three components: the responsibilities of both
    /// `from` were added to those of `into` before the iteration.
    MergeThree {
        /// The component that kept the merged responsibilities.
        into: usize,
        /// The components emptied.
        from: [usize; 2],
    },
    /// An accepted relabelling of the components by decreasing N_k.
    Reorder,
}

/// q(z), q(v), q(theta) and q(alpha) with what the updates derive from them: the
/// part of the state that a rejected move restores.
#[derive(Debug, Clone)]
struct Factors {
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
    /// Whether the stopping rule held after the last iteration.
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

/// The state of variational inference: data, weights, q(z), q(v), q(theta),
/// q(alpha) and the ELBO trace. A state machine: each [`step`](Self::step) is one
/// `&mut self` iteration.
///
/// Data far from the origin are fitted in a centred frame, y_i = x_i - r, under
/// the prior moved with them (mean mu_0 - r), which is exact in exact arithmetic
/// and keeps the sums sum_i w_i r_ik y_i at the scale of the spread (see
/// `dpmm::shift`); [`prior`](Self::prior), [`posteriors`](Self::posteriors) and
/// [`mixture`](Self::mixture) are in the data's frame. Data near the origin
/// (r = 0) are fitted as they are.
#[derive(Debug, Clone)]
pub struct ViState {
    /// The prior in the fit's frame (mean mu_0 - r).
    prior: NiwPrior,
    /// The reference point r subtracted from the data.
    shift: Shift,
    /// The hyperprior and the current grid point when the prior is learned;
    /// `prior` is then the prior at that point.
    hyper: Option<(NiwHyperprior, HyperPoint)>,
    /// Whether the iterations update the hyperparameters yet (see [`Self::fit`]).
    hyper_active: bool,
    params: ViParams,
    d: usize,
    n: usize,
    t: usize,
    /// The points in the fit's frame, x_i - r.
    data: Vec<f64>,
    weights: Vec<f64>,
    total_weight: f64,
    q: Factors,
    elbo: Vec<f64>,
}

impl ViState {
    /// A state for the points `data` (flat, n x d, point i at `data[i*d..(i+1)*d]`)
    /// with optional weights (finite, >= 0, not all zero), initialised as
    /// `params.init` says with draws from `rng`. The base measure is a fixed
    /// [`NiwPrior`] or a [`NiwHyperprior`], whose hyperparameters are then set by a
    /// type-II maximum-likelihood step in every iteration.
    pub fn new<R: Rng + ?Sized>(
        base: impl Into<BaseMeasure>,
        data: &[f64],
        weights: Option<&[f64]>,
        params: &ViParams,
        rng: &mut R,
    ) -> Result<Self> {
        params.validate()?;
        let base = base.into();
        let d = base.dim();
        let (n, weights) = checked_weights(data, d, weights, params.truncation)?;
        let (shift, data) = prepared_data(data, d, &weights, rng)?;
        let (prior, hyper) = shift.centre_base(base)?.start()?;
        let total_weight: f64 = weights.iter().sum();
        if !(total_weight > 0.0 && total_weight.is_finite()) {
            return Err(Error::input(format!(
                "the sample weights sum to {total_weight}; give finite weights with a positive sum"
            )));
        }
        let t = params.truncation;
        let resp = initial_responsibilities(&params.init, &prior, &data, &weights, t, rng)?;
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
            data: data.into_owned(),
            shift,
            weights,
            total_weight,
            q: Factors {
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
                converged: false,
            },
            elbo: Vec::new(),
            prior,
            hyper,
            hyper_active: false,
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
        let elbo = lse + self.q.global_terms;
        if !elbo.is_finite() {
            return Err(Error::numerical(format!(
                "the ELBO is {elbo} at iteration {}; check the data scale and the prior",
                self.elbo.len() + 1
            )));
        }
        let change = self.elbo.last().map(|prev| elbo - prev);
        self.q.converged = self.params.tol > 0.0
            && change.is_some_and(|c| c.abs() <= self.params.tol * elbo.abs());
        self.elbo.push(elbo);
        Ok(ViStepStats {
            iter: self.elbo.len(),
            elbo,
            change,
            alpha: self.expected_alpha(),
            active: self.active_components().len(),
            converged: self.q.converged,
            kind,
        })
    }

    /// Applies `change` to the responsibilities, runs one iteration and keeps the
    /// result only if the ELBO increased by more than `min_gain`; otherwise
    /// restores the state. A move whose first iteration falls short by less than
    /// [`MOVE_RETRY`] |L| gets one more iteration and is judged on that one (the
    /// first is then a step of the proposal, not kept in the trace): a merged
    /// component needs an iteration or two to take its shape, and one Gaussian cut
    /// into three overlapping pieces is only left by merging two of them first,
    /// which one iteration can judge slightly worse.
    pub(super) fn try_move(
        &mut self,
        kind: ViMove,
        min_gain: f64,
        change: impl FnOnce(&mut [f64], usize),
    ) -> Result<Option<ViStepStats>> {
        let Some(&before) = self.elbo.last() else {
            return Ok(None);
        };
        let len = self.elbo.len();
        let saved = self.q.clone();
        let saved_prior = (self.prior.clone(), self.hyper.as_ref().map(|(_, at)| *at));
        change(&mut self.q.resp, self.t);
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
                self.q = saved;
                self.prior = saved_prior.0;
                if let (Some((_, at)), Some(was)) = (&mut self.hyper, saved_prior.1) {
                    *at = was;
                }
                Ok(None)
            }
        }
    }

    /// The prior (when it is learned, the prior at the current hyperparameters),
    /// in the data's frame.
    pub fn prior(&self) -> Cow<'_, NiwPrior> {
        self.shift.restore_prior(&self.prior)
    }

    /// Starts the hyperparameter updates of a learned prior; returns whether there
    /// were any to start.
    pub(super) fn activate_hyperparameters(&mut self) -> bool {
        let start = self.hyper.is_some() && !self.hyper_active;
        self.hyper_active |= start;
        start
    }

    /// The current hyperparameters (c, g, kappa_0) when the prior is learned.
    pub fn hyperparameters(&self) -> Option<(f64, f64, f64)> {
        self.hyper.as_ref().map(|(hp, at)| hp.values(*at))
    }

    /// The settings.
    pub(super) fn params(&self) -> &ViParams {
        &self.params
    }

    /// Forgets that the stopping rule held: after accepted moves the fit has
    /// not converged until a plain iteration says so again.
    pub(super) fn clear_converged(&mut self) {
        self.q.converged = false;
    }

    /// The responsibilities, moved out of the state at the end of a fit.
    pub(super) fn take_responsibilities(&mut self) -> Vec<f64> {
        std::mem::take(&mut self.q.resp)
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
        self.q.converged
    }
    /// The responsibilities r_ik, n x T row-major.
    pub fn responsibilities(&self) -> &[f64] {
        &self.q.resp
    }
    /// N_k = sum_i w_i r_ik for k = 0..T.
    pub fn component_weights(&self) -> &[f64] {
        &self.q.nk
    }
    /// q(theta_k) = NIW(mu_k', kappa_k, Psi_k, nu_k), as of the last iteration
    /// (the prior before the first), in the data's frame.
    pub fn posteriors(&self) -> Cow<'_, [NiwPosterior]> {
        self.shift.restore_posteriors(&self.q.posteriors)
    }
    /// [`posteriors`](Self::posteriors) in the fit's frame (means mu_k' - r).
    pub(super) fn centred_posteriors(&self) -> &[NiwPosterior] {
        &self.q.posteriors
    }
    /// The parameters (gamma_k1, gamma_k2) of q(v_k) for k < T - 1.
    pub fn sticks(&self) -> (&[f64], &[f64]) {
        (&self.q.gamma1, &self.q.gamma2)
    }
    /// E\[alpha\] under q(alpha) (alpha itself when fixed).
    pub fn expected_alpha(&self) -> f64 {
        match self.params.concentration {
            Concentration::Fixed(a) => a,
            Concentration::GammaPrior { .. } => self.q.alpha_shape / self.q.alpha_rate,
        }
    }
    /// q(alpha) = Gamma(shape, rate), or `None` when alpha is fixed.
    pub fn alpha_posterior(&self) -> Option<(f64, f64)> {
        match self.params.concentration {
            Concentration::Fixed(_) => None,
            Concentration::GammaPrior { .. } => Some((self.q.alpha_shape, self.q.alpha_rate)),
        }
    }

    /// E\[pi_k\] = E\[v_k\] prod_{j<k} E\[1 - v_j\] (v independent under q), k = 0..T.
    pub fn expected_weights(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.t);
        let mut rest = 1.0;
        for k in 0..self.t {
            if k + 1 < self.t {
                let (a, b) = (self.q.gamma1[k], self.q.gamma2[k]);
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
        let mut keep: Vec<usize> = (0..self.t).filter(|&k| self.q.nk[k] > thr).collect();
        if keep.is_empty() {
            let best = (0..self.t)
                .max_by(|&a, &b| self.q.nk[a].total_cmp(&self.q.nk[b]).then(b.cmp(&a)))
                .unwrap_or(0);
            keep.push(best);
        }
        keep.sort_by(|&a, &b| ew[b].total_cmp(&ew[a]).then(a.cmp(&b)));
        keep
    }

    /// The fitted mixture: the [active components](Self::active_components), with
    /// weights E\[pi_k\] renormalised over them, means mu_k' and covariances the
    /// expectation Psi_k / (nu_k - d - 1) under q (the mode when it does not exist),
    /// in the data's frame.
    pub fn mixture(&self) -> Result<Mixture> {
        self.mixture_in(&self.shift)
    }

    /// [`mixture`](Self::mixture) with its means restored by `shift` (the
    /// state's own for the data's frame, none for the fit's).
    fn mixture_in(&self, shift: &Shift) -> Result<Mixture> {
        let keep = self.active_components();
        let ew = self.expected_weights();
        let weights = keep.iter().map(|&k| ew[k]).collect();
        let means = keep
            .iter()
            .map(|&k| self.q.posteriors[k].mu_n.clone())
            .collect();
        let covs = keep
            .iter()
            .map(|&k| self.q.posteriors[k].expected_covariance())
            .collect();
        shift.mixture(weights, means, covs)
    }

    /// Labels 0..K-1 in the order of [`mixture`](Self::mixture): each point's most
    /// responsible active component (ties to the lower label); a point with zero
    /// responsibility for every active component is labelled by the mixture.
    pub fn labels(&self) -> Result<Vec<usize>> {
        let keep = self.active_components();
        let mixture = self.mixture_in(&Shift::none())?;
        let t = self.t;
        Ok((0..self.n)
            .map(|i| {
                let r = &self.q.resp[i * t..(i + 1) * t];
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dpmm::vi::fixtures::params;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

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

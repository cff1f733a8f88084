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
//! When no pair merges, triples made of two close pairs that share a component
//! are proposed: a Gaussian fitted as a core and two pieces on either side loses
//! ELBO with every merge of two (at N = 2e5, 11 to 25 nats after two iterations)
//! and gains with the merge of all three.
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
//!
//! The code follows these parts: the settings in `params`, the starting
//! responsibilities in `init`, the state with its coordinate updates and ELBO
//! in `state`, the merge moves in `merge` and the fitting loop of [`fit_vi`] in
//! `fit`.

mod fit;
mod init;
mod merge;
mod params;
mod state;

pub use fit::{ViFit, fit_vi};
pub use params::{ViInit, ViParams};
pub use state::{ViMove, ViState, ViStepStats};

/// Points per parallel work unit. Fixed, so that sums do not depend on the number
/// of threads.
pub const CHUNK: usize = 512;

/// A move whose first iteration leaves the ELBO below its target by less than
/// this fraction of |L| is given a second iteration before it is judged
/// ([`ViState::merge_round`]).
pub const MOVE_RETRY: f64 = 1e-4;

/// The settings the tests of every part of this module share.
#[cfg(test)]
mod fixtures {
    use super::ViParams;
    use crate::dpmm::concentration::Concentration;

    pub(super) fn params(t: usize, alpha: f64) -> ViParams {
        ViParams {
            truncation: t,
            max_iter: 200,
            tol: 0.0,
            concentration: Concentration::Fixed(alpha),
            ..ViParams::default()
        }
    }
}

//! Gibbs sampling for the Dirichlet-process mixture of Gaussians with a
//! Normal-inverse-Wishart base measure G_0, with real sample weights.
//!
//! **Collapsed** (the default; Neal 2000, algorithm 3; thesis Algorithm 1 with
//! theta integrated out): for each point i in turn, remove it from its cluster and
//! draw its label from
//!
//! ```text
//! p(z_i = k | z_-i, x) ∝ [Gamma(W_k,-i + w_i) / Gamma(W_k,-i)] m(X_k,-i + x_i) / m(X_k,-i)
//! p(z_i = new | z_-i, x) ∝ alpha Gamma(w_i) m(x_i)
//! ```
//!
//! where W_k,-i is the total weight of cluster k without i and m(.) the NIW
//! marginal likelihood of weighted points ([`crate::niw`]).
//!
//! **The weighted model.** With unit weights the bracket is n_k,-i and the new-table
//! term alpha: the Chinese restaurant process (thesis eq. 3.12). For real weights
//! the sampler targets the joint
//!
//! ```text
//! p(z | x, alpha) ∝ alpha^K prod_k Gamma(W_k) m(X_k),
//! ```
//!
//! whose conditionals are the two lines above. For an integer weight w_i = m this is
//! exactly the DP mixture of m copies of x_i constrained to share a table: m copies
//! join table k with probability W_k (W_k + 1) ... (W_k + m - 1) = Gamma(W_k + m) /
//! Gamma(W_k) and open a table with alpha (m - 1)!. (The tempting rule "W_k for a table,
//! alpha for a new one" is the stationary law of no joint distribution once weights
//! differ, so it cannot be checked against exact enumeration; this one can.)
//! Points of weight 0 carry no information and take no part in the sampling; they
//! are labelled afterwards by the fitted mixture.
//!
//! **Uncollapsed** (the thesis's Algorithm 1 as written, for reproduction): the
//! component parameters theta_k = (mu_k, Sigma_k) are kept and the likelihood term
//! of an existing cluster is N(x_i | theta_k)^{w_i}; after each label sweep every
//! theta_k is drawn from its NIW posterior (step 3). With
//! [`Weighting::StatisticsOnly`] the weights enter only that posterior (the thesis's
//! section 4.1.2: "we apply them to the parameters of the inverse scale matrix right
//! before the update step (3.a)"), while labels use plain counts.
//!
//! **Split-merge moves** (Jain and Neal 2004, the "restricted Gibbs sampling
//! split-merge procedure", section 3; [`SplitMergeParams`]) and the
//! concentration update ([`super::concentration`]) run after each label sweep.
//!
//! One proposal: pick two distinct points i and j uniformly. Let S be the other
//! points of their clusters. The launch state puts i in cluster A, j in cluster B
//! and each point of S with the nearer of x_i and x_j (Jain and Neal draw this
//! split at random; any rule that depends only on i, j and S keeps the moves
//! reversible, see `launch`), then runs `intermediate_scans` restricted Gibbs
//! scans (each point of S reseated between A and B only, by the collapsed
//! conditional).
//!
//! - If i and j share a cluster, propose the split produced by one more restricted
//!   scan from the launch state, with proposal probability q(split) = the product of
//!   that scan's choices, and accept with
//!   min(1, [alpha Gamma(W_A) Gamma(W_B) / Gamma(W_A + W_B)] [m(A) m(B) / m(A u B)] / q(split)).
//! - Otherwise propose merging the two clusters, and accept with
//!   min(1, [Gamma(W_A + W_B) / (alpha Gamma(W_A) Gamma(W_B))] [m(A u B) / (m(A) m(B))] q(original split)),
//!   where q(original split) is the probability that the restricted scan from the
//!   launch state would have produced the current two clusters.
//!
//! Three additions, off by default and on in [`SplitMergeParams::targeted`]
//! (docs/clustering.md has their figures): the launch may end with greedy
//! restricted scans (each member to its more probable side; deterministic, so
//! still a function of i, j and S); the second anchor may be drawn from the first
//! one's cluster with probability W, which makes the pair's probability
//! P(i, j | z) = (1 / n) [W 1{z_i = z_j} / (n_c - 1) + (1 - W) / (n - 1)] depend on
//! the state, so the split's ratio gains ln P(i, j | split) - ln P(i, j | merged)
//! and the merge's loses it; and *reallocations*: for i and j in different
//! clusters A and B, one more restricted scan from the launch state proposes a
//! new split (A', B') of A u B, accepted with
//! min(1, [Gamma(W_A') Gamma(W_B') m(A') m(B') q(A, B)] / [Gamma(W_A) Gamma(W_B) m(A) m(B) q(A', B')]),
//! reversible because both states build the same launch.
//!
//! The weighted Chinese-restaurant terms are those of the joint above:
//! ln p(z) = K ln alpha + sum_k ln Gamma(W_k) + const. Well-separated clusters
//! split or merge in one move instead of through a long chain of unlikely
//! single-point moves.
//!
//! The settings are in `params`; the sampler ([`GibbsSampler`]) in `sampler`,
//! with its starting partition, the collapsed and uncollapsed label draws and
//! the split-merge moves as its child modules; the chain that runs it
//! ([`run_chain`], [`fit_gibbs`]) in `chain`.

mod chain;
mod params;
mod sampler;

pub use chain::{
    ChainRun, Estimate, GibbsFit, GibbsFitParams, fit_gibbs, fit_gibbs_observed, run_chain,
};
pub use params::{GibbsParams, Init, SplitMergeParams, Variant, Weighting};
pub use sampler::{GibbsSampler, SplitMergeStats, SweepStats};

//! A hyperprior on the Normal-inverse-Wishart base measure, so that the prior's
//! scale, its degrees of freedom and its mean precision are learned from the data
//! instead of fixed (the hierarchical infinite Gaussian mixture of Rasmussen 2000
//! and Goerur and Rasmussen 2010, which give the base measure's scale and degrees
//! of freedom hyperpriors and resample them).
//!
//! **Why.** A fixed data-scaled prior says how large a cluster is a priori. Any
//! fixed choice is wrong in some dimension: `Psi_0 = diag(v) / 16` (a cluster's
//! standard deviation a quarter of the data's in every coordinate) is a cluster of
//! 4^-d of the data's volume, so in 13 or 64 dimensions the posterior cuts the data
//! into dozens of clusters, and 500 points of one standard Gaussian in 100
//! dimensions into 500. Learning the scale lets the data say.
//!
//! **The model.** With D = diag(v) the weighted per-coordinate data variance and
//! mu_0 the weighted data mean (both fixed),
//!
//! ```text
//! nu_0  = d + 1 + g,     Psi_0 = c g D,     so that E[Sigma] = Psi_0 / (nu_0 - d - 1) = c D,
//! (c, g, kappa_0) ~ uniform on the grid C x G x K (independently),
//! ```
//!
//! where c is a cluster's covariance as a fraction of the data's, g how strongly
//! the clusters' covariances are tied to c D (large g: all alike), and kappa_0 how
//! far from mu_0 the cluster means spread (in cluster widths). A uniform prior on a
//! geometric grid is a log-uniform prior over the grid's range: no scale is
//! favoured, and every conditional is an exact finite sum.
//!
//! **The Gibbs steps** ([`NiwHyperprior::resample`]), given the partition into
//! clusters with weighted statistics (W_k, x_bar_k, S_k): the conditional of the
//! hyperparameters is the prior times the product of the clusters' marginal
//! likelihoods (the [module formula](crate::niw)), drawn in two blocks:
//!
//! 1. (c, g) given kappa_0: with B_k = S_k + beta_k u_k u_k^T, beta_k = kappa_0 W_k /
//!    (kappa_0 + W_k), u_k = x_bar_k - mu_0 and lambda_ki the eigenvalues of
//!    D^-1/2 B_k D^-1/2, ln|Psi_n,k| = ln|D| + sum_i ln(c g + lambda_ki), so that
//!
//!    ```text
//!    ln p(c, g | z, kappa_0) = sum_k [ ln Gamma_d((nu_0 + W_k) / 2) - ln Gamma_d(nu_0 / 2)
//!                                      + (nu_0 d / 2) ln(c g)
//!                                      - ((nu_0 + W_k) / 2) sum_i ln(c g + lambda_ki) ] + const,
//!    ```
//!
//!    one eigen-decomposition per cluster, then O(d) per grid point and cluster;
//! 2. kappa_0 given (c, g): with A_k = Psi_0 + S_k and q_k = u_k^T A_k^-1 u_k,
//!    ln|Psi_n,k| = ln|A_k| + ln(1 + beta_k q_k), so that
//!
//!    ```text
//!    ln p(kappa_0 | z, c, g) = sum_k [ (d / 2) ln(kappa_0 / (kappa_0 + W_k))
//!                                      - ((nu_0 + W_k) / 2) ln(1 + beta_k q_k) ] + const,
//!    ```
//!
//!    one Cholesky factorisation per cluster, then O(1) per grid point and cluster.
//!
//! Both are exact draws from the conditionals (the exact-enumeration test in
//! `tests/library/gibbs_enumeration.rs` checks the joint chain over partitions and grid
//! points against the exact posterior).

use super::prior::{NiwPrior, mean_and_variance};
use super::stats::WeightedStats;
use crate::dpmm::categorical::sample_log_categorical;
use crate::error::{Error, Result};
use crate::linalg::Cholesky;
use crate::special::ln_mv_gamma;
use nalgebra::DMatrix;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The ratio of neighbouring points of the default grids of c and g, sqrt(2).
const GRID_RATIO: f64 = std::f64::consts::SQRT_2;

/// A point of the hyperparameter grid: indices into the grids of c, g and
/// kappa_0 of a [`NiwHyperprior`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct HyperPoint {
    /// Index into the grid of c.
    pub c: usize,
    /// Index into the grid of g.
    pub g: usize,
    /// Index into the grid of kappa_0.
    pub kappa: usize,
}

/// The hyperprior of the [module docs](self): mu_0 and D fixed from the data,
/// (c, g, kappa_0) uniform on grids.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NiwHyperprior {
    mu_0: Vec<f64>,
    /// The diagonal of D.
    shape: Vec<f64>,
    c_grid: Vec<f64>,
    g_grid: Vec<f64>,
    kappa_grid: Vec<f64>,
    start: HyperPoint,
}

impl NiwHyperprior {
    /// A hyperprior with the given mu_0, diagonal D (`shape`, all > 0), grids
    /// (finite, > 0, none empty) and starting point.
    pub fn new(
        mu_0: Vec<f64>,
        shape: Vec<f64>,
        c_grid: Vec<f64>,
        g_grid: Vec<f64>,
        kappa_grid: Vec<f64>,
        start: HyperPoint,
    ) -> Result<Self> {
        let d = mu_0.len();
        if d == 0 || shape.len() != d {
            return Err(Error::param(format!(
                "the hyperprior needs a mean and a diagonal shape of the same positive length (got {} and {})",
                d,
                shape.len()
            )));
        }
        if mu_0.iter().any(|v| !v.is_finite()) {
            return Err(Error::param("the hyperprior's mean must be finite"));
        }
        if shape.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(Error::param(
                "the hyperprior's shape D must be finite and positive in every coordinate",
            ));
        }
        for (name, grid, at) in [
            ("c", &c_grid, start.c),
            ("g", &g_grid, start.g),
            ("kappa_0", &kappa_grid, start.kappa),
        ] {
            if grid.is_empty() || grid.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(Error::param(format!(
                    "the grid of {name} must be non-empty, finite and positive"
                )));
            }
            if at >= grid.len() {
                return Err(Error::param(format!(
                    "the starting index of {name} is {at}, but its grid has {} points",
                    grid.len()
                )));
            }
        }
        Ok(NiwHyperprior {
            mu_0,
            shape,
            c_grid,
            g_grid,
            kappa_grid,
            start,
        })
    }

    /// infimix's default hyperprior for the (weighted) data: mu_0 the data mean, D
    /// the per-coordinate data variance (a coordinate of zero variance gets
    /// 1e-12 (1 + mean^2), as in [`NiwPrior::from_data`]), and the grids
    ///
    /// - c = 2^(j/2), j = -26..=0 (1.2e-4 to 1: a cluster's spread from 1% of the
    ///   data's to all of it; with c up to 2, 500 points of one Gaussian in 100
    ///   dimensions stayed cut into 42 clusters of twice the data's spread, at a log
    ///   joint 8 600 below the one cluster the chain finds with c <= 1);
    /// - g = 2^(j/2), j = 0..=20 (1 to 1024: from the weakest prior whose E[Sigma]
    ///   is near c D to covariances all alike);
    /// - kappa_0 = 10^(j/4), j = -12..=4 (1e-3 to 10).
    ///
    /// kappa_0 is fixed at 0.01 (cluster means about ten cluster widths apart; a
    /// learned kappa_0 lets the chain describe one Gaussian as many narrower ones
    /// whose means spread like the data, see docs/algorithm.md).
    ///
    /// The chain starts at the grid points nearest the volume rule c = 16^(-2/d) (a
    /// cluster a sixteenth of the data's volume) and g = d / 2 (at least 1): in two
    /// dimensions the old fixed default, diag(v) / 16 with nu_0 = d + 2. With g = 1
    /// in 100 dimensions the first sequential pass opened 36 tables for one
    /// Gaussian, which the moves did not merge; a start tied more strongly to c D
    /// opens one.
    pub fn from_data(data: &[f64], d: usize, weights: Option<&[f64]>) -> Result<Self> {
        let (mu_0, shape) = mean_and_variance(data, d, weights)?;
        let c_grid: Vec<f64> = (-26..=0).map(|j| GRID_RATIO.powi(j)).collect();
        let g_grid: Vec<f64> = (0..=20).map(|j| GRID_RATIO.powi(j)).collect();
        let kappa_grid = vec![0.01];
        let volume_rule = 16f64.powf(-2.0 / d as f64);
        let start = HyperPoint {
            c: nearest(&c_grid, volume_rule),
            g: nearest(&g_grid, (d as f64 / 2.0).max(1.0)),
            kappa: nearest(&kappa_grid, 0.01),
        };
        Self::new(mu_0, shape, c_grid, g_grid, kappa_grid, start)
    }

    /// The dimension d.
    pub fn dim(&self) -> usize {
        self.mu_0.len()
    }

    /// The same hyperprior with mean mu_0 + sign * delta (`sign` is +1 or -1),
    /// the rest kept bit for bit ([`NiwPrior::translated`]).
    pub(crate) fn translated(&self, delta: &[f64], sign: f64) -> Result<Self> {
        let mut h = self.clone();
        for (m, &r) in h.mu_0.iter_mut().zip(delta) {
            if r != 0.0 {
                *m += sign * r;
            }
        }
        if h.mu_0.iter().any(|v| !v.is_finite()) {
            return Err(Error::param("the hyperprior's mean must be finite"));
        }
        Ok(h)
    }

    /// The grid point the chain starts from.
    pub fn start(&self) -> HyperPoint {
        self.start
    }
    /// The values (c, g, kappa_0) of a grid point.
    pub fn values(&self, h: HyperPoint) -> (f64, f64, f64) {
        (self.c_grid[h.c], self.g_grid[h.g], self.kappa_grid[h.kappa])
    }
    /// The grids of c, g and kappa_0.
    pub fn grids(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.c_grid, &self.g_grid, &self.kappa_grid)
    }

    /// The NIW prior at a grid point: NIW(mu_0, kappa_0, c g D, d + 1 + g).
    pub fn prior(&self, h: HyperPoint) -> Result<NiwPrior> {
        let d = self.dim();
        let (c, g, kappa_0) = self.values(h);
        let mut psi = vec![0.0; d * d];
        for j in 0..d {
            psi[j * d + j] = c * g * self.shape[j];
        }
        NiwPrior::new(self.mu_0.clone(), kappa_0, psi, d as f64 + 1.0 + g)
    }

    /// One Gibbs update of the hyperparameters given the clusters' weighted
    /// statistics (step 1 then step 2 of the [module docs](self)), from `h`.
    pub fn resample<R: Rng + ?Sized>(
        &self,
        h: HyperPoint,
        clusters: &[WeightedStats],
        rng: &mut R,
    ) -> Result<HyperPoint> {
        let (c, g) = self.draw_scale(h, clusters, rng)?;
        let h = HyperPoint { c, g, ..h };
        let kappa = self.draw_kappa(h, clusters, rng)?;
        Ok(HyperPoint { kappa, ..h })
    }

    /// The hyperparameters of highest conditional density given the clusters'
    /// statistics, by one round of coordinate ascent from `h`: (c, g) given
    /// kappa_0, then kappa_0 given (c, g). Variational inference uses it with the
    /// responsibilities' weighted statistics (a type-II maximum-likelihood step:
    /// with q(theta) at its optimum the ELBO depends on the hyperparameters through
    /// sum_k ln m(X_k), so each step cannot lower it).
    pub fn maximise(&self, h: HyperPoint, clusters: &[WeightedStats]) -> Result<HyperPoint> {
        let k = argmax(&self.scale_scores(h, clusters)?)?;
        let h = HyperPoint {
            c: k % self.c_grid.len(),
            g: k / self.c_grid.len(),
            ..h
        };
        let kappa = if self.kappa_grid.len() == 1 {
            0
        } else {
            argmax(&self.kappa_scores(h, clusters)?)?
        };
        Ok(HyperPoint { kappa, ..h })
    }

    /// Step 1: (c, g) from its conditional given kappa_0.
    fn draw_scale<R: Rng + ?Sized>(
        &self,
        h: HyperPoint,
        clusters: &[WeightedStats],
        rng: &mut R,
    ) -> Result<(usize, usize)> {
        let mut logp = self.scale_scores(h, clusters)?;
        let k = checked_draw(&mut logp, rng)?;
        Ok((k % self.c_grid.len(), k / self.c_grid.len()))
    }

    /// Step 2: kappa_0 from its conditional given (c, g).
    fn draw_kappa<R: Rng + ?Sized>(
        &self,
        h: HyperPoint,
        clusters: &[WeightedStats],
        rng: &mut R,
    ) -> Result<usize> {
        if self.kappa_grid.len() == 1 {
            // One value (the default): nothing to compute, but the same one
            // uniform draw as a longer grid takes, so that the random stream does
            // not depend on the grid's length.
            return checked_draw(&mut [0.0], rng);
        }
        let mut logp = self.kappa_scores(h, clusters)?;
        checked_draw(&mut logp, rng)
    }

    /// ln p(c, g | z, kappa_0) + const over the grid, c fastest (step 1).
    fn scale_scores(&self, h: HyperPoint, clusters: &[WeightedStats]) -> Result<Vec<f64>> {
        let d = self.dim();
        let kappa_0 = self.kappa_grid[h.kappa];
        // The eigenvalues of D^-1/2 B_k D^-1/2, per cluster.
        let mut lambdas: Vec<Vec<f64>> = Vec::with_capacity(clusters.len());
        let mut m = DMatrix::<f64>::zeros(d, d);
        let mut u = vec![0.0; d];
        for st in clusters {
            let beta = self.beta(kappa_0, st, &mut u);
            let s = st.scatter();
            for i in 0..d {
                for j in 0..d {
                    let b = s[i * d + j] + beta * u[i] * u[j];
                    m[(i, j)] = b / (self.shape[i] * self.shape[j]).sqrt();
                }
            }
            let eig = m.clone().symmetric_eigenvalues();
            // B_k is positive semi-definite; rounding may leave tiny negatives.
            lambdas.push(eig.iter().map(|&l| l.max(0.0)).collect());
        }
        let df = d as f64;
        let mut logp = Vec::with_capacity(self.c_grid.len() * self.g_grid.len());
        for &g in &self.g_grid {
            let nu_0 = df + 1.0 + g;
            let gamma_terms: f64 = clusters
                .iter()
                .map(|st| ln_mv_gamma(d, (nu_0 + st.weight()) / 2.0) - ln_mv_gamma(d, nu_0 / 2.0))
                .sum();
            for &c in &self.c_grid {
                let t = c * g;
                let ln_t = t.ln();
                let mut lp = gamma_terms;
                for (st, lam) in clusters.iter().zip(&lambdas) {
                    let ln_det: f64 = lam.iter().map(|&l| (t + l).ln()).sum();
                    lp += (nu_0 * df / 2.0) * ln_t - ((nu_0 + st.weight()) / 2.0) * ln_det;
                }
                logp.push(lp);
            }
        }
        Ok(logp)
    }

    /// ln p(kappa_0 | z, c, g) + const over the grid (step 2).
    fn kappa_scores(&self, h: HyperPoint, clusters: &[WeightedStats]) -> Result<Vec<f64>> {
        let d = self.dim();
        let (c, g, _) = self.values(h);
        let nu_0 = d as f64 + 1.0 + g;
        // Per cluster: (W_k, q_k = u_k^T (Psi_0 + S_k)^-1 u_k).
        let mut terms = Vec::with_capacity(clusters.len());
        let mut a = vec![0.0; d * d];
        let mut u = vec![0.0; d];
        let mut work = vec![0.0; d];
        for st in clusters {
            a.copy_from_slice(st.scatter());
            for j in 0..d {
                a[j * d + j] += c * g * self.shape[j];
            }
            for (uj, (xj, mj)) in u.iter_mut().zip(st.mean().iter().zip(&self.mu_0)) {
                *uj = xj - mj;
            }
            let q = Cholesky::new(&a, d)?.inv_quad_form(&u, &mut work);
            terms.push((st.weight(), q));
        }
        let df = d as f64;
        Ok(self
            .kappa_grid
            .iter()
            .map(|&kappa| {
                terms
                    .iter()
                    .map(|&(w, q)| {
                        let beta = kappa * w / (kappa + w);
                        (df / 2.0) * (kappa / (kappa + w)).ln()
                            - ((nu_0 + w) / 2.0) * (beta * q).ln_1p()
                    })
                    .sum()
            })
            .collect())
    }

    /// beta = kappa_0 W / (kappa_0 + W) of a cluster, with u = x_bar - mu_0
    /// written to `u`.
    fn beta(&self, kappa_0: f64, st: &WeightedStats, u: &mut [f64]) -> f64 {
        for (uj, (xj, mj)) in u.iter_mut().zip(st.mean().iter().zip(&self.mu_0)) {
            *uj = xj - mj;
        }
        let w = st.weight();
        kappa_0 * w / (kappa_0 + w)
    }
}

/// The index of the grid value nearest `v` on a log scale.
fn nearest(grid: &[f64], v: f64) -> usize {
    let mut best = 0;
    for (i, g) in grid.iter().enumerate() {
        if (g.ln() - v.ln()).abs() < (grid[best].ln() - v.ln()).abs() {
            best = i;
        }
    }
    best
}

/// The index of the largest of log probabilities that must not all be -inf or NaN
/// (ties: the first).
fn argmax(logp: &[f64]) -> Result<usize> {
    check_scores(logp)?;
    let mut best = 0;
    for (i, v) in logp.iter().enumerate() {
        if *v > logp[best] {
            best = i;
        }
    }
    Ok(best)
}

/// An error when no score is finite or any is NaN.
fn check_scores(logp: &[f64]) -> Result<()> {
    if logp.iter().any(|v| v.is_nan()) || !logp.iter().any(|v| v.is_finite()) {
        return Err(Error::numerical(
            "the hyperparameters' conditional is not finite on any grid point",
        ));
    }
    Ok(())
}

/// A draw from unnormalised log probabilities that must not all be -inf or NaN.
fn checked_draw<R: Rng + ?Sized>(logp: &mut [f64], rng: &mut R) -> Result<usize> {
    check_scores(logp)?;
    Ok(sample_log_categorical(logp, rng))
}

/// The base measure a fit starts from: a fixed NIW prior, or a hyperprior whose
/// hyperparameters the fit learns.
#[derive(Debug, Clone, PartialEq)]
pub enum BaseMeasure {
    /// A fixed prior.
    Fixed(NiwPrior),
    /// A prior learned from the data under a hyperprior.
    Learned(NiwHyperprior),
}

impl From<NiwPrior> for BaseMeasure {
    fn from(p: NiwPrior) -> Self {
        BaseMeasure::Fixed(p)
    }
}

impl From<NiwHyperprior> for BaseMeasure {
    fn from(h: NiwHyperprior) -> Self {
        BaseMeasure::Learned(h)
    }
}

impl BaseMeasure {
    /// The dimension d.
    pub fn dim(&self) -> usize {
        match self {
            BaseMeasure::Fixed(p) => p.dim(),
            BaseMeasure::Learned(h) => h.dim(),
        }
    }

    /// The same base measure with its mean moved by sign * delta (`sign` is +1
    /// or -1): the fits' change of frame ([`crate::dpmm`]'s reference point).
    pub(crate) fn translated(self, delta: &[f64], sign: f64) -> Result<Self> {
        Ok(match self {
            BaseMeasure::Fixed(p) => BaseMeasure::Fixed(p.translated(delta, sign)?),
            BaseMeasure::Learned(h) => BaseMeasure::Learned(h.translated(delta, sign)?),
        })
    }

    /// The prior a fit starts from, and the hyperprior with its starting point if
    /// the prior is learned.
    pub fn start(self) -> Result<(NiwPrior, Option<(NiwHyperprior, HyperPoint)>)> {
        match self {
            BaseMeasure::Fixed(p) => Ok((p, None)),
            BaseMeasure::Learned(h) => {
                let at = h.start();
                Ok((h.prior(at)?, Some((h, at))))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

    fn small() -> NiwHyperprior {
        NiwHyperprior::new(
            vec![0.0, 1.0],
            vec![2.0, 0.5],
            vec![0.1, 0.5, 1.0],
            vec![1.0, 4.0],
            vec![0.01, 1.0],
            HyperPoint {
                c: 1,
                g: 0,
                kappa: 0,
            },
        )
        .unwrap()
    }

    /// The conditional of step 1 and 2 against the marginal likelihoods computed
    /// directly by NiwPrior: draws must follow exp(sum_k ln m(X_k | h)) over the grid.
    #[test]
    fn conditionals_match_the_direct_marginal_likelihoods() {
        let hp = small();
        let pts = [0.3, 1.2, -0.4, 0.9, 2.5, -1.0, 2.9, -0.7, 0.1, 1.5];
        let a = WeightedStats::from_points(&pts[..4], 2, None);
        let b = WeightedStats::from_points(&pts[4..], 2, Some(&[1.0, 2.5, 0.5]));
        let clusters = [a, b];
        let (nc, ng, nk) = (3, 2, 2);
        // Exact joint conditional over the whole grid.
        let mut exact = vec![0.0; nc * ng * nk];
        for c in 0..nc {
            for g in 0..ng {
                for kappa in 0..nk {
                    let h = HyperPoint { c, g, kappa };
                    let p = hp.prior(h).unwrap();
                    let lm: f64 = clusters
                        .iter()
                        .map(|st| p.log_marginal_likelihood(st).unwrap())
                        .sum();
                    exact[(kappa * ng + g) * nc + c] = lm;
                }
            }
        }
        // Step 1's conditional at fixed kappa, by frequencies of many draws.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for kappa in 0..nk {
            let mut freq = vec![0.0; nc * ng];
            let draws = 40_000;
            for _ in 0..draws {
                let (c, g) = hp
                    .draw_scale(HyperPoint { c: 0, g: 0, kappa }, &clusters, &mut rng)
                    .unwrap();
                freq[g * nc + c] += 1.0 / draws as f64;
            }
            let block = &exact[kappa * ng * nc..(kappa + 1) * ng * nc];
            let m = block.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let z: f64 = block.iter().map(|v| (v - m).exp()).sum();
            for (f, v) in freq.iter().zip(block) {
                let p = (v - m).exp() / z;
                assert!((f - p).abs() < 0.01, "step 1: {f} vs {p}");
            }
        }
        // Step 2's conditional at fixed (c, g).
        for c in 0..nc {
            for g in 0..ng {
                let mut freq = [0.0; 2];
                let draws = 20_000;
                for _ in 0..draws {
                    let k = hp
                        .draw_kappa(HyperPoint { c, g, kappa: 0 }, &clusters, &mut rng)
                        .unwrap();
                    freq[k] += 1.0 / draws as f64;
                }
                let v: Vec<f64> = (0..nk).map(|k| exact[(k * ng + g) * nc + c]).collect();
                let p1 = 1.0 / (1.0 + (v[0] - v[1]).exp());
                assert!((freq[1] - p1).abs() < 0.012, "step 2: {} vs {p1}", freq[1]);
            }
        }
    }

    #[test]
    fn defaults_start_at_the_volume_rule_and_bad_settings_are_errors() {
        let data = [0.0, 1.0, 2.0, 4.0, -1.0, 3.0];
        let hp = NiwHyperprior::from_data(&data, 2, None).unwrap();
        let (c, g, kappa) = hp.values(hp.start());
        assert!((c - 1.0 / 16.0).abs() < 1e-12 && g == 1.0 && (kappa - 0.01).abs() < 1e-12);
        let p = hp.prior(hp.start()).unwrap();
        let old = NiwPrior::from_data(&data, 2, None).unwrap();
        for (a, b) in p.psi_0().iter().zip(old.psi_0()) {
            assert!((a - b).abs() < 1e-12 * b.abs().max(1.0));
        }
        assert_eq!(p.nu_0(), old.nu_0());
        let h0 = HyperPoint {
            c: 0,
            g: 0,
            kappa: 0,
        };
        let bad = |shape: Vec<f64>, grid: Vec<f64>, start: HyperPoint| {
            NiwHyperprior::new(vec![0.0], shape, grid.clone(), grid.clone(), grid, start)
        };
        assert!(bad(vec![0.0], vec![1.0], h0).is_err());
        assert!(bad(vec![1.0], vec![], h0).is_err());
        assert!(bad(vec![1.0], vec![-1.0], h0).is_err());
        assert!(bad(vec![1.0], vec![1.0], HyperPoint { c: 1, ..h0 }).is_err());
        assert!(bad(vec![1.0], vec![1.0], h0).is_ok());
    }
}

//! The coordinate updates of [`ViState`] and the ELBO terms they compute
//! (Blei and Jordan 2006, eqs. 18-19 and section 4; Bishop 2006, 10.58-10.67):
//! the weighted first moments of q(z), then q(theta), q(v) and q(alpha) with the
//! terms of the ELBO that do not involve q(z), then q(z) with the rest of it.
//! Sums over points run in parallel over fixed chunks of [`CHUNK`] points,
//! reduced in chunk order.

use super::{ComponentTerms, ViState};
use crate::dpmm::concentration::Concentration;
use crate::dpmm::vi::CHUNK;
use crate::error::{Error, Result};
use crate::linalg::{Cholesky, forward_solve_sq_norm};
use crate::niw::{NiwPosterior, WeightedStats};
use crate::special::{LN_2PI, digamma, ln_gamma, ln_mv_gamma, mv_digamma};
use rayon::prelude::*;

/// Sums of one chunk of points.
struct ChunkSums {
    lse: f64,
    nk: Vec<f64>,
    sx: Vec<f64>,
}

impl ViState {
    /// N_k and sum_i w_i r_ik x_i from the current responsibilities (chunked,
    /// fixed-order reduction).
    pub(super) fn first_moments(&mut self) {
        let (d, t) = (self.d, self.t);
        let sums: Vec<(Vec<f64>, Vec<f64>)> = self
            .q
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
        self.q.nk.iter_mut().for_each(|v| *v = 0.0);
        self.q.sx.iter_mut().for_each(|v| *v = 0.0);
        for (nk, sx) in &sums {
            add_into(&mut self.q.nk, nk);
            add_into(&mut self.q.sx, sx);
        }
    }

    /// When the prior is learned: the hyperparameters that maximise
    /// sum_k ln m(X_k) for the components' weighted statistics (N_k, x_bar_k and
    /// the packed lower triangle of S_k), [`crate::niw::NiwHyperprior::maximise`],
    /// and the prior set to them.
    fn update_hyperparameters(&mut self, xbar: &[f64], scatter: &[f64]) -> Result<()> {
        let Some((hp, at)) = self.hyper.as_ref().filter(|_| self.hyper_active) else {
            return Ok(());
        };
        let (d, t) = (self.d, self.t);
        let tri = d * (d + 1) / 2;
        let clusters: Vec<WeightedStats> = (0..t)
            .filter(|&k| self.q.nk[k] > 0.0)
            .map(|k| {
                let mut full = vec![0.0; d * d];
                let sk = &scatter[k * tri..(k + 1) * tri];
                let mut p = 0;
                for a in 0..d {
                    for b in 0..=a {
                        full[a * d + b] = sk[p];
                        full[b * d + a] = sk[p];
                        p += 1;
                    }
                }
                WeightedStats::from_parts(self.q.nk[k], xbar[k * d..(k + 1) * d].to_vec(), full)
            })
            .collect();
        let next = hp.maximise(*at, &clusters)?;
        if next != *at {
            self.prior = hp.prior(next)?;
        }
        if let Some((_, at)) = &mut self.hyper {
            *at = next;
        }
        Ok(())
    }

    /// Updates q(theta), q(v) and q(alpha) from the current q(z), and the ELBO terms
    /// that do not involve q(z).
    pub(super) fn update_globals(&mut self) -> Result<()> {
        let (d, t) = (self.d, self.t);
        // Weighted means and scatters (second pass, around the means).
        let xbar: Vec<f64> = (0..t * d)
            .map(|kj| {
                let k = kj / d;
                if self.q.nk[k] > 0.0 {
                    self.q.sx[kj] / self.q.nk[k]
                } else {
                    0.0
                }
            })
            .collect();
        let tri = d * (d + 1) / 2;
        let partial: Vec<Vec<f64>> = self
            .q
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

        self.update_hyperparameters(&xbar, &scatter)?;

        // q(theta_k): the NIW posterior (Murphy 2012, 4.210-4.213, n replaced by N_k).
        let prior = &self.prior;
        let (kappa_0, nu_0, mu_0, psi_0) =
            (prior.kappa_0(), prior.nu_0(), prior.mu_0(), prior.psi_0());
        for k in 0..t {
            let w = self.q.nk[k];
            let kappa_n = kappa_0 + w;
            let nu_n = nu_0 + w;
            let xb = &xbar[k * d..(k + 1) * d];
            let mu_n: Vec<f64> = (0..d)
                .map(|j| (kappa_0 * mu_0[j] + self.q.sx[k * d + j]) / kappa_n)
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
            self.q.posteriors[k] = NiwPosterior {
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
            tail += self.q.nk[k + 1];
            self.q.gamma1[k] = 1.0 + self.q.nk[k];
            self.q.gamma2[k] = e_alpha + tail;
        }
        let e_ln_1mv: Vec<f64> = (0..t - 1)
            .map(|k| digamma(self.q.gamma2[k]) - digamma(self.q.gamma1[k] + self.q.gamma2[k]))
            .collect();
        let e_ln_v: Vec<f64> = (0..t - 1)
            .map(|k| digamma(self.q.gamma1[k]) - digamma(self.q.gamma1[k] + self.q.gamma2[k]))
            .collect();
        let mut alpha_term = 0.0;
        let (e_alpha, e_ln_alpha) = match self.params.concentration {
            Concentration::Fixed(a) => (a, a.ln()),
            Concentration::GammaPrior { shape, rate, .. } => {
                let s1 = shape + (t - 1) as f64;
                let s2 = rate - e_ln_1mv.iter().sum::<f64>();
                self.q.alpha_shape = s1;
                self.q.alpha_rate = s2;
                alpha_term = -kl_gamma(s1, s2, shape, rate);
                (s1 / s2, digamma(s1) - s2.ln())
            }
        };

        // Stick terms: E ln p(v_k | alpha) - E ln q(v_k).
        let mut stick_term = 0.0;
        for k in 0..t - 1 {
            let (g1, g2) = (self.q.gamma1[k], self.q.gamma2[k]);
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
            let post = &self.q.posteriors[k];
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
        self.q.terms = terms;
        self.q.global_terms = stick_term + alpha_term - kl_sum;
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
    pub(super) fn update_responsibilities(&mut self) -> f64 {
        let (d, t) = (self.d, self.t);
        let tri = d * (d + 1) / 2;
        let stride = d + tri + 2;
        let mut table = vec![0.0; t * stride];
        for (k, row) in table.chunks_mut(stride).enumerate() {
            row[..d].copy_from_slice(&self.q.posteriors[k].mu_n);
            crate::linalg::invert_lower_packed(
                self.q.terms[k].chol.as_slice(),
                d,
                &mut row[d..d + tri],
            );
            row[d + tri] = self.q.terms[k].constant;
            row[d + tri + 1] = self.q.terms[k].half_nu;
        }
        let table = &table;
        let sums: Vec<ChunkSums> = self
            .q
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
                let (mut diff, mut y) = (vec![0.0; d], vec![0.0; d]);
                for (i, &wi) in w.iter().enumerate() {
                    let xi = &x[i * d..(i + 1) * d];
                    let ri = &mut r[i * t..(i + 1) * t];
                    let mut max = f64::NEG_INFINITY;
                    for (rk, row) in ri.iter_mut().zip(table.chunks_exact(stride)) {
                        let q = inv_factor_quad(xi, &row[..d], &row[d..d + tri], &mut diff, &mut y);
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
        self.q.nk.iter_mut().for_each(|v| *v = 0.0);
        self.q.sx.iter_mut().for_each(|v| *v = 0.0);
        let mut lse = 0.0;
        for s in &sums {
            lse += s.lse;
            add_into(&mut self.q.nk, &s.nk);
            add_into(&mut self.q.sx, &s.sx);
        }
        lse
    }
}

/// ||M (x - m)||^2 for M = L^{-1} packed by columns (see
/// [`crate::linalg::invert_lower_packed`]); `diff` and `y` are scratch of length d.
#[inline(always)]
fn inv_factor_quad(x: &[f64], m: &[f64], inv_l: &[f64], diff: &mut [f64], y: &mut [f64]) -> f64 {
    match x.len() {
        2 => {
            let (a, b) = (x[0] - m[0], x[1] - m[1]);
            let (y0, y1) = (inv_l[0] * a, inv_l[1] * a + inv_l[2] * b);
            y0 * y0 + y1 * y1
        }
        _ => {
            for ((r, &xj), &mj) in diff.iter_mut().zip(x).zip(m) {
                *r = xj - mj;
            }
            crate::linalg::lower_packed_sq_norm(inv_l, diff, y)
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

/// KL(Gamma(a_p, b_p) || Gamma(a_q, b_q)), shape-rate parametrisation.
fn kl_gamma(ap: f64, bp: f64, aq: f64, bq: f64) -> f64 {
    (ap - aq) * digamma(ap) - ln_gamma(ap)
        + ln_gamma(aq)
        + aq * (bp.ln() - bq.ln())
        + ap * (bq - bp) / bp
}

#[cfg(test)]
mod tests {
    use crate::dpmm::concentration::Concentration;
    use crate::dpmm::vi::fixtures::params;
    use crate::dpmm::vi::{ViInit, ViParams, ViState, fit_vi};
    use crate::niw::{NiwPrior, WeightedStats};
    use crate::special::{ln_gamma, log_sum_exp};
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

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
}

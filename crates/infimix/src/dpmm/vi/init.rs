//! The starting responsibilities ([`ViInit`]): weighted k-means++ seeding with
//! Lloyd iterations, a flat Dirichlet draw per point, or given ones.

use super::ViInit;
use crate::dpmm::sq_dist;
use crate::error::{Error, Result};
use crate::linalg::forward_solve_sq_norm;
use crate::niw::NiwPrior;
use rand::{Rng, RngExt};

/// The starting responsibilities r_ik (n x T, row-major) that `init` asks for,
/// drawn from `rng` when it is random.
pub(super) fn initial_responsibilities<R: Rng + ?Sized>(
    init: &ViInit,
    prior: &NiwPrior,
    data: &[f64],
    weights: &[f64],
    t: usize,
    rng: &mut R,
) -> Result<Vec<f64>> {
    let n = weights.len();
    Ok(match init {
        ViInit::KMeansPlusPlus { lloyd_iters } => {
            kmeans_pp_responsibilities(prior, data, weights, t, *lloyd_iters, rng)
        }
        ViInit::Random => random_responsibilities(n, t, rng),
        ViInit::Responsibilities(r) => given_responsibilities(r, n, t)?,
    })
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

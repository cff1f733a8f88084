//! Distribution tests for `infimix::dist`: densities against closed forms,
//! statrs and scipy reference values, normalisation by quadrature, and the
//! samplers against their known moments and marginal laws (KS tests).
//!
//! Every test uses a fixed seed. Moment checks allow 5 standard errors; KS
//! tests require p > 1e-4. Each would fail for the usual wrong formulas
//! (a wrong chi-square degree in the Bartlett factor, `u` instead of `u / nu`
//! in the Student-t mixture, a covariance used where its factor belongs, a
//! missing normalising term).

use infimix::dist::Multivariate;
use infimix::dist::mvnormal::MvNormal;
use infimix::dist::mvt::MvStudentT;
use infimix::dist::wishart::{InverseWishart, Wishart};
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use rand_distr::Distribution as _;
use statrs::distribution::{
    ChiSquared, Continuous, ContinuousCDF, FisherSnedecor, InverseGamma, Normal, StudentsT,
};
use statrs::stats_tests::NaNPolicy;
use statrs::stats_tests::ks_test::{KSOneSampleAlternativeMethod, ks_onesample};

const P_MIN: f64 = 1e-4;
const K_SE: f64 = 5.0;

fn psi3() -> DMatrix<f64> {
    DMatrix::from_row_slice(3, 3, &[2.0, 0.5, -0.3, 0.5, 1.0, 0.2, -0.3, 0.2, 1.5])
}

fn ks_p<D: ContinuousCDF<f64, f64>>(data: Vec<f64>, dist: &D) -> f64 {
    ks_onesample(
        data,
        dist,
        KSOneSampleAlternativeMethod::TwoSidedAsymptotic,
        NaNPolicy::Error,
    )
    .unwrap()
    .1
}

fn assert_ks<D: ContinuousCDF<f64, f64>>(what: &str, data: Vec<f64>, dist: &D) {
    let p = ks_p(data, dist);
    assert!(p > P_MIN, "{what}: KS p-value {p:e} <= {P_MIN:e}");
}

/// Sample mean, variance (1/n) and the standard error of the variance (from
/// the sample fourth central moment).
struct Moments {
    mean: f64,
    var: f64,
    se_var: f64,
}

fn moments(x: &[f64]) -> Moments {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    let m4 = x.iter().map(|v| (v - mean).powi(4)).sum::<f64>() / n;
    Moments {
        mean,
        var,
        se_var: ((m4 - var * var) / n).sqrt(),
    }
}

fn assert_close(what: &str, est: f64, truth: f64, se: f64) {
    assert!(
        (est - truth).abs() <= K_SE * se,
        "{what}: estimate {est} vs truth {truth}, {:.2} standard errors ({se:e}) apart",
        (est - truth).abs() / se
    );
}

/// `(x - mu)^T m (x - mu)`.
fn centred_quad(x: &[f64], mu: &[f64], m: &DMatrix<f64>) -> f64 {
    let c: Vec<f64> = x.iter().zip(mu).map(|(a, b)| a - b).collect();
    quad(&c, m)
}

fn quad(a: &[f64], m: &DMatrix<f64>) -> f64 {
    let v = DMatrix::from_column_slice(a.len(), 1, a);
    (v.transpose() * m * &v)[(0, 0)]
}

/// Trapezoid rule in the substitution `x_k = c_k + s_k sinh(u_k)`, `u_k` in
/// `[-u_max, u_max]`: integrates a 2-D density with heavy tails.
fn integrate_2d(c: [f64; 2], s: [f64; 2], u_max: f64, h: f64, f: impl Fn(&[f64]) -> f64) -> f64 {
    let n = (u_max / h).round() as i64;
    let mut total = 0.0;
    for i in -n..=n {
        let u = i as f64 * h;
        let (x0, j0) = (c[0] + s[0] * u.sinh(), s[0] * u.cosh());
        for k in -n..=n {
            let v = k as f64 * h;
            let (x1, j1) = (c[1] + s[1] * v.sinh(), s[1] * v.cosh());
            total += f(&[x0, x1]).exp() * j0 * j1;
        }
    }
    total * h * h
}

// ---------------------------------------------------------------- MvNormal

#[test]
fn mvnormal_log_pdf_d1_matches_statrs_normal() {
    let n = MvNormal::new(vec![1.3], &DMatrix::from_element(1, 1, 2.25)).unwrap();
    let reference = Normal::new(1.3, 1.5).unwrap();
    for x in [-4.0, -0.2, 1.3, 2.0, 9.5] {
        let a = n.log_pdf(&[x]);
        let b = reference.ln_pdf(x);
        assert!((a - b).abs() < 1e-12, "x = {x}: {a} vs {b}");
    }
}

#[test]
fn mvnormal_log_pdf_d3_matches_scipy() {
    // scipy.stats.multivariate_normal(mean=[.5, 0, 1], cov=psi3).logpdf([.3, -1.2, 2])
    let n = MvNormal::new(vec![0.5, 0.0, 1.0], &psi3()).unwrap();
    let a = n.log_pdf(&[0.3, -1.2, 2.0]);
    assert!((a - -4.606868384147755).abs() < 1e-12, "{a}");
}

#[test]
fn mvnormal_density_integrates_to_one_in_d2() {
    let cov = DMatrix::from_row_slice(2, 2, &[2.0, 0.9, 0.9, 1.0]);
    let n = MvNormal::new(vec![0.5, -1.0], &cov).unwrap();
    let z = integrate_2d([0.5, -1.0], [2f64.sqrt(), 1.0], 4.0, 0.02, |x| n.log_pdf(x));
    assert!((z - 1.0).abs() < 1e-6, "integral {z}");
}

#[test]
fn mvnormal_samples_have_the_right_mean_covariance_and_marginals() {
    let mu = [0.5, -1.0, 2.0];
    let sigma = psi3();
    let n = MvNormal::new(mu.to_vec(), &sigma).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let draws: Vec<Vec<f64>> = (0..20_000).map(|_| n.sample(&mut rng)).collect();
    let nn = draws.len() as f64;
    for i in 0..3 {
        let xi: Vec<f64> = draws.iter().map(|x| x[i]).collect();
        let m = moments(&xi);
        assert_close(
            &format!("mean {i}"),
            m.mean,
            mu[i],
            (sigma[(i, i)] / nn).sqrt(),
        );
        for j in 0..=i {
            // E[(x_i - mu_i)(x_j - mu_j)] = Sigma_ij, Var = Sigma_ii Sigma_jj + Sigma_ij^2.
            let c = draws
                .iter()
                .map(|x| (x[i] - mu[i]) * (x[j] - mu[j]))
                .sum::<f64>()
                / nn;
            let se = ((sigma[(i, i)] * sigma[(j, j)] + sigma[(i, j)].powi(2)) / nn).sqrt();
            assert_close(&format!("cov {i}{j}"), c, sigma[(i, j)], se);
        }
    }
    // a^T x ~ N(a^T mu, a^T Sigma a): checks the factor, not only the diagonal.
    let a = [1.0, -2.0, 0.5];
    let proj: Vec<f64> = draws[..5000]
        .iter()
        .map(|x| x.iter().zip(&a).map(|(u, v)| u * v).sum())
        .collect();
    let loc: f64 = mu.iter().zip(&a).map(|(u, v)| u * v).sum();
    let reference = Normal::new(loc, quad(&a, &sigma).sqrt()).unwrap();
    assert_ks("a^T x", proj, &reference);
    // (x - mu)^T Sigma^-1 (x - mu) ~ chi2(d): the joint law, not only marginals.
    let prec = sigma.clone().try_inverse().unwrap();
    let q: Vec<f64> = draws[5000..10_000]
        .iter()
        .map(|x| centred_quad(x, &mu, &prec))
        .collect();
    assert_ks("Mahalanobis", q, &ChiSquared::new(3.0).unwrap());
}

// ------------------------------------------------------------- MvStudentT

#[test]
fn mvt_log_pdf_d1_matches_statrs_students_t() {
    for nu in [0.7, 2.5, 30.0] {
        let t = MvStudentT::new(nu, vec![-0.4], &DMatrix::from_element(1, 1, 1.69)).unwrap();
        let reference = StudentsT::new(-0.4, 1.3, nu).unwrap();
        for x in [-20.0, -1.0, -0.4, 0.3, 4.0] {
            let a = t.log_pdf(&[x]);
            let b = reference.ln_pdf(x);
            assert!((a - b).abs() < 1e-10, "nu = {nu}, x = {x}: {a} vs {b}");
        }
    }
}

#[test]
fn mvt_log_pdf_d3_matches_scipy() {
    // scipy.stats.multivariate_t(loc=[.5, 0, 1], shape=psi3, df).logpdf([.3, -1.2, 2])
    for (nu, expect) in [(2.7, -5.010739389819941), (0.6, -5.690803591080238)] {
        let t = MvStudentT::new(nu, vec![0.5, 0.0, 1.0], &psi3()).unwrap();
        let a = t.log_pdf(&[0.3, -1.2, 2.0]);
        assert!((a - expect).abs() < 1e-12, "nu = {nu}: {a} vs {expect}");
    }
}

#[test]
fn mvt_density_integrates_to_one_in_d2() {
    // Heavy tails (nu = 2.5): the sinh substitution reaches |x| ~ 8e4, where
    // the missing mass is ~1e-12.
    let scale = DMatrix::from_row_slice(2, 2, &[2.0, -0.9, -0.9, 1.0]);
    let t = MvStudentT::new(2.5, vec![0.5, -1.0], &scale).unwrap();
    let z = integrate_2d([0.5, -1.0], [2f64.sqrt(), 1.0], 12.0, 0.03, |x| {
        t.log_pdf(x)
    });
    assert!((z - 1.0).abs() < 1e-6, "integral {z}");
}

#[test]
fn mvt_sampled_marginals_are_student_t() {
    let nu = 3.3;
    let mu = [0.5, -1.0, 2.0];
    let sigma = psi3();
    let t = MvStudentT::new(nu, mu.to_vec(), &sigma).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let draws: Vec<Vec<f64>> = (0..5000).map(|_| t.sample(&mut rng)).collect();
    for i in 0..3 {
        let xi: Vec<f64> = draws.iter().map(|x| x[i]).collect();
        let reference = StudentsT::new(mu[i], sigma[(i, i)].sqrt(), nu).unwrap();
        assert_ks(&format!("x_{i}"), xi, &reference);
    }
    // a^T x ~ t_nu(a^T mu, sqrt(a^T Sigma a)).
    let a = [1.0, -2.0, 0.5];
    let proj: Vec<f64> = draws
        .iter()
        .map(|x| x.iter().zip(&a).map(|(u, v)| u * v).sum())
        .collect();
    let loc: f64 = mu.iter().zip(&a).map(|(u, v)| u * v).sum();
    let reference = StudentsT::new(loc, quad(&a, &sigma).sqrt(), nu).unwrap();
    assert_ks("a^T x", proj, &reference);
    // (x - mu)^T Sigma^-1 (x - mu) / d ~ F(d, nu) (Murphy 2012, section 2.5.3 / Kotz & Nadarajah 2004).
    let prec = sigma.clone().try_inverse().unwrap();
    let q: Vec<f64> = draws
        .iter()
        .map(|x| centred_quad(x, &mu, &prec) / 3.0)
        .collect();
    assert_ks("Mahalanobis / d", q, &FisherSnedecor::new(3.0, nu).unwrap());
    // The mean of x (nu > 1), with Var(x_i) = nu / (nu - 2) Sigma_ii.
    for i in 0..3 {
        let xi: Vec<f64> = draws.iter().map(|x| x[i]).collect();
        let m = moments(&xi);
        let sd = (nu / (nu - 2.0) * sigma[(i, i)] / draws.len() as f64).sqrt();
        assert_close(&format!("mean {i}"), m.mean, mu[i], sd);
    }
}

// ---------------------------------------------------------------- Wishart

#[test]
fn wishart_log_pdf_d1_is_a_scaled_chi_square() {
    // Wi(x | s, nu) = chi2_pdf(x / s; nu) / s.
    for (nu, s) in [(0.5, 1.0), (3.7, 2.5), (11.2, 0.3)] {
        let w = Wishart::new(nu, &DMatrix::from_element(1, 1, s)).unwrap();
        let reference = ChiSquared::new(nu).unwrap();
        for x in [0.05, 0.7, 3.0, 12.0] {
            let a = w.log_pdf(&DMatrix::from_element(1, 1, x)).unwrap();
            let b = reference.ln_pdf(x / s) - s.ln();
            assert!(
                (a - b).abs() < 1e-10,
                "nu = {nu}, s = {s}, x = {x}: {a} vs {b}"
            );
        }
    }
}

#[test]
fn wishart_log_pdf_d3_matches_scipy() {
    // scipy.stats.wishart(df, scale=psi3).logpdf(X)
    let x = DMatrix::from_row_slice(3, 3, &[5.0, 1.0, -0.5, 1.0, 3.0, 0.4, -0.5, 0.4, 4.0]);
    let s = DMatrix::from_row_slice(3, 3, &[1.2, 0.1, 0.3, 0.1, 0.8, -0.2, 0.3, -0.2, 2.0]);
    for (nu, at, expect) in [
        (3.7, &x, -12.008100752481887),
        (2.5, &s, -8.873220566507445),
    ] {
        let a = Wishart::new(nu, &psi3()).unwrap().log_pdf(at).unwrap();
        assert!((a - expect).abs() < 1e-11, "nu = {nu}: {a} vs {expect}");
    }
}

#[test]
fn wishart_mean_and_variance_with_real_dof() {
    // d = 3, nu = 3.7: E[W] = nu Psi, Var(W_ij) = nu (Psi_ij^2 + Psi_ii Psi_jj).
    let nu = 3.7;
    let psi = psi3();
    let w = Wishart::new(nu, &psi).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let draws: Vec<DMatrix<f64>> = (0..20_000).map(|_| w.sample(&mut rng)).collect();
    for i in 0..3 {
        for j in 0..=i {
            let xij: Vec<f64> = draws.iter().map(|m| m[(i, j)]).collect();
            let m = moments(&xij);
            let var = nu * (psi[(i, j)].powi(2) + psi[(i, i)] * psi[(j, j)]);
            let se = (var / xij.len() as f64).sqrt();
            assert_close(&format!("E W_{i}{j}"), m.mean, nu * psi[(i, j)], se);
            assert_close(&format!("Var W_{i}{j}"), m.var, var, m.se_var);
        }
    }
}

#[test]
fn wishart_diagonal_and_quadratic_forms_are_chi_square() {
    // W_ii / Psi_ii ~ chi2(nu); more generally a^T W a / a^T Psi a ~ chi2(nu).
    // nu = 2.3 in d = 3 puts chi2(0.3) on the last Bartlett diagonal.
    let psi = psi3();
    for (seed, nu) in [(31, 3.7), (32, 2.3)] {
        let w = Wishart::new(nu, &psi).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let draws: Vec<DMatrix<f64>> = (0..5000).map(|_| w.sample(&mut rng)).collect();
        let reference = ChiSquared::new(nu).unwrap();
        for i in 0..3 {
            let r: Vec<f64> = draws.iter().map(|m| m[(i, i)] / psi[(i, i)]).collect();
            assert_ks(&format!("nu = {nu}: W_{i}{i} / Psi_{i}{i}"), r, &reference);
        }
        let a = [1.0, -2.0, 0.5];
        let qp = quad(&a, &psi);
        let r: Vec<f64> = draws.iter().map(|m| quad(&a, m) / qp).collect();
        assert_ks(&format!("nu = {nu}: a^T W a / a^T Psi a"), r, &reference);
    }
}

// -------------------------------------------------------- InverseWishart

#[test]
fn inverse_wishart_log_pdf_d1_is_an_inverse_gamma() {
    // IW(x | psi, nu) = IG(x | nu / 2, psi / 2) (shape, scale).
    for (nu, psi) in [(0.5, 1.0), (3.7, 2.5), (11.2, 0.3)] {
        let iw = InverseWishart::new(nu, &DMatrix::from_element(1, 1, psi)).unwrap();
        let reference = InverseGamma::new(nu / 2.0, psi / 2.0).unwrap();
        for x in [0.05, 0.7, 3.0, 12.0] {
            let a = iw.log_pdf(&DMatrix::from_element(1, 1, x)).unwrap();
            let b = reference.ln_pdf(x);
            assert!(
                (a - b).abs() < 1e-10,
                "nu = {nu}, psi = {psi}, x = {x}: {a} vs {b}"
            );
        }
    }
}

#[test]
fn inverse_wishart_log_pdf_d1_integrates_to_one() {
    // x = e^u, dx = e^u du; trapezoid on u in [-40, 40].
    let iw = InverseWishart::new(3.7, &DMatrix::from_element(1, 1, 2.5)).unwrap();
    let h = 0.01;
    let z: f64 = (-4000..=4000)
        .map(|k| {
            let u = k as f64 * h;
            (iw.log_pdf(&DMatrix::from_element(1, 1, u.exp())).unwrap() + u).exp()
        })
        .sum::<f64>()
        * h;
    assert!((z - 1.0).abs() < 1e-8, "integral {z}");
}

#[test]
fn inverse_wishart_log_pdf_d3_matches_scipy() {
    // scipy.stats.invwishart(df, scale=psi3).logpdf(S)
    let x = DMatrix::from_row_slice(3, 3, &[5.0, 1.0, -0.5, 1.0, 3.0, 0.4, -0.5, 0.4, 4.0]);
    let s = DMatrix::from_row_slice(3, 3, &[1.2, 0.1, 0.3, 0.1, 0.8, -0.2, 0.3, -0.2, 2.0]);
    for (nu, at, expect) in [(4.3, &s, -8.51067463882411), (2.2, &x, -18.55092542884075)] {
        let a = InverseWishart::new(nu, &psi3())
            .unwrap()
            .log_pdf(at)
            .unwrap();
        assert!((a - expect).abs() < 1e-11, "nu = {nu}: {a} vs {expect}");
    }
}

#[test]
fn inverse_wishart_mean_and_variance() {
    // d = 3, nu = 15.5: E[Sigma] = Psi / (nu - d - 1),
    // Var(Sigma_ij) = ((nu - d + 1) Psi_ij^2 + (nu - d - 1) Psi_ii Psi_jj)
    //                 / ((nu - d) (nu - d - 1)^2 (nu - d - 3)).
    let nu = 15.5;
    let d = 3.0;
    let psi = psi3();
    let iw = InverseWishart::new(nu, &psi).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let draws: Vec<DMatrix<f64>> = (0..20_000).map(|_| iw.sample(&mut rng)).collect();
    let mean = iw.mean().unwrap();
    for i in 0..3 {
        for j in 0..=i {
            let xij: Vec<f64> = draws.iter().map(|m| m[(i, j)]).collect();
            let m = moments(&xij);
            let var = ((nu - d + 1.0) * psi[(i, j)].powi(2)
                + (nu - d - 1.0) * psi[(i, i)] * psi[(j, j)])
                / ((nu - d) * (nu - d - 1.0).powi(2) * (nu - d - 3.0));
            let se = (var / xij.len() as f64).sqrt();
            assert_close(&format!("E Sigma_{i}{j}"), m.mean, mean[(i, j)], se);
            assert!((mean[(i, j)] - psi[(i, j)] / (nu - d - 1.0)).abs() < 1e-14);
            assert_close(&format!("Var Sigma_{i}{j}"), m.var, var, m.se_var);
        }
    }
}

#[test]
fn inverse_wishart_marginals_are_inverse_chi_square() {
    // Sigma ~ IW_d(Psi, nu) gives a^T Sigma a ~ IW_1(a^T Psi a, nu - d + 1), i.e.
    // a^T Psi a / a^T Sigma a ~ chi2(nu - d + 1) (so Psi_ii / Sigma_ii too), and
    // Sigma^-1 ~ W(Psi^-1, nu): (Sigma^-1)_ii / (Psi^-1)_ii ~ chi2(nu).
    let psi = psi3();
    let psi_inv = psi.clone().try_inverse().unwrap();
    for (seed, nu) in [(51, 2.6), (52, 7.3)] {
        let iw = InverseWishart::new(nu, &psi).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let draws: Vec<DMatrix<f64>> = (0..5000).map(|_| iw.sample(&mut rng)).collect();
        let marginal = ChiSquared::new(nu - 2.0).unwrap();
        let full = ChiSquared::new(nu).unwrap();
        for i in 0..3 {
            let r: Vec<f64> = draws.iter().map(|m| psi[(i, i)] / m[(i, i)]).collect();
            assert_ks(
                &format!("nu = {nu}: Psi_{i}{i} / Sigma_{i}{i}"),
                r,
                &marginal,
            );
            let r: Vec<f64> = draws
                .iter()
                .map(|m| m.clone().try_inverse().unwrap()[(i, i)] / psi_inv[(i, i)])
                .collect();
            assert_ks(&format!("nu = {nu}: (Sigma^-1)_{i}{i}"), r, &full);
        }
        let a = [1.0, -2.0, 0.5];
        let qp = quad(&a, &psi);
        let r: Vec<f64> = draws.iter().map(|m| qp / quad(&a, m)).collect();
        assert_ks(&format!("nu = {nu}: a^T Psi a / a^T Sigma a"), r, &marginal);
    }
}

#[test]
fn inverse_wishart_d1_sampler_is_an_inverse_gamma() {
    let (nu, psi) = (3.7, 2.5);
    let iw = InverseWishart::new(nu, &DMatrix::from_element(1, 1, psi)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(61);
    let r: Vec<f64> = (0..5000).map(|_| iw.sample(&mut rng)[(0, 0)]).collect();
    assert_ks("IW_1", r, &InverseGamma::new(nu / 2.0, psi / 2.0).unwrap());
}

//! Tests of REPS: the dual and its weights, the weighted Gaussian fit, the
//! Gaussian search distribution, and the `reps` algorithm (one Gaussian).

use super::common;

use common::Quadratic;
use infimix::Error;
use infimix::problems::{Bounds, Problem};
use infimix::search::algorithms::reps::{Reps, RepsParams, RepsSaved, StartParams};
use infimix::search::ask_tell::{AskTell, StopReason};
use infimix::search::gaussian::GaussianSearch;
use infimix::search::params::ConvergenceParams;
use infimix::search::reps::{RepsDual, RepsRegime, solve_reps, weighted_gaussian_fit};
use infimix::search::session::{RunOptions, run};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

fn rewards(n: usize, seed: u64, kind: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let u: f64 = rng.random();
            match kind {
                0 => u,                      // uniform
                1 => -1e3 * u * u,           // skewed, large scale
                2 => (10.0 * u).floor(),     // many ties
                _ => 1e-6 * (u - 0.5) + 5e8, // tiny spread, large offset
            }
        })
        .collect()
}

fn kl_uniform(p: &[f64]) -> f64 {
    let n = p.len() as f64;
    p.iter()
        .filter(|&&v| v > 0.0)
        .map(|&v| v * (n * v).ln())
        .sum()
}

#[test]
fn dual_solution_has_kl_epsilon() {
    for &n in &[10usize, 37, 200, 2000] {
        for kind in 0..4 {
            let r = rewards(n, 7 + n as u64, kind);
            for &eps in &[0.1, 0.5, 1.0, 2.0] {
                let dual = RepsDual::new(&r).unwrap();
                let sol = dual.solve(eps).unwrap();
                if eps >= dual.max_kl() {
                    assert_eq!(sol.regime, RepsRegime::Greedy);
                    continue;
                }
                assert_eq!(
                    sol.regime,
                    RepsRegime::Solved,
                    "n {n} kind {kind} eps {eps}"
                );
                assert!(sol.eta > 0.0 && sol.eta.is_finite());
                assert!(
                    (sol.kl - eps).abs() < 1e-6 * eps,
                    "n {n} kind {kind} eps {eps}: kl {}",
                    sol.kl
                );
                // The KL recomputed from the returned weights agrees.
                assert!((kl_uniform(&sol.weights) - eps).abs() < 1e-6 * eps);
                let total: f64 = sol.weights.iter().sum();
                assert!((total - 1.0).abs() < 1e-12);
                for (w, lw) in sol.weights.iter().zip(&sol.log_weights) {
                    assert!((w.ln() - lw).abs() < 1e-9 || *w == 0.0);
                }
                let ess = 1.0 / sol.weights.iter().map(|w| w * w).sum::<f64>();
                assert!((sol.ess - ess).abs() < 1e-9 * ess);
                assert!(sol.ess >= 1.0 && sol.ess <= n as f64 + 1e-9);
                assert!(
                    sol.iterations >= 1 && sol.iterations < 60,
                    "{}",
                    sol.iterations
                );
                // eta minimises the dual: g'(eta) = 0, g convex.
                let g = dual.value(sol.eta, eps);
                assert!(dual.value(sol.eta * 1.01, eps) >= g - 1e-12 * g.abs().max(1.0));
                assert!(dual.value(sol.eta * 0.99, eps) >= g - 1e-12 * g.abs().max(1.0));
            }
        }
    }
}

#[test]
fn shift_and_scale_invariance() {
    // Dyadic rewards (multiples of 2^-20 in [0, 1]), so that the shifted
    // rewards below are exact and only the solver's rounding remains.
    let r: Vec<f64> = rewards(300, 3, 0)
        .iter()
        .map(|u| (u * 1048576.0).floor() / 1048576.0)
        .collect();
    for eps in [0.1, 0.7, 2.0] {
        let base = solve_reps(&r, eps).unwrap();
        for shift in [-1024.0, 0.5, 12345.0, -3.0e6] {
            let rs: Vec<f64> = r.iter().map(|v| v + shift).collect();
            let s = solve_reps(&rs, eps).unwrap();
            for (a, b) in base.weights.iter().zip(&s.weights) {
                assert!((a - b).abs() <= 1e-12 * a, "shift {shift}: {a} {b}");
            }
            assert!((s.eta - base.eta).abs() <= 1e-12 * base.eta);
        }
        for c in [1e-6, 0.3, 7.0, 1e6, 1024.0] {
            let rs: Vec<f64> = r.iter().map(|v| v * c).collect();
            let s = solve_reps(&rs, eps).unwrap();
            for (a, b) in base.weights.iter().zip(&s.weights) {
                assert!((a - b).abs() <= 1e-12 * a, "c {c}: {a} {b}");
            }
            assert!(
                (s.eta - c * base.eta).abs() <= 1e-12 * c * base.eta,
                "c {c}"
            );
        }
    }
    // Non-dyadic rewards and a shift: equal up to the rounding of R + shift.
    let r = rewards(300, 4, 0);
    let base = solve_reps(&r, 0.7).unwrap();
    let rs: Vec<f64> = r.iter().map(|v| v + 1000.0).collect();
    let s = solve_reps(&rs, 0.7).unwrap();
    for (a, b) in base.weights.iter().zip(&s.weights) {
        assert!((a - b).abs() <= 1e-10 * a, "{a} {b}");
    }
}

#[test]
fn bad_inputs_are_errors() {
    assert!(matches!(solve_reps(&[], 0.5), Err(Error::InvalidInput(_))));
    for eps in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            solve_reps(&[1.0, 2.0], eps),
            Err(Error::InvalidParameter(_))
        ));
    }
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let err = solve_reps(&[1.0, 2.0, 3.0, bad, 4.0], 0.5).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, Error::InvalidInput(_)));
        assert!(msg.contains("index 3"), "{msg}");
    }
}

#[test]
fn degenerate_cases() {
    // One sample.
    let s = solve_reps(&[4.2], 0.5).unwrap();
    assert_eq!(s.weights, vec![1.0]);
    assert_eq!(s.log_weights, vec![0.0]);
    assert_eq!((s.eta, s.kl, s.ess), (0.0, 0.0, 1.0));
    assert_eq!(s.regime, RepsRegime::Greedy);
    // All equal.
    let s = solve_reps(&[3.0; 7], 0.5).unwrap();
    for w in &s.weights {
        assert!((w - 1.0 / 7.0).abs() < 1e-15);
    }
    assert_eq!(s.kl, 0.0);
    assert!((s.ess - 7.0).abs() < 1e-12);
    // epsilon >= ln(N / M): all mass on the maxima.
    let r = [1.0, 5.0, 2.0, 5.0, -1.0, 0.0];
    let s = solve_reps(&r, (3.0f64).ln()).unwrap();
    assert_eq!(s.regime, RepsRegime::Greedy);
    assert_eq!(s.weights, vec![0.0, 0.5, 0.0, 0.5, 0.0, 0.0]);
    assert!((s.kl - 3f64.ln()).abs() < 1e-15);
    assert_eq!(s.eta, 0.0);
    assert!(
        s.weights
            .iter()
            .chain(&[s.kl, s.ess, s.eta])
            .all(|v| v.is_finite())
    );
    // Just below the maximum it is solved, with a small eta.
    let s = solve_reps(&r, 3f64.ln() - 1e-3).unwrap();
    assert_eq!(s.regime, RepsRegime::Solved);
    assert!((s.kl - (3f64.ln() - 1e-3)).abs() < 1e-9);
    assert!(s.eta > 0.0 && s.eta < 1.0);
    // Large epsilon with N = 2000 distinct rewards.
    let r = rewards(2000, 1, 0);
    let s = solve_reps(&r, 2000f64.ln()).unwrap();
    assert_eq!(s.weights.iter().filter(|&&w| w > 0.0).count(), 1);
    // Tiny epsilon still converges.
    let s = solve_reps(&r, 1e-8).unwrap();
    assert!((s.kl - 1e-8).abs() < 1e-14, "{}", s.kl);
    // Huge reward magnitudes.
    let s = solve_reps(&[1e300, -1e300, 0.0], 0.3).unwrap();
    assert!((s.kl - 0.3).abs() < 1e-9);
    assert!(solve_reps(&[f64::MAX, -f64::MAX], 0.3).is_err());
}

#[test]
fn weighted_fit_matches_formula_and_regularises() {
    // Integer weights behave like copies, with the unbiased normaliser.
    let pts = [0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 1.0, 1.0];
    let w = [1.0, 2.0, 1.0, 0.5];
    let fit = weighted_gaussian_fit(&pts, 2, &w, &[1e-12, 1e-12]).unwrap();
    let sw: f64 = w.iter().sum();
    let mut mean = [0.0; 2];
    for i in 0..4 {
        for j in 0..2 {
            mean[j] += w[i] * pts[2 * i + j] / sw;
        }
    }
    let z = (sw * sw - w.iter().map(|v| v * v).sum::<f64>()) / sw;
    let mut cov = [0.0; 4];
    for i in 0..4 {
        for a in 0..2 {
            for b in 0..2 {
                cov[2 * a + b] +=
                    w[i] * (pts[2 * i + a] - mean[a]) * (pts[2 * i + b] - mean[b]) / z;
            }
        }
    }
    for (a, b) in fit.mean.iter().zip(&mean) {
        assert!((a - b).abs() < 1e-14);
    }
    for (a, b) in fit.cov.iter().zip(&cov) {
        assert!((a - b).abs() < 1e-14);
    }
    assert_eq!(fit.ridge_multiplier, 0.0);
    // Scale of the weights does not matter.
    let w2: Vec<f64> = w.iter().map(|v| v * 1e-200).collect();
    let fit2 = weighted_gaussian_fit(&pts, 2, &w2, &[1e-12, 1e-12]).unwrap();
    for k in 0..4 {
        assert!((fit.cov[k] - fit2.cov[k]).abs() < 1e-13);
    }
    // Collinear points: singular, regularised by the ridge.
    let line = [0.0, 0.0, 1.0, 1.0, 2.0, 2.0];
    let fit = weighted_gaussian_fit(&line, 2, &[1.0, 1.0, 1.0], &[1e-6, 1e-6]).unwrap();
    assert!(fit.ridge_multiplier >= 1.0);
    // All weight on one point: the covariance is the ridge.
    let fit = weighted_gaussian_fit(&line, 2, &[0.0, 3.0, 0.0], &[1e-6, 4e-6]).unwrap();
    assert_eq!(fit.mean, vec![1.0, 1.0]);
    assert_eq!(fit.cov, vec![1e-6, 0.0, 0.0, 4e-6]);
    assert!(weighted_gaussian_fit(&line, 2, &[0.0, 3.0, 0.0], &[0.0, 0.0]).is_err());
    // Errors.
    assert!(weighted_gaussian_fit(&line, 2, &[0.0, 0.0, 0.0], &[1e-6, 1e-6]).is_err());
    assert!(weighted_gaussian_fit(&line, 2, &[1.0, -1.0, 1.0], &[1e-6, 1e-6]).is_err());
    assert!(weighted_gaussian_fit(&line, 2, &[1.0, 1.0], &[1e-6, 1e-6]).is_err());
    let msg = weighted_gaussian_fit(&line, 2, &[1.0, f64::NAN, 1.0], &[1e-6, 1e-6])
        .unwrap_err()
        .to_string();
    assert!(msg.contains("index 1"), "{msg}");
}

#[test]
fn gaussian_samples_stay_in_bounds() {
    let bounds = Bounds::new(vec![0.0, -1.0, 2.0], vec![1.0, 1.0, 2.5]).unwrap();
    // Mean at a corner with a wide covariance: many rejections and clamps.
    let cov = vec![4.0, 0.5, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 0.01];
    for resamples in [0, 5, 50] {
        let g = GaussianSearch::new(vec![1.0, 1.0, 2.5], cov.clone(), bounds.clone(), resamples)
            .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for x in g.sample_batch(2000, &mut rng) {
            assert!(bounds.contains(&x), "{x:?}");
        }
    }
    // Log density of a diagonal Gaussian.
    let g =
        GaussianSearch::diagonal(vec![0.5, 0.0, 2.2], &[0.1, 0.2, 0.3], bounds.clone(), 3).unwrap();
    let x = [0.6, -0.1, 2.0];
    let mut expect = 0.0;
    for ((xi, m), s) in x.iter().zip([0.5, 0.0, 2.2]).zip([0.1, 0.2, 0.3]) {
        let z: f64 = (xi - m) / s;
        expect += -0.5 * z * z - s.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln();
    }
    assert!((g.log_density(&x).unwrap() - expect).abs() < 1e-12);
    // Inside the box, far from the bounds, the sample mean matches.
    let g = GaussianSearch::diagonal(vec![0.5, 0.0, 2.25], &[0.01, 0.01, 0.01], bounds, 3).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let xs = g.sample_batch(4000, &mut rng);
    let m0 = xs.iter().map(|x| x[0]).sum::<f64>() / 4000.0;
    assert!((m0 - 0.5).abs() < 5.0 * 0.01 / 4000f64.sqrt());
}

#[test]
fn reps_converges_on_a_quadratic() {
    for (d, seed) in [(2usize, 42u64), (2, 7), (5, 42), (5, 3)] {
        let problem = Quadratic::new(d);
        let mut algo = RepsParams::default()
            .build(problem.bounds().clone(), seed)
            .unwrap();
        let opts = RunOptions {
            max_evaluations: Some(200_000),
            ..RunOptions::default()
        };
        let res = run(&mut algo, &problem, &opts).unwrap();
        let sol = &res.solutions[0];
        let err = sol
            .x
            .iter()
            .zip(&problem.c)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            err < 1e-4,
            "d {d}: error {err}, stop {:?}, evals {}",
            res.stop_reasons,
            res.evaluations
        );
        assert!(
            res.stop_reasons.contains(&StopReason::Converged),
            "{:?}",
            res.stop_reasons
        );
        assert!(res.best().unwrap().reward > -1e-8);
        assert_eq!(res.evaluations, algo.evaluations());
        assert_eq!(res.trace.len(), res.iterations);
        let best_traced = res
            .trace
            .iter()
            .map(|t| t.best_reward)
            .fold(f64::MIN, f64::max);
        assert_eq!(res.best().unwrap().reward, best_traced);
        eprintln!(
            "d {d}: {} iterations, {} evaluations, error {err:e}",
            res.iterations, res.evaluations
        );
    }
}

/// A `Reps` through its saved form and JSON text, as state files keep it.
fn through_saved_form(algo: &Reps) -> Reps {
    let text = serde_json::to_string(&RepsSaved::from(algo)).unwrap();
    serde_json::from_str::<RepsSaved>(&text)
        .unwrap()
        .restore()
        .unwrap()
}

#[test]
fn bad_rewards_leave_the_state_unchanged() {
    let bounds = Bounds::cube(3, -1.0, 1.0).unwrap();
    let mut algo = RepsParams::default().build(bounds, 0).unwrap();
    assert!(algo.tell(&[1.0; 36]).is_err()); // no pending batch
    let batch = algo.ask().unwrap();
    assert_eq!(batch, algo.ask().unwrap()); // asking again: the same batch
    let n = batch.len();
    assert_eq!(n, 36);
    let before = algo.clone();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut r: Vec<f64> = (0..n).map(|i| i as f64).collect();
        r[17] = bad;
        let err = algo.tell(&r).unwrap_err();
        assert!(err.to_string().contains("sample 17"), "{err}");
        assert_eq!(algo, before);
    }
    let err = algo.tell(&[0.0; 35]).unwrap_err();
    assert!(err.to_string().contains("35"), "{err}");
    assert_eq!(algo, before);
    assert_eq!(algo.ask().unwrap(), batch);
    assert_eq!(algo.iteration(), 0);
    // A good tell moves on, and a round trip through the saved form resumes identically.
    let r: Vec<f64> = batch
        .iter()
        .map(|x| -x.iter().map(|v| v * v).sum::<f64>())
        .collect();
    let diag = algo.tell(&r).unwrap();
    assert_eq!(
        (diag.iteration, diag.evaluations, diag.components),
        (1, 36, 1)
    );
    assert!((diag.kl.unwrap() - 0.5).abs() < 1e-6);
    let mut copy = through_saved_form(&algo);
    assert_eq!(copy, algo);
    assert_eq!(copy.ask().unwrap(), algo.ask().unwrap());
    assert_ne!(algo.ask().unwrap(), batch);
    assert_eq!(algo.solutions().len(), 1);
}

#[test]
fn reps_params_are_validated() {
    let b = Bounds::cube(2, 0.0, 1.0).unwrap();
    let bad = [
        RepsParams {
            epsilon: 0.0,
            ..Default::default()
        },
        RepsParams {
            epsilon: 3.5,
            population: Some(20),
            ..Default::default()
        },
        RepsParams {
            population: Some(1),
            ..Default::default()
        },
        RepsParams {
            start: StartParams {
                mean: Some(vec![0.5, 2.0]),
                std: None,
            },
            ..Default::default()
        },
        RepsParams {
            start: StartParams {
                mean: Some(vec![0.5]),
                std: None,
            },
            ..Default::default()
        },
        RepsParams {
            start: StartParams {
                mean: None,
                std: Some(vec![0.1, 0.0]),
            },
            ..Default::default()
        },
        RepsParams {
            ridge: 0.0,
            ..Default::default()
        },
        RepsParams {
            convergence: ConvergenceParams {
                std_tolerance: f64::NAN,
                ..ConvergenceParams::strict()
            },
            ..Default::default()
        },
    ];
    for p in bad {
        assert!(
            matches!(p.build(b.clone(), 0), Err(Error::InvalidParameter(_))),
            "{p:?}"
        );
    }
    let algo = RepsParams::default().build(b, 0).unwrap();
    assert_eq!(algo.population(), 20);
    assert_eq!(algo.name(), "reps");
    assert!(algo.solutions().is_empty());
    let p: RepsParams = serde_json::from_str(r#"{"epsilon": 0.2}"#).unwrap();
    assert_eq!(p.epsilon, 0.2);
    assert!(serde_json::from_str::<RepsParams>(r#"{"epsilom": 0.2}"#).is_err());
}

#[test]
fn dual_is_robust_on_random_batches() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut max_iterations = 0;
    for case in 0..3000 {
        let n = 2 + (case % 50) * (1 + case % 7);
        let kind = case % 5;
        let r: Vec<f64> = (0..n)
            .map(|_| {
                let u: f64 = rng.random();
                match kind {
                    0 => u,
                    1 => (u * 40.0).exp(), // heavy tail
                    2 => {
                        if u < 0.9 {
                            0.0
                        } else {
                            u
                        }
                    } // mostly ties
                    3 => 1.0 + 1e-13 * u,  // near ties
                    _ => -1.0 / (u + 1e-9), // a long lower tail
                }
            })
            .collect();
        let dual = RepsDual::new(&r).unwrap();
        let frac: f64 = rng.random();
        let eps = (frac * 1.2 * dual.max_kl()).max(1e-6);
        let sol = dual
            .solve(eps)
            .unwrap_or_else(|e| panic!("case {case}: {e}"));
        assert!(sol.weights.iter().all(|w| w.is_finite() && *w >= 0.0));
        assert!(sol.eta.is_finite() && sol.kl.is_finite() && sol.ess.is_finite());
        if sol.regime == RepsRegime::Solved {
            assert!(
                (sol.kl - eps).abs() <= 1e-9 * eps * 1.0001,
                "case {case}: kl {} eps {eps}",
                sol.kl
            );
            max_iterations = max_iterations.max(sol.iterations);
        } else {
            assert!(eps >= dual.max_kl() * (1.0 - 1e-9), "case {case}");
        }
    }
    eprintln!("max dual iterations {max_iterations}");
    assert!(max_iterations <= 40, "{max_iterations}");
}

struct Flat;
impl Problem for Flat {
    fn name(&self) -> String {
        "flat".into()
    }
    fn dim(&self) -> usize {
        2
    }
    fn bounds(&self) -> &Bounds {
        static B: std::sync::OnceLock<Bounds> = std::sync::OnceLock::new();
        B.get_or_init(|| Bounds::cube(2, -1.0, 1.0).unwrap())
    }
    fn evaluate(&self, _x: &[f64]) -> f64 {
        3.0
    }
}

#[test]
fn flat_rewards_stop_the_run_with_uniform_weights() {
    let mut algo = RepsParams::default()
        .build(Flat.bounds().clone(), 0)
        .unwrap();
    let opts = RunOptions {
        max_iterations: Some(100),
        ..RunOptions::default()
    };
    let res = run(&mut algo, &Flat, &opts).unwrap();
    assert_eq!(res.iterations, 1);
    assert_eq!(res.stop_reasons, vec![StopReason::FlatRewards]);
    let t = &res.trace[0];
    assert_eq!((t.kl, t.eta), (Some(0.0), Some(0.0)));
    assert!((t.ess.unwrap() - 20.0).abs() < 1e-9);
    assert!((res.solutions[0].reward - 3.0).abs() < 1e-12);
    // The run result serialises (no NaN or infinity anywhere).
    let json = serde_json::to_string(&res).unwrap();
    assert!(!json.contains("null"), "{json}");
}

/// A batch on which an unsafeguarded Newton iteration ping-pongs across the bend of
/// KL(s) for ever (seen in dp-reps on Himmelblau); the safeguard must solve it.
#[test]
fn dual_converges_where_newton_ping_pongs() {
    let r = [
        -0.5827849298141832,
        -0.4345884847657526,
        -0.3513800414074359,
        -0.4049754629225058,
        -0.301277661283441,
        -5.0242793930374665,
        -0.4258367772793995,
        -0.24074721515592876,
        -0.5585171165721778,
        -2.7772002810644056,
        -0.14412240919516767,
        -0.16577377868300994,
        -2.619552145453859,
        -1.5578301746998684,
        -2.7198326831253654,
        -0.3629967265921877,
        -0.31205723337665026,
        -0.784375023753499,
        -2.086843169929542,
        -0.6315188003074608,
    ];
    let sol = solve_reps(&r, 1.0).unwrap();
    assert!((sol.kl - 1.0).abs() < 1e-6, "kl {}", sol.kl);
    assert!(sol.iterations < 100, "{} iterations", sol.iterations);
}

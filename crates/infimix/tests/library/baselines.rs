//! The baselines `hireps` and `ladips`: the HiREPS dual (both bounds hold,
//! K = 1 is REPS), the ask/tell contract, and that each baseline works: it
//! converges on a unimodal quadratic and finds several Himmelblau optima.

use infimix::Error;
use infimix::problems::himmelblau::Himmelblau;
use infimix::problems::{Bounds, Problem};
use infimix::search::algorithms::hireps::dual::{EntropyRegime, HiRepsDual};
use infimix::search::algorithms::hireps::{HiReps, HiRepsParams};
use infimix::search::algorithms::ladips::{GatingParams, Ladips, LadipsParams};
use infimix::search::algorithms::options::{
    OptionRule, OptionSearch, OptionSearchSaved, OptionsParams,
};
use infimix::search::algorithms::reps::RepsParams;
use infimix::search::ask_tell::AskTell;
use infimix::search::registry::Algorithm;
use infimix::search::reps::{RepsRegime, solve_reps};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

/// A random HiREPS problem on `n` samples and `k` options: the log base
/// `ln(p~_io / n)`, rewards and features `ln p~_io`, flattened over (i, o).
fn random_pairs(n: usize, k: usize, seed: u64, sharp: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut lb, mut r, mut a) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..n {
        let logits: Vec<f64> = (0..k).map(|_| sharp * rng.random::<f64>()).collect();
        let m = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let l = m + logits.iter().map(|v| (v - m).exp()).sum::<f64>().ln();
        let reward = -10.0 * rng.random::<f64>().powi(2);
        for v in logits {
            lb.push(v - l - (n as f64).ln());
            r.push(reward);
            a.push(v - l);
        }
    }
    (lb, r, a)
}

#[test]
fn hireps_dual_meets_both_bounds() {
    let mut active = 0;
    let mut relaxed = 0;
    for (n, k, seed, sharp) in [
        (40, 4, 1, 3.0),
        (100, 8, 2, 6.0),
        (200, 16, 3, 10.0),
        (25, 2, 4, 1.0),
    ] {
        let (lb, r, a) = random_pairs(n, k, seed, sharp);
        let dual = HiRepsDual::new(&lb, &r, &a).unwrap();
        let h_q = dual.base_entropy();
        for eps in [0.1, 0.5, 1.0] {
            for kappa_rel in [0.5, 0.8, 0.95, 1.2] {
                let kappa = kappa_rel * h_q;
                let s = dual.solve(eps, Some(kappa)).unwrap();
                // The least entropy the KL bound allows: REPS with the features
                // as rewards (computed independently of the solver's regimes).
                let zeros = vec![0.0; a.len()];
                let limit = HiRepsDual::new(&lb, &a, &zeros)
                    .unwrap()
                    .solve(eps, None)
                    .unwrap();
                let h_inf: f64 = -limit
                    .weights
                    .iter()
                    .zip(&a)
                    .map(|(p, a)| p * a)
                    .sum::<f64>();
                assert_eq!(s.regime, RepsRegime::Solved);
                // The bounds, recomputed from the returned weights.
                let base: Vec<f64> = lb.iter().map(|l| l.exp()).collect();
                let kl: f64 = s
                    .weights
                    .iter()
                    .zip(&base)
                    .filter(|(p, _)| **p > 0.0)
                    .map(|(p, b)| p * (p / b).ln())
                    .sum();
                let h: f64 = -s.weights.iter().zip(&a).map(|(p, a)| p * a).sum::<f64>();
                assert!((kl - eps).abs() < 1e-6, "n {n} eps {eps}: KL {kl}");
                assert!((s.kl - kl).abs() < 1e-9);
                assert!((s.entropy - h).abs() < 1e-9);
                match s.entropy_regime {
                    EntropyRegime::Active => {
                        active += 1;
                        assert!(kappa > h_inf - 1e-9, "{kappa} below H_inf {h_inf}");
                        assert!((h - kappa).abs() < 1e-6, "H {h} kappa {kappa}");
                        assert!(s.xi > 0.0);
                        // Stationary: the dual's gradient vanishes.
                        let g = dual.gradient(s.eta, s.xi, eps, kappa);
                        assert!(g[0].abs() < 1e-6 && g[1].abs() < 1e-6, "{g:?}");
                    }
                    EntropyRegime::Inactive => {
                        assert_eq!(s.xi, 0.0);
                        assert!(h <= kappa + 1e-6, "H {h} kappa {kappa}");
                    }
                    EntropyRegime::Relaxed => {
                        relaxed += 1;
                        assert!(kappa <= h_inf + 1e-9, "{kappa} reachable (H_inf {h_inf})");
                        let b = s.entropy_bound.unwrap();
                        assert!(b > kappa && b > h_inf && (h - b).abs() < 1e-6);
                    }
                }
                // The closed form: ln p - ln b - (R + xi a) / eta is constant.
                let c: Vec<f64> = (0..lb.len())
                    .map(|j| s.weights[j].ln() - lb[j] - (r[j] + s.xi * a[j]) / s.eta)
                    .collect();
                let spread = c.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                    - c.iter().copied().fold(f64::INFINITY, f64::min);
                assert!(spread < 1e-6, "{spread}");
                // A minimum of the convex dual (with the bound in force).
                let bound = s.entropy_bound.unwrap();
                let g0 = dual.value(s.eta, s.xi, eps, bound);
                for (de, dx) in [(1.001, 0.0), (0.999, 0.0), (1.0, 1e-3), (1.0, -1e-3)] {
                    let xi = (s.xi + dx).max(0.0);
                    let g = dual.value(s.eta * de, xi, eps, bound);
                    assert!(
                        g >= g0 - 1e-9 * g0.abs().max(1.0),
                        "{g} < {g0} at {de} {dx}"
                    );
                }
            }
        }
    }
    assert!(active >= 12, "only {active} active entropy bounds");
    assert!(
        relaxed >= 1 && relaxed < active,
        "{relaxed} relaxed, {active} active"
    );
}

#[test]
fn unreachable_entropy_bound_is_relaxed_and_reported() {
    let (lb, r, a) = random_pairs(30, 3, 9, 1.0);
    let dual = HiRepsDual::new(&lb, &r, &a).unwrap();
    let s = dual.solve(0.05, Some(0.0)).unwrap();
    assert_eq!(s.entropy_regime, EntropyRegime::Relaxed);
    let b = s.entropy_bound.unwrap();
    assert!(b > 0.0 && (s.entropy - b).abs() < 1e-6 && s.entropy < s.base_entropy);
    assert!((s.kl - 0.05).abs() < 1e-6);
}

#[test]
fn hireps_dual_rejects_bad_input() {
    assert!(matches!(
        HiRepsDual::new(&[], &[], &[]),
        Err(Error::InvalidInput(_))
    ));
    assert!(HiRepsDual::new(&[0.0, 0.0], &[1.0], &[0.0, 0.0]).is_err());
    let e = HiRepsDual::new(&[0.0, 0.0], &[1.0, f64::NAN], &[0.0, 0.0]).unwrap_err();
    assert!(e.to_string().contains("index 1"), "{e}");
    assert!(HiRepsDual::new(&[f64::NEG_INFINITY; 2], &[1.0, 2.0], &[0.0, 0.0]).is_err());
    assert!(HiRepsDual::new(&[f64::NAN, 0.0], &[1.0, 2.0], &[0.0, 0.0]).is_err());
    let d = HiRepsDual::new(&[0.0, 0.0], &[1.0, 2.0], &[-0.1, -0.2]).unwrap();
    assert!(matches!(
        d.solve(0.0, None),
        Err(Error::InvalidParameter(_))
    ));
    assert!(matches!(
        d.solve(0.1, Some(-1.0)),
        Err(Error::InvalidParameter(_))
    ));
}

#[test]
fn one_option_dual_is_the_reps_dual() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for n in [10usize, 57, 300] {
        let r: Vec<f64> = (0..n).map(|_| -50.0 * rng.random::<f64>()).collect();
        let lb = vec![-(n as f64).ln(); n];
        let a = vec![0.0; n];
        let dual = HiRepsDual::new(&lb, &r, &a).unwrap();
        assert_eq!(dual.base_entropy(), 0.0);
        for eps in [0.1, 0.5, 1.5] {
            let h = dual.solve(eps, Some(0.0)).unwrap();
            let s = solve_reps(&r, eps).unwrap();
            assert_eq!(h.entropy_regime, EntropyRegime::Inactive);
            assert!((h.eta - s.eta).abs() < 1e-8 * s.eta, "{} {}", h.eta, s.eta);
            for (p, q) in h.weights.iter().zip(&s.weights) {
                assert!((p - q).abs() < 1e-8 * q.max(1e-300), "{p} {q}");
            }
        }
    }
}

/// -(x - c)^T A (x - c) on [-5, 5]^d.
struct Quadratic {
    c: Vec<f64>,
    bounds: Bounds,
}

impl Quadratic {
    fn new(d: usize) -> Self {
        Quadratic {
            c: (0..d).map(|i| 0.4 * i as f64 - 1.1).collect(),
            bounds: Bounds::cube(d, -5.0, 5.0).unwrap(),
        }
    }
}

impl Problem for Quadratic {
    fn name(&self) -> String {
        "quadratic".into()
    }
    fn dim(&self) -> usize {
        self.c.len()
    }
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        let d = self.c.len();
        let mut q = 0.0;
        for i in 0..d {
            let di = x[i] - self.c[i];
            q += (1.0 + i as f64) * di * di;
            if i + 1 < d {
                q += 0.6 * di * (x[i + 1] - self.c[i + 1]);
            }
        }
        -q
    }
}

fn run(a: &mut dyn AskTell, p: &dyn Problem, budget: usize) {
    while a.evaluations() < budget && a.stop_reasons().is_empty() {
        let xs = a.ask().unwrap();
        let r: Vec<f64> = xs.iter().map(|x| p.evaluate(x)).collect();
        a.tell(&r).unwrap();
    }
}

#[test]
fn one_option_is_reps() {
    let p = Quadratic::new(3);
    let one = OptionsParams {
        k: 1,
        ..Default::default()
    };
    let mut reps = RepsParams::default().build(p.bounds().clone(), 4).unwrap();
    let mut hi = HiRepsParams {
        options: one.clone(),
        ..Default::default()
    }
    .build(p.bounds().clone(), 4)
    .unwrap();
    let mut la = LadipsParams {
        options: one,
        ..Default::default()
    }
    .build(p.bounds().clone(), 4)
    .unwrap();
    for it in 0..8 {
        let x = reps.ask().unwrap();
        let xh = hi.ask().unwrap();
        let xl = la.ask().unwrap();
        let close = |a: &[Vec<f64>], b: &[Vec<f64>]| {
            a.len() == b.len()
                && a.iter()
                    .flatten()
                    .zip(b.iter().flatten())
                    .all(|(u, v)| (u - v).abs() < 1e-6)
        };
        assert!(close(&x, &xh) && close(&x, &xl), "iteration {it}");
        if it == 0 {
            assert_eq!(x, xh);
            assert_eq!(x, xl);
        }
        let r: Vec<f64> = x.iter().map(|v| p.evaluate(v)).collect();
        let d = reps.tell(&r).unwrap();
        let rh: Vec<f64> = xh.iter().map(|v| p.evaluate(v)).collect();
        let dh = hi.tell(&rh).unwrap();
        let rl: Vec<f64> = xl.iter().map(|v| p.evaluate(v)).collect();
        let dl = la.tell(&rl).unwrap();
        let (e, eh, el) = (d.eta.unwrap(), dh.eta.unwrap(), dl.eta.unwrap());
        assert!((e - eh).abs() < 1e-6 * e && (e - el).abs() < 1e-6 * e);
        assert_eq!(dh.extra("xi"), Some(0.0));
        let m = reps.distribution().mean();
        for g in [hi.option(0).unwrap(), la.option(0).unwrap()] {
            for (a, b) in m.iter().zip(g.mean()) {
                assert!((a - b).abs() < 1e-6, "iteration {it}");
            }
            for (a, b) in reps.distribution().cov().iter().zip(g.cov()) {
                assert!((a - b).abs() < 1e-6 * (1.0 + a.abs()), "iteration {it}");
            }
        }
    }
}

#[test]
fn both_converge_on_a_unimodal_quadratic() {
    for (d, seed) in [(2usize, 0u64), (2, 1), (4, 2)] {
        let p = Quadratic::new(d);
        for name in ["hireps:4", "ladips:4"] {
            let mut a = Algorithm::by_name(name, p.bounds().clone(), seed).unwrap();
            run(&mut a, &p, 60_000);
            let best = &a.solutions()[0];
            let err = best
                .x
                .iter()
                .zip(&p.c)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(
                best.reward > -1e-8 && err < 1e-4,
                "{name} d {d} seed {seed}: reward {} at distance {err} after {} evaluations",
                best.reward,
                a.evaluations()
            );
            assert!(p.evaluate(&best.x) == best.reward);
        }
    }
}

/// Himmelblau zeros with a reported point within 0.1 and |f| <= 1e-4.
fn himmelblau_found(a: &dyn AskTell) -> usize {
    let p = Himmelblau::new();
    let sols = a.solutions();
    p.known_optima()
        .unwrap()
        .iter()
        .filter(|o| {
            sols.iter().any(|s| {
                s.reward >= -1e-4
                    && s.x
                        .iter()
                        .zip(o.iter())
                        .map(|(a, b)| (a - b).powi(2))
                        .sum::<f64>()
                        .sqrt()
                        < 0.1
            })
        })
        .count()
}

fn himmelblau_seeds(name: &str, seeds: u64) -> Vec<usize> {
    let p = Himmelblau::new();
    (0..seeds)
        .map(|s| {
            let mut a = Algorithm::by_name(name, p.bounds().clone(), s).unwrap();
            run(&mut a, &p, 50_000);
            himmelblau_found(&a)
        })
        .collect()
}

#[test]
fn hireps_finds_several_himmelblau_optima() {
    // Measured over 40 seeds (docs/comparison.md): K = 8 finds two or more on
    // 33 of 40. Seeds 0..8 here: 7 of 8.
    let found = himmelblau_seeds("hireps:8", 8);
    assert!(found.iter().all(|&f| f >= 1), "{found:?}");
    assert!(found.iter().filter(|&&f| f >= 2).count() >= 6, "{found:?}");
}

#[test]
fn ladips_finds_several_himmelblau_optima() {
    let found = himmelblau_seeds("ladips:8", 8);
    assert!(found.iter().all(|&f| f >= 2), "{found:?}");
    assert!(found.iter().filter(|&&f| f >= 3).count() >= 6, "{found:?}");
}

#[test]
fn ladips_keeps_every_option_alive() {
    let p = Himmelblau::new();
    let mut a = LadipsParams {
        options: OptionsParams {
            k: 6,
            ..Default::default()
        },
        ..Default::default()
    }
    .build(p.bounds().clone(), 3)
    .unwrap();
    for _ in 0..40 {
        let xs = a.ask().unwrap();
        let r: Vec<f64> = xs.iter().map(|x| p.evaluate(x)).collect();
        a.tell(&r).unwrap();
        let g = a.gating();
        assert!((g.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(g.iter().all(|&v| v >= 0.5 / 6.0 - 1e-12), "{g:?}");
    }
}

#[test]
fn ask_tell_contract() {
    let p = Himmelblau::new();
    for name in ["hireps", "ladips", "hireps:3", "ladips:5"] {
        let mut a = Algorithm::by_name(name, p.bounds().clone(), 2).unwrap();
        assert!(a.solutions().is_empty());
        assert!(matches!(a.tell(&[1.0]), Err(Error::InvalidInput(_))));
        let x = a.ask().unwrap();
        assert_eq!(
            x,
            a.ask().unwrap(),
            "{name}: asking again gives the same batch"
        );
        assert!(x.iter().all(|v| p.bounds().contains(v)));
        let before = a.components();
        assert!(a.tell(&[0.0; 3]).is_err());
        let mut r: Vec<f64> = x.iter().map(|v| p.evaluate(v)).collect();
        r[5] = f64::NAN;
        let e = a.tell(&r).unwrap_err().to_string();
        assert!(e.contains("sample 5"), "{e}");
        assert_eq!(a.components(), before);
        assert_eq!(a.iteration(), 0);
        r[5] = p.evaluate(&x[5]);
        let d = a.tell(&r).unwrap();
        assert_eq!((d.iteration, d.evaluations), (1, x.len()));
        assert_eq!(a.name(), name.split(':').next().unwrap());
        let sols = a.solutions();
        assert!(!sols.is_empty());
        assert!((sols.iter().map(|s| s.weight).sum::<f64>() - 1.0).abs() < 1e-9);
        for s in &sols {
            assert_eq!(
                p.evaluate(&s.x),
                s.reward,
                "{name}: a solution's reward is its own"
            );
        }
    }
    let hi = Algorithm::by_name("hireps:3", p.bounds().clone(), 0).unwrap();
    assert_eq!(hi.components().len(), 3);
    for bad in ["hireps:0", "hireps:x", "ladips:", "ladips:-2"] {
        let e = Algorithm::by_name(bad, p.bounds().clone(), 0)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("K"), "{bad}: {e}");
    }
}

#[test]
fn params_are_validated() {
    let b = Himmelblau::new().bounds().clone();
    let options = |o: OptionsParams| HiRepsParams {
        options: o,
        ..Default::default()
    };
    let bad_hi = [
        HiRepsParams {
            epsilon: 0.0,
            ..Default::default()
        },
        HiRepsParams {
            kappa: -1.0,
            ..Default::default()
        },
        options(OptionsParams {
            k: 0,
            ..Default::default()
        }),
        options(OptionsParams {
            population: Some(1),
            ..Default::default()
        }),
        options(OptionsParams {
            means: Some(vec![vec![0.0, 0.0]]),
            ..Default::default()
        }),
        options(OptionsParams {
            k: 1,
            means: Some(vec![vec![9.0, 0.0]]),
            ..Default::default()
        }),
        HiRepsParams {
            epsilon: 10.0,
            ..Default::default()
        },
    ];
    for p in bad_hi {
        assert!(
            matches!(p.build(b.clone(), 0), Err(Error::InvalidParameter(_))),
            "{p:?}"
        );
    }
    for p in [
        LadipsParams {
            gating: GatingParams {
                floor: 1.5,
                ..Default::default()
            },
            ..Default::default()
        },
        LadipsParams {
            gating: GatingParams {
                epsilon: f64::NAN,
                ..Default::default()
            },
            ..Default::default()
        },
    ] {
        assert!(p.build(b.clone(), 0).is_err());
    }
}

/// A search through its saved form and JSON text, as state files keep it.
fn through_saved_form<R>(a: &OptionSearch<R>) -> OptionSearch<R>
where
    R: OptionRule + serde::Serialize + serde::de::DeserializeOwned,
{
    let text = serde_json::to_string(&OptionSearchSaved::from(a)).unwrap();
    serde_json::from_str::<OptionSearchSaved<R>>(&text)
        .unwrap()
        .restore()
        .unwrap()
}

#[test]
fn state_round_trips_and_continues() {
    let p = Himmelblau::new();
    let four = OptionsParams {
        k: 4,
        ..Default::default()
    };
    let params = HiRepsParams {
        options: four.clone(),
        ..Default::default()
    };
    let mut a: HiReps = params.build(p.bounds().clone(), 8).unwrap();
    let lparams = LadipsParams {
        options: four,
        ..Default::default()
    };
    let mut l: Ladips = lparams.build(p.bounds().clone(), 8).unwrap();
    let eval = |x: &[Vec<f64>]| x.iter().map(|v| p.evaluate(v)).collect::<Vec<_>>();
    for _ in 0..3 {
        let x = a.ask().unwrap();
        a.tell(&eval(&x)).unwrap();
        let x = l.ask().unwrap();
        l.tell(&eval(&x)).unwrap();
    }
    let mut a2 = through_saved_form(&a);
    let mut l2 = through_saved_form(&l);
    assert_eq!(a2, a);
    assert_eq!(l2, l);
    for _ in 0..3 {
        let (x, x2) = (a.ask().unwrap(), a2.ask().unwrap());
        assert_eq!(x, x2);
        a.tell(&eval(&x)).unwrap();
        a2.tell(&eval(&x2)).unwrap();
        let (x, x2) = (l.ask().unwrap(), l2.ask().unwrap());
        assert_eq!(x, x2);
        l.tell(&eval(&x)).unwrap();
        l2.tell(&eval(&x2)).unwrap();
    }
    assert_eq!(a.iteration(), a2.iteration());
    assert_eq!(l.evaluations(), l2.evaluations());
    assert_eq!(a2, a);
    assert_eq!(l2, l);
}

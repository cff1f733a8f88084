//! dp-reps and dp-reps-thesis through the ask/tell interface.

use infimix::problems::Problem;
use infimix::problems::himmelblau::{Himmelblau, HimmelblauVariant};
use infimix::search::algorithms::dp_reps::{
    DpRepsParams, ExplorationParams, MixtureParams, RetirementParams,
};
use infimix::search::algorithms::dp_reps_thesis::DpRepsThesisParams;
use infimix::search::ask_tell::AskTell;
use infimix::search::params::ConvergenceParams;

fn run(a: &mut dyn AskTell, p: &dyn Problem, budget: usize) {
    while a.evaluations() < budget {
        let xs = a.ask().unwrap();
        if xs.is_empty() {
            break;
        }
        let r: Vec<f64> = xs.iter().map(|x| p.evaluate(x)).collect();
        a.tell(&r).unwrap();
    }
}

/// The number of known optima with a reported solution within 0.1 and |f| <= 1e-4.
fn optima_found(a: &dyn AskTell, p: &dyn Problem) -> usize {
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

#[test]
fn dp_reps_finds_all_four_himmelblau_zeros_and_nothing_else() {
    let p = Himmelblau::new();
    let mut a = DpRepsParams::default()
        .build(p.bounds().clone(), 0)
        .unwrap();
    run(&mut a, &p, 8_000);
    assert_eq!(optima_found(&a, &p), 4, "{:?}", a.solutions());
    // No duplicates and no false modes.
    let sols = a.solutions();
    assert_eq!(sols.len(), 4, "{sols:?}");
    assert!(sols.iter().all(|s| s.reward >= -1e-2));
}

#[test]
fn dp_reps_finds_the_moved_zeros_of_a_rotated_variant() {
    let p = HimmelblauVariant::from_seed(11);
    let mut a = DpRepsParams::default()
        .build(p.bounds().clone(), 3)
        .unwrap();
    run(&mut a, &p, 8_000);
    assert_eq!(optima_found(&a, &p), 4, "{:?}", a.solutions());
}

#[test]
fn bad_rewards_are_rejected_and_leave_the_state_unchanged() {
    let p = Himmelblau::new();
    let mut a = DpRepsParams::default()
        .build(p.bounds().clone(), 0)
        .unwrap();
    run(&mut a, &p, 1_000);
    let xs = a.ask().unwrap();
    let before = a.clone();
    let mut r: Vec<f64> = xs.iter().map(|x| p.evaluate(x)).collect();
    r[17] = f64::NAN;
    let e = a.tell(&r).unwrap_err().to_string();
    assert!(e.contains("sample 17") && e.contains("NaN"), "{e}");
    r[17] = f64::NEG_INFINITY;
    assert!(a.tell(&r).unwrap_err().to_string().contains("-infinity"));
    assert!(a.tell(&r[..5]).is_err());
    assert_eq!(a, before);
    // Asking again returns the same batch.
    assert_eq!(a.ask().unwrap(), xs);
}

#[test]
fn same_seed_same_run() {
    let p = Himmelblau::new();
    let go = || {
        let mut a = DpRepsParams::default()
            .build(p.bounds().clone(), 5)
            .unwrap();
        run(&mut a, &p, 3_000);
        serde_json::to_string(&a.solutions()).unwrap()
    };
    assert_eq!(go(), go());
}

#[test]
fn thesis_variant_runs_its_protocol_and_stops() {
    let p = Himmelblau::new();
    let params = DpRepsThesisParams {
        samples: 100,
        sweeps: 10,
        iterations: 5,
        ..Default::default()
    };
    let mut a = params.build(p.bounds().clone(), 0).unwrap();
    run(&mut a, &p, usize::MAX);
    assert_eq!(a.iteration(), 5);
    assert_eq!(a.evaluations(), 500);
    assert!(!a.stop_reasons().is_empty());
    assert!(a.ask().unwrap().is_empty());
    let sols = a.solutions();
    assert!(!sols.is_empty());
    assert!(
        sols.iter()
            .all(|s| s.weight >= 0.05 && s.x.iter().all(|v| v.is_finite()))
    );
}

/// A cusp, reward `-|x - 0.3|^0.5`: near the optimum the reward changes far faster
/// than the distance, as at the Weierstrass components of CEC 2013 problems 11 to
/// 20. A sub-policy must go on until its rewards stop changing, not stop when its
/// standard deviation is small (at 1e-7 of the box the reward would still be
/// about -5e-4 below the optimum).
#[test]
fn dp_reps_converges_onto_a_cusp() {
    let bounds = infimix::problems::Bounds::new(vec![-1.0], vec![1.0]).unwrap();
    let mut a = DpRepsParams::default().build(bounds, 3).unwrap();
    while a.evaluations() < 20_000 && a.stop_reasons().is_empty() {
        let xs = a.ask().unwrap();
        let r: Vec<f64> = xs.iter().map(|x| -(x[0] - 0.3).abs().sqrt()).collect();
        a.tell(&r).unwrap();
    }
    let sols = a.solutions();
    assert_eq!(sols.len(), 1, "{sols:?}");
    assert!(sols[0].reward > -1e-5, "{sols:?}");
    assert!((sols[0].x[0] - 0.3).abs() < 1e-10, "{sols:?}");
}

#[test]
fn impossible_convergence_settings_are_explained() {
    let bounds = Himmelblau::new().bounds().clone();
    let d = DpRepsParams::default;
    let bad = [
        (
            DpRepsParams {
                retirement: RetirementParams {
                    std_floor: 1e-3,
                    ..Default::default()
                },
                ..d()
            },
            "retirement.std_floor",
        ),
        (
            DpRepsParams {
                convergence: ConvergenceParams {
                    reward_tolerance: f64::NAN,
                    ..d().convergence
                },
                ..d()
            },
            "convergence.reward_tolerance",
        ),
        (
            DpRepsParams {
                retirement: RetirementParams {
                    local_gap_ratio: -1.0,
                    ..Default::default()
                },
                ..d()
            },
            "retirement.local_gap_ratio",
        ),
        (
            DpRepsParams {
                exploration: ExplorationParams {
                    min_ess: 1.5,
                    ..Default::default()
                },
                ..d()
            },
            "exploration.min_ess",
        ),
        (
            DpRepsParams {
                exploration: ExplorationParams {
                    neighbour_fraction: 1.5,
                    ..Default::default()
                },
                ..d()
            },
            "exploration.neighbour_fraction",
        ),
        (
            DpRepsParams {
                exploration: ExplorationParams {
                    difference_fraction: f64::NAN,
                    ..Default::default()
                },
                ..d()
            },
            "exploration.difference_fraction",
        ),
        (
            // Twice it overflowed (found by the stable fuzzer, in a state file).
            DpRepsParams {
                mixture: MixtureParams {
                    min_particles: Some(usize::MAX),
                    ..d().mixture
                },
                ..d()
            },
            "mixture.min_particles",
        ),
    ];
    for (params, name) in bad {
        let err = params.build(bounds.clone(), 0).unwrap_err().to_string();
        assert!(err.contains(name), "{err}");
    }
}

/// The value of a named entry of an iteration's diagnostics.
fn extra(d: &infimix::search::ask_tell::IterationDiagnostics, key: &str) -> f64 {
    d.extra
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| *v)
        .unwrap()
}

/// On a concave reward every hill-valley test finds no valley, so every
/// candidate of a late exploration is rejected by its first (nearest) test: the
/// probe batch holds three probes per candidate, and the next batch is the
/// probation of the most promising of them. (Testing a candidate against all its references at once cost
/// three probes per reference and better anchor.)
#[test]
fn hill_valley_tests_stop_at_the_first_reference_in_the_same_basin() {
    let bounds = infimix::problems::Bounds::new(vec![-1.0; 2], vec![1.0; 2]).unwrap();
    let reward = |x: &Vec<f64>| -(x[0] - 0.2).powi(2) - (x[1] + 0.1).powi(2);
    let params = DpRepsParams {
        exploration: ExplorationParams {
            stop_after_empty: Some(0),
            ..Default::default()
        },
        ..DpRepsParams::default()
    };
    let explore = params.explore_size(2);
    let population = params.population(2);
    let mut a = params.build(bounds, 5).unwrap();
    let mut explorations = Vec::new();
    let mut probe_batches = 0;
    let mut after_probes = false;
    while a.evaluations() < 30_000 {
        let live = a.components().len();
        let xs = a.ask().unwrap();
        if after_probes {
            // The round ended with every candidate rejected by the one found
            // solution: the most promising of them climbs on probation, one
            // sub-policy and no exploration.
            assert_eq!(a.components().len(), 1);
            assert_eq!(xs.len(), population);
        }
        let r: Vec<f64> = xs.iter().map(reward).collect();
        let d = a.tell(&r).unwrap();
        after_probes = false;
        let rejected = extra(&d, "rejected");
        if rejected > 0.0 && live == 0 {
            assert_eq!(xs.len() as f64, 3.0 * rejected, "iteration {}", d.iteration);
            assert_eq!(extra(&d, "spawned"), 0.0);
            assert_eq!(extra(&d, "probation"), 1.0);
            probe_batches += 1;
            after_probes = true;
        }
        if extra(&d, "explored") > 0.0 {
            explorations.push(xs.len());
        }
    }
    assert!(probe_batches >= 3, "{probe_batches}");
    // Each probation on the one top ended as a duplicate (dropped at its
    // repeated test, not archived), so every round was empty and each
    // exploration doubled the last, up to 2^5 times the first.
    for w in explorations.windows(2) {
        assert!(w[1] >= w[0], "{explorations:?}");
    }
    assert_eq!(
        explorations.last(),
        Some(&(explore << 5)),
        "{explorations:?}"
    );
    let sols = a.solutions();
    assert_eq!(sols.len(), 1, "{sols:?}");
}

/// The global optima of CEC 2013 problem `p` that a dp-reps run with `params`
/// and `seed` reports at accuracy 1e-4 after `budget` evaluations.
fn global_optima_found(
    p: &infimix::problems::cec2013::Cec2013,
    params: DpRepsParams,
    seed: u64,
    budget: usize,
) -> usize {
    let mut a = params.build(p.bounds().clone(), seed).unwrap();
    run(&mut a, p, budget);
    let pts: Vec<Vec<f64>> = a.solutions().into_iter().map(|s| s.x).collect();
    p.count_global_optima(&pts, 1e-4).unwrap()
}

/// CEC 2013 problem 7 (Vincent, 2-D): 36 optima whose basins differ in area by
/// a factor of about 1 600. Uniform exploration hits the small ones rarely;
/// drawing half of each exploration around the found solutions, at their
/// spacing, finds their neighbours. With the same seeds and 20 000 evaluations,
/// neighbour sampling finds at least 33 of the 36 in every run, and clearly
/// more in total than uniform exploration alone (33 to 35 against 28 to 32).
#[test]
fn exploring_around_found_solutions_finds_the_small_basins() {
    let p = infimix::problems::cec2013::Cec2013::new(7, None).unwrap();
    let found = |neighbour_fraction: f64, seed: u64| {
        let params = DpRepsParams {
            exploration: ExplorationParams {
                neighbour_fraction,
                ..Default::default()
            },
            ..DpRepsParams::default()
        };
        global_optima_found(&p, params, seed, 20_000)
    };
    let with: Vec<usize> = (0..4).map(|s| found(0.5, s)).collect();
    let without: Vec<usize> = (0..4).map(|s| found(0.0, s)).collect();
    assert!(with.iter().all(|&k| k >= 33), "{with:?}");
    assert!(
        with.iter().sum::<usize>() >= without.iter().sum::<usize>() + 10,
        "{with:?} against {without:?}"
    );
}

/// CEC 2013 problem 8 (Shubert, 3-D): 81 global optima on a lattice (each
/// coordinate one of six values), each in a basin of about 1e-5 of the box,
/// among hundreds of local optima. Difference proposals (a found optimum plus
/// the step between two found neighbours) land on the unfound lattice points;
/// shells around the found optima and uniform samples hit such a basin only in
/// proportion to its volume. At 200 000 evaluations (half the CEC budget),
/// seeds 0 and 1: 75 and 77 of the 81 with them, 59 and 55 without.
#[test]
fn difference_proposals_complete_a_lattice_of_optima() {
    let p = infimix::problems::cec2013::Cec2013::new(8, None).unwrap();
    let found = |difference_fraction: f64, seed: u64| {
        let params = DpRepsParams {
            exploration: ExplorationParams {
                difference_fraction,
                ..Default::default()
            },
            ..DpRepsParams::default()
        };
        global_optima_found(&p, params, seed, 200_000)
    };
    let with: Vec<usize> = (0..2).map(|s| found(0.5, s)).collect();
    let without: Vec<usize> = (0..2).map(|s| found(0.0, s)).collect();
    assert!(with.iter().all(|&k| k >= 72), "{with:?}");
    assert!(
        with.iter().sum::<usize>() >= without.iter().sum::<usize>() + 20,
        "{with:?} against {without:?}"
    );
}

/// Saves `a` as JSON, reads it back, and checks that five more iterations of
/// the copy and of the original on `p` ask the same points and end with the
/// same solutions.
fn assert_saved_run_continues_the_same(
    a: &infimix::search::algorithms::dp_reps::DpReps,
    p: &infimix::problems::funnels::Funnels,
) {
    use infimix::search::algorithms::dp_reps::DpRepsSaved;
    let json = serde_json::to_string(&DpRepsSaved::from(a)).unwrap();
    let mut b = serde_json::from_str::<DpRepsSaved>(&json)
        .unwrap()
        .restore()
        .unwrap();
    let mut a2 = a.clone();
    for _ in 0..5 {
        let xs = a2.ask().unwrap();
        assert_eq!(xs, b.ask().unwrap());
        let r: Vec<f64> = xs.iter().map(|x| p.evaluate(x)).collect();
        a2.tell(&r).unwrap();
        b.tell(&r).unwrap();
    }
    assert_eq!(a2.solutions(), b.solutions());
}

/// In 10 dimensions the hill-valley test of a uniform sample against a found
/// optimum is weak (the reward rises along the whole segment, whichever basin
/// the sample is in): without probation this run found 3 of its 4 funnels and
/// stopped after 87 873 evaluations. With it, the rejected candidate least
/// explained by its reference's slope climbs, is tested again halfway, and the
/// fourth funnel is found. A save and load in the middle of a probation
/// continues to the same run.
#[test]
fn probation_finds_every_funnel_in_ten_dimensions() {
    use infimix::problems::funnels::Funnels;
    let p = Funnels::new(10, 4, 2).unwrap();
    let mut a = DpRepsParams::default()
        .build(p.bounds().clone(), 2)
        .unwrap();
    let mut probations = 0.0;
    let mut checked_save = false;
    while a.evaluations() < 100_000 && a.stop_reasons().is_empty() {
        let xs = a.ask().unwrap();
        let r: Vec<f64> = xs.iter().map(|x| p.evaluate(x)).collect();
        let diag = a.tell(&r).unwrap();
        probations += extra(&diag, "probation");
        if probations > 0.0 && !checked_save {
            checked_save = true;
            assert_saved_run_continues_the_same(&a, &p);
        }
    }
    assert!(probations > 0.0);
    assert!(checked_save);
    let found: std::collections::BTreeSet<usize> = a
        .solutions()
        .iter()
        .filter(|s| s.reward > -1e-4)
        .filter_map(|s| p.basin(&s.x))
        .collect();
    assert_eq!(found.len(), 4, "{:?}", a.solutions());
}

/// The defaults in 6 dimensions and more (novelty-ranked exploration in
/// every other empty round, a population of 10 (d + 3) that learns its shape
/// over batches): seed 7 of 10-D funnels finds all four, where the rewards
/// alone (`novelty_from_dim = None`, population 2 d (d + 3)) find 3 of them in
/// the whole budget. A save and load once a basin is modelled continues to
/// the same run (the models are in the state).
#[test]
fn novelty_finds_the_funnel_that_rewards_hide() {
    use infimix::problems::funnels::Funnels;
    use infimix::search::algorithms::dp_reps::DpRepsSaved;
    let p = Funnels::new(10, 4, 7).unwrap();
    let mut a = DpRepsParams::default()
        .build(p.bounds().clone(), 7)
        .unwrap();
    let mut checked_save = false;
    while a.evaluations() < 100_000 && a.stop_reasons().is_empty() {
        let xs = a.ask().unwrap();
        let r: Vec<f64> = xs.iter().map(|x| p.evaluate(x)).collect();
        a.tell(&r).unwrap();
        let saved = serde_json::to_value(DpRepsSaved::from(&a)).unwrap();
        if !checked_save && saved.get("basins").is_some() {
            checked_save = true;
            assert_saved_run_continues_the_same(&a, &p);
        }
    }
    assert!(checked_save);
    let found: std::collections::BTreeSet<usize> = a
        .solutions()
        .iter()
        .filter(|s| s.reward > -1e-3)
        .filter_map(|s| p.basin(&s.x))
        .collect();
    assert_eq!(found.len(), 4, "{:?}", a.solutions());
}

//! Niching scores: how many global optima a final solution set holds, the peak
//! ratio and the success rate.
//!
//! The procedure is that of the CEC 2013 niching benchmark (X. Li,
//! A. Engelbrecht, M. G. Epitropakis 2013, "Benchmark Functions for CEC'2013
//! Special Session and Competition on Niching Methods for Multimodal Function
//! Optimization", section IV, and its reference code `how_many_goptima`):
//!
//! 1. sort the solutions by fitness, best first (ties keep their input order;
//!    NaN fitnesses sort last and never count);
//! 2. walk the sorted list; a solution becomes a new *seed* unless it lies
//!    within Euclidean distance `<= r` (the niche radius) of a seed already
//!    chosen; every solution is considered, whatever its fitness;
//! 3. count the seeds with `|f(seed) - f*| <= epsilon`, capped at the number of
//!    global optima.
//!
//! Over `R` independent runs, the peak ratio is
//! `PR = (sum over runs of optima found) / (number of global optima x R)` and
//! the success rate `SR` is the fraction of runs that found all global optima.
//! The benchmark reports both at each of the five [`ACCURACY_LEVELS`]; its
//! headline is the mean PR over the 20 problems at `epsilon = 1e-4`.
//!
//! `r`, `epsilon` and `f*` score a final solution set only; a search never
//! sees them.

use std::cmp::Ordering;

use crate::error::{Error, Result, check_non_negative};
use crate::linalg::euclidean;
use crate::search::ask_tell::Solution;

/// The five accuracy levels `epsilon` of the CEC 2013 niching benchmark,
/// 1e-1 to 1e-5.
pub const ACCURACY_LEVELS: [f64; 5] = [1e-1, 1e-2, 1e-3, 1e-4, 1e-5];

fn check_solutions(solutions: &[(Vec<f64>, f64)]) -> Result<()> {
    if let Some((first, _)) = solutions.first() {
        let d = first.len();
        for (i, (x, _)) in solutions.iter().enumerate() {
            if x.len() != d {
                return Err(Error::input(format!(
                    "solution {i} has {} coordinates but solution 0 has {d}; all solutions \
                     must have the same dimension",
                    x.len()
                )));
            }
            if let Some(j) = x.iter().position(|v| !v.is_finite()) {
                return Err(Error::input(format!(
                    "solution {i} has a non-finite coordinate at index {j}"
                )));
            }
        }
    }
    Ok(())
}

/// The indices of `solutions` sorted by fitness, best first; ties keep input order
/// and NaN fitnesses go last.
fn best_first(solutions: &[(Vec<f64>, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..solutions.len()).collect();
    order.sort_by(|&a, &b| {
        let (fa, fb) = (solutions[a].1, solutions[b].1);
        match (fa.is_nan(), fb.is_nan()) {
            (true, true) => Ordering::Equal,
            (true, false) => Ordering::Greater,
            (false, true) => Ordering::Less,
            (false, false) => fb.partial_cmp(&fa).unwrap_or(Ordering::Equal),
        }
    });
    order
}

/// The niche seeds of a solution set (steps 1 and 2 of the module docs): the
/// indices into `solutions` of the seeds, best first. `solutions` holds
/// `(point, fitness)` pairs; `radius` is the niche radius `r`.
pub fn niche_seeds(solutions: &[(Vec<f64>, f64)], radius: f64) -> Result<Vec<usize>> {
    check_solutions(solutions)?;
    check_non_negative("the niche radius", radius)?;
    let mut seeds: Vec<usize> = Vec::new();
    for i in best_first(solutions) {
        let x = &solutions[i].0;
        let covered = seeds
            .iter()
            .any(|&s| euclidean(x, &solutions[s].0) <= radius);
        if !covered {
            seeds.push(i);
        }
    }
    Ok(seeds)
}

/// The seeds that are global optima (step 3 of the module docs): the indices
/// into `solutions` of the seeds with `|fitness - f_star| <= epsilon`, best
/// first, at most `n_global_optima` of them.
pub fn found_global_optima(
    solutions: &[(Vec<f64>, f64)],
    f_star: f64,
    n_global_optima: usize,
    radius: f64,
    epsilon: f64,
) -> Result<Vec<usize>> {
    if !f_star.is_finite() {
        return Err(Error::param(format!(
            "the global optimum value f* is {f_star}; it must be finite"
        )));
    }
    check_non_negative("the accuracy epsilon", epsilon)?;
    let mut found = Vec::new();
    for s in niche_seeds(solutions, radius)? {
        if found.len() >= n_global_optima {
            break;
        }
        if (solutions[s].1 - f_star).abs() <= epsilon {
            found.push(s);
        }
    }
    Ok(found)
}

/// The number of global optima in a final solution set, by the CEC 2013
/// procedure (module docs): `solutions` holds `(point, fitness)` pairs,
/// `f_star` is the global optimum value, `n_global_optima` caps the count,
/// `radius` is the niche radius `r` and `epsilon` the accuracy level.
///
/// Errors on points of different dimensions, non-finite coordinates, a
/// negative or non-finite radius or epsilon, or a non-finite `f_star`.
pub fn count_global_optima(
    solutions: &[(Vec<f64>, f64)],
    f_star: f64,
    n_global_optima: usize,
    radius: f64,
    epsilon: f64,
) -> Result<usize> {
    Ok(found_global_optima(solutions, f_star, n_global_optima, radius, epsilon)?.len())
}

/// How many of the known `optima` a solution set reaches: an optimum is
/// reached when some solution lies closer than `radius` to it with a reward of
/// at least `min_reward` (the rewards are the solutions' own: pass re-evaluated
/// ones where an algorithm reports estimates).
pub fn optima_reached(
    optima: &[Vec<f64>],
    solutions: &[Solution],
    radius: f64,
    min_reward: f64,
) -> usize {
    optima
        .iter()
        .filter(|o| {
            solutions
                .iter()
                .any(|s| s.reward >= min_reward && euclidean(&s.x, o) < radius)
        })
        .count()
}

fn check_runs(found_per_run: &[usize], n_global_optima: usize) -> Result<()> {
    if found_per_run.is_empty() {
        return Err(Error::input("no runs given; score at least one run"));
    }
    if n_global_optima == 0 {
        return Err(Error::param(
            "the number of global optima must be at least 1",
        ));
    }
    if let Some(i) = found_per_run.iter().position(|&c| c > n_global_optima) {
        return Err(Error::input(format!(
            "run {i} found {} optima, more than the {n_global_optima} global optima; \
             counts must be capped (use count_global_optima)",
            found_per_run[i]
        )));
    }
    Ok(())
}

/// The peak ratio `PR = sum_runs found / (n_global_optima x runs)` (Li et al.
/// 2013, section IV), from the number of global optima found in each run.
pub fn peak_ratio(found_per_run: &[usize], n_global_optima: usize) -> Result<f64> {
    check_runs(found_per_run, n_global_optima)?;
    let total: usize = found_per_run.iter().sum();
    Ok(total as f64 / (n_global_optima as f64 * found_per_run.len() as f64))
}

/// The success rate `SR`: the fraction of runs that found all
/// `n_global_optima` global optima (Li et al. 2013, section IV).
pub fn success_rate(found_per_run: &[usize], n_global_optima: usize) -> Result<f64> {
    check_runs(found_per_run, n_global_optima)?;
    let successes = found_per_run
        .iter()
        .filter(|&&c| c == n_global_optima)
        .count();
    Ok(successes as f64 / found_per_run.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(x: &[f64], f: f64) -> (Vec<f64>, f64) {
        (x.to_vec(), f)
    }

    #[test]
    fn duplicates_within_the_radius_count_once() {
        let sols = vec![
            s(&[0.0, 0.0], 1.0),
            s(&[0.005, 0.0], 1.0),
            s(&[0.0, 0.01], 0.999_999),
            s(&[1.0, 1.0], 1.0),
        ];
        assert_eq!(count_global_optima(&sols, 1.0, 10, 0.01, 1e-4).unwrap(), 2);
        assert_eq!(niche_seeds(&sols, 0.01).unwrap(), vec![0, 3]);
        // A smaller radius separates them.
        assert_eq!(count_global_optima(&sols, 1.0, 10, 0.001, 1e-4).unwrap(), 4);
    }

    #[test]
    fn epsilon_is_inclusive_and_sharp() {
        let sols = vec![s(&[0.0], 1.0 - 0.5e-4), s(&[1.0], 1.0 - 1.5e-4)];
        assert_eq!(count_global_optima(&sols, 1.0, 5, 0.01, 1e-4).unwrap(), 1);
        assert_eq!(count_global_optima(&sols, 1.0, 5, 0.01, 1e-3).unwrap(), 2);
        let exact = vec![s(&[0.0], 0.75)];
        assert_eq!(count_global_optima(&exact, 1.0, 5, 0.01, 0.25).unwrap(), 1);
        let just_out = vec![s(&[0.0], 1.0 - 1.000_001e-4)];
        assert_eq!(
            count_global_optima(&just_out, 1.0, 5, 0.01, 1e-4).unwrap(),
            0
        );
    }

    #[test]
    fn count_is_capped() {
        let sols: Vec<_> = (0..10).map(|i| s(&[f64::from(i)], 2.0)).collect();
        assert_eq!(count_global_optima(&sols, 2.0, 3, 0.5, 1e-5).unwrap(), 3);
        assert_eq!(
            found_global_optima(&sols, 2.0, 3, 0.5, 1e-5).unwrap(),
            vec![0, 1, 2]
        );
    }

    #[test]
    fn ordering_by_fitness_decides_the_seed() {
        // A worse point listed first must not shadow a better one nearby: the
        // better one becomes the seed and counts.
        let sols = vec![s(&[0.0], 0.9), s(&[0.004], 1.0)];
        assert_eq!(niche_seeds(&sols, 0.01).unwrap(), vec![1]);
        assert_eq!(count_global_optima(&sols, 1.0, 1, 0.01, 1e-3).unwrap(), 1);
        // And a poor seed still blocks its neighbourhood: every solution is
        // considered, whatever its fitness.
        let sols = vec![s(&[0.0], 0.5), s(&[0.02], 0.4), s(&[0.029], 0.4)];
        assert_eq!(niche_seeds(&sols, 0.01).unwrap(), vec![0, 1]);
        // NaN fitness sorts last and never counts.
        let sols = vec![s(&[0.0], f64::NAN), s(&[5.0], 1.0)];
        assert_eq!(niche_seeds(&sols, 0.01).unwrap(), vec![1, 0]);
        assert_eq!(count_global_optima(&sols, 1.0, 2, 0.01, 1e-3).unwrap(), 1);
    }

    #[test]
    fn radius_boundary_is_inclusive() {
        // Distance exactly 0.625 (all numbers exact in binary).
        let sols = vec![s(&[0.0, 0.0], 1.0), s(&[0.375, 0.5], 1.0)];
        assert_eq!(count_global_optima(&sols, 1.0, 5, 0.625, 1e-5).unwrap(), 1);
        assert_eq!(
            count_global_optima(&sols, 1.0, 5, 0.624_999, 1e-5).unwrap(),
            2
        );
    }

    #[test]
    fn bad_inputs_are_errors() {
        let sols = vec![s(&[0.0], 1.0), s(&[0.0, 1.0], 1.0)];
        assert!(count_global_optima(&sols, 1.0, 2, 0.1, 1e-3).is_err());
        let ok = vec![s(&[0.0], 1.0)];
        assert!(count_global_optima(&ok, 1.0, 2, -0.1, 1e-3).is_err());
        assert!(count_global_optima(&ok, 1.0, 2, 0.1, f64::NAN).is_err());
        assert!(count_global_optima(&ok, f64::INFINITY, 2, 0.1, 1e-3).is_err());
        assert!(count_global_optima(&[s(&[f64::NAN], 1.0)], 1.0, 2, 0.1, 1e-3).is_err());
        assert_eq!(count_global_optima(&[], 1.0, 2, 0.1, 1e-3).unwrap(), 0);
    }

    #[test]
    fn peak_ratio_and_success_rate() {
        let runs = [6, 4, 6, 0];
        assert!((peak_ratio(&runs, 6).unwrap() - 16.0 / 24.0).abs() < 1e-15);
        assert_eq!(success_rate(&runs, 6).unwrap(), 0.5);
        assert!(peak_ratio(&[], 6).is_err());
        assert!(peak_ratio(&[1], 0).is_err());
        assert!(success_rate(&[7], 6).is_err());
        assert_eq!(ACCURACY_LEVELS.len(), 5);
        assert_eq!(ACCURACY_LEVELS[3], 1e-4);
    }
}

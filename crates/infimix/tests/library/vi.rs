//! Variational inference for the DP mixture: the ELBO never decreases, weights are
//! multiplicities, well-separated clusters are recovered, bad input is an error, and
//! results do not depend on the number of threads.

use infimix::dpmm::concentration::Concentration;
use infimix::dpmm::mixture::Mixture;
use infimix::dpmm::vi::{ViFit, ViInit, ViMove, ViParams, ViState, fit_vi};
use infimix::niw::NiwPrior;
use nalgebra::DMatrix;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use super::common;

/// n points from an equal-weight mixture of isotropic Gaussians (sd `sd`) at
/// `means`; returns (data, true labels).
fn blobs(n: usize, means: &[Vec<f64>], sd: f64, seed: u64) -> (Vec<f64>, Vec<usize>) {
    let d = means[0].len();
    let k = means.len();
    let mix = Mixture::new(
        vec![1.0; k],
        means.to_vec(),
        vec![DMatrix::identity(d, d) * (sd * sd); k],
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = Vec::with_capacity(n * d);
    let mut labels = Vec::with_capacity(n);
    for _ in 0..n {
        let (c, x) = mix.sample(&mut rng);
        labels.push(c);
        data.extend(x);
    }
    (data, labels)
}

fn three_2d() -> Vec<Vec<f64>> {
    vec![vec![0.0, 0.0], vec![8.0, 0.0], vec![0.0, 8.0]]
}

fn four_4d() -> Vec<Vec<f64>> {
    (0..4)
        .map(|c| (0..4).map(|j| if j == c { 7.0 } else { 0.0 }).collect())
        .collect()
}

/// Normalised mutual information (arithmetic-mean normalisation).
fn nmi(a: &[usize], b: &[usize]) -> f64 {
    let n = a.len() as f64;
    let ka = a.iter().max().unwrap() + 1;
    let kb = b.iter().max().unwrap() + 1;
    let mut c = vec![0.0; ka * kb];
    for (&x, &y) in a.iter().zip(b) {
        c[x * kb + y] += 1.0;
    }
    let pa: Vec<f64> = (0..ka)
        .map(|x| (0..kb).map(|y| c[x * kb + y]).sum::<f64>() / n)
        .collect();
    let pb: Vec<f64> = (0..kb)
        .map(|y| (0..ka).map(|x| c[x * kb + y]).sum::<f64>() / n)
        .collect();
    let h = |p: &[f64]| {
        -p.iter()
            .filter(|v| **v > 0.0)
            .map(|v| v * v.ln())
            .sum::<f64>()
    };
    let mut mi = 0.0;
    for x in 0..ka {
        for y in 0..kb {
            let p = c[x * kb + y] / n;
            if p > 0.0 {
                mi += p * (p / (pa[x] * pb[y])).ln();
            }
        }
    }
    let (ha, hb) = (h(&pa), h(&pb));
    if ha + hb == 0.0 {
        1.0
    } else {
        2.0 * mi / (ha + hb)
    }
}

fn fit_with(
    prior: &NiwPrior,
    data: &[f64],
    weights: Option<&[f64]>,
    params: &ViParams,
    seed: u64,
) -> ViFit {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    fit_vi(prior.clone(), data, weights, params, &mut rng).unwrap()
}

fn assert_rel(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol * a.abs().max(b.abs()).max(1.0),
        "{what}: {a} vs {b}"
    );
}

fn assert_non_decreasing(elbo: &[f64], what: &str) {
    assert!(elbo.len() >= 2, "{what}: only {} iterations", elbo.len());
    for (t, w) in elbo.windows(2).enumerate() {
        assert!(
            w[1] >= w[0] - 1e-9 * w[0].abs(),
            "{what}: ELBO decreased at iteration {}: {} -> {} (by {})",
            t + 2,
            w[0],
            w[1],
            w[0] - w[1]
        );
    }
}

#[test]
fn elbo_never_decreases() {
    let sets = [
        ("2-D separated", blobs(300, &three_2d(), 1.0, 1), 2),
        (
            "2-D overlapping",
            blobs(
                300,
                &[vec![0.0, 0.0], vec![2.5, 0.0], vec![1.0, 2.0]],
                1.0,
                2,
            ),
            2,
        ),
        ("4-D", blobs(400, &four_4d(), 1.0, 3), 4),
    ];
    let concentrations = [Concentration::Fixed(1.0), Concentration::default()];
    let inits = [ViInit::default(), ViInit::Random];
    for (name, (data, _), d) in &sets {
        let n = data.len() / d;
        let mut wrng = ChaCha8Rng::seed_from_u64(9);
        let real_w: Vec<f64> = (0..n).map(|_| wrng.random::<f64>() * 2.0).collect();
        for weights in [None, Some(&real_w[..])] {
            let prior = NiwPrior::from_data(data, *d, weights).unwrap();
            for conc in concentrations {
                for init in &inits {
                    for seed in 0..2 {
                        let p = ViParams {
                            truncation: 12,
                            max_iter: 300,
                            tol: 1e-9,
                            concentration: conc,
                            init: init.clone(),
                            ..ViParams::default()
                        };
                        let f = fit_with(&prior, data, weights, &p, seed);
                        let what = format!(
                            "{name}, weighted {}, {conc:?}, {init:?}, seed {seed}",
                            weights.is_some()
                        );
                        assert_non_decreasing(&f.elbo, &what);
                        assert_eq!(f.elbo.len(), f.n_iter);
                        assert_eq!(f.trace.len(), f.n_iter);
                    }
                }
            }
        }
    }
}

#[test]
fn unit_weights_equal_the_unweighted_fit_exactly() {
    let (data, _) = blobs(400, &three_2d(), 1.0, 4);
    let ones = vec![1.0; 400];
    let prior = NiwPrior::from_data(&data, 2, None).unwrap();
    for conc in [Concentration::Fixed(0.5), Concentration::default()] {
        let p = ViParams {
            concentration: conc,
            ..ViParams::default()
        };
        let a = fit_with(&prior, &data, None, &p, 7);
        let b = fit_with(&prior, &data, Some(&ones), &p, 7);
        assert_eq!(a.elbo, b.elbo);
        assert_eq!(a.labels, b.labels);
        assert_eq!(a.responsibilities, b.responsibilities);
        assert_eq!(a.mixture, b.mixture);
    }
}

/// Integer weights (including 0) against the points duplicated that many times,
/// copies adjacent: the k-means++ draws are per centre, so both start from the same
/// responsibilities, and then every update agrees up to rounding.
#[test]
fn integer_weights_equal_duplicated_points() {
    for (means, n, d, seed) in [(three_2d(), 150, 2, 5u64), (four_4d(), 160, 4, 6)] {
        let (data, _) = blobs(n, &means, 1.0, seed);
        let mut wrng = ChaCha8Rng::seed_from_u64(seed + 100);
        let w: Vec<f64> = (0..n).map(|_| wrng.random_range(0..4u32) as f64).collect();
        assert!(w.contains(&0.0) && w.contains(&3.0));
        let mut dup = Vec::new();
        for i in 0..n {
            for _ in 0..w[i] as usize {
                dup.extend_from_slice(&data[i * d..(i + 1) * d]);
            }
        }
        let prior = NiwPrior::from_data(&data, d, Some(&w)).unwrap();
        for conc in [Concentration::Fixed(1.0), Concentration::default()] {
            let p = ViParams {
                truncation: 10,
                concentration: conc,
                ..ViParams::default()
            };
            let a = fit_with(&prior, &data, Some(&w), &p, 11);
            let b = fit_with(&prior, &dup, None, &p, 11);
            check_same_fit(&a, &b, &format!("d={d} {conc:?} k-means++"));
        }
        // From given initial responsibilities (rows copied for the duplicates).
        let t = 6;
        let mut rrng = ChaCha8Rng::seed_from_u64(seed + 200);
        let r: Vec<f64> = (0..n * t).map(|_| rrng.random::<f64>()).collect();
        let mut r_dup = Vec::new();
        for i in 0..n {
            for _ in 0..w[i] as usize {
                r_dup.extend_from_slice(&r[i * t..(i + 1) * t]);
            }
        }
        let p = |r: Vec<f64>| ViParams {
            truncation: t,
            init: ViInit::Responsibilities(r),
            ..ViParams::default()
        };
        let a = fit_with(&prior, &data, Some(&w), &p(r), 0);
        let b = fit_with(&prior, &dup, None, &p(r_dup), 0);
        check_same_fit(&a, &b, &format!("d={d} given responsibilities"));
    }
}

fn check_same_fit(a: &ViFit, b: &ViFit, what: &str) {
    assert_eq!(a.elbo.len(), b.elbo.len(), "{what}: iterations");
    for (x, y) in a.elbo.iter().zip(&b.elbo) {
        assert_rel(*x, *y, 1e-9, &format!("{what}: ELBO"));
    }
    assert_eq!(a.components, b.components, "{what}: components");
    assert_rel(a.alpha, b.alpha, 1e-9, &format!("{what}: alpha"));
    for (wa, wb) in a.mixture.weights().iter().zip(b.mixture.weights()) {
        assert_rel(*wa, *wb, 1e-9, &format!("{what}: weights"));
    }
    for (ma, mb) in a.mixture.means().iter().zip(b.mixture.means()) {
        for (x, y) in ma.iter().zip(&mb) {
            assert_rel(*x, *y, 1e-9, &format!("{what}: means"));
        }
    }
    for (ca, cb) in a.mixture.covariances().iter().zip(b.mixture.covariances()) {
        for (x, y) in ca.iter().zip(cb.iter()) {
            assert_rel(*x, *y, 1e-9, &format!("{what}: covariances"));
        }
    }
}

#[test]
fn recovers_three_separated_clusters() {
    let means = three_2d();
    for seed in 0..3 {
        let (data, truth) = blobs(600, &means, 1.0, 20 + seed);
        let prior = NiwPrior::from_data(&data, 2, None).unwrap();
        let f = fit_with(&prior, &data, None, &ViParams::default(), seed);
        assert!(
            f.converged,
            "seed {seed}: not converged in {} iterations",
            f.n_iter
        );
        assert_eq!(
            f.mixture.n_components(),
            3,
            "seed {seed}: {:?}",
            f.mixture.weights()
        );
        let score = nmi(&f.labels, &truth);
        assert!(score > 0.99, "seed {seed}: NMI {score}");
        for m in &means {
            let (k, dist) = f
                .mixture
                .means()
                .iter()
                .enumerate()
                .map(|(k, mk)| (k, ((mk[0] - m[0]).powi(2) + (mk[1] - m[1]).powi(2)).sqrt()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            // 200 points of sd 1: the mean's standard error is 0.07.
            assert!(
                dist < 0.3,
                "seed {seed}: true mean {m:?} is {dist} from the nearest"
            );
            assert!((f.mixture.weights()[k] - 1.0 / 3.0).abs() < 0.08);
            let cov = &f.mixture.covariances()[k];
            assert!((cov[(0, 0)] - 1.0).abs() < 0.3 && (cov[(1, 1)] - 1.0).abs() < 0.3);
        }
    }
}

/// Weight 0 removes a point from the model: zero-weighting one of three clusters
/// leaves two components.
#[test]
fn zero_weighted_cluster_is_ignored() {
    let (data, truth) = blobs(600, &three_2d(), 1.0, 30);
    let w: Vec<f64> = truth
        .iter()
        .map(|&c| if c == 2 { 0.0 } else { 1.0 })
        .collect();
    let prior = NiwPrior::from_data(&data, 2, Some(&w)).unwrap();
    let f = fit_with(&prior, &data, Some(&w), &ViParams::default(), 1);
    assert_eq!(f.mixture.n_components(), 2, "{:?}", f.mixture.weights());
    assert_eq!(f.labels.len(), 600);
    assert!(f.labels.iter().all(|&l| l < 2));
}

#[test]
fn bad_input_is_an_error() {
    let (data, _) = blobs(50, &three_2d(), 1.0, 40);
    let prior = NiwPrior::from_data(&data, 2, None).unwrap();
    let p = ViParams::default();
    let run = |data: &[f64], w: Option<&[f64]>, p: &ViParams| {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        fit_vi(prior.clone(), data, w, p, &mut rng)
    };
    let mut nan = data.clone();
    nan[17] = f64::NAN;
    let e = run(&nan, None, &p).unwrap_err();
    assert!(e.to_string().contains("NaN"), "{e}");
    let mut inf = data.clone();
    inf[3] = f64::INFINITY;
    assert!(run(&inf, None, &p).is_err());
    assert!(
        run(&data[..99], None, &p).is_err(),
        "not a whole number of points"
    );
    assert!(run(&[], None, &p).is_err(), "empty data");
    let prior4 = NiwPrior::thesis(4).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    assert!(
        fit_vi(prior4, &data[..98], None, &p, &mut rng).is_err(),
        "wrong dimension"
    );
    assert!(run(&data, Some(&[0.0; 50]), &p).is_err(), "zero weights");
    let mut neg = vec![1.0; 50];
    neg[4] = -1.0;
    assert!(run(&data, Some(&neg), &p).is_err(), "negative weight");
    let mut wnan = vec![1.0; 50];
    wnan[4] = f64::NAN;
    assert!(run(&data, Some(&wnan), &p).is_err(), "NaN weight");
    assert!(
        run(&data, Some(&[1.0; 49]), &p).is_err(),
        "weights of the wrong length"
    );
    let bad = [
        ViParams {
            truncation: 0,
            ..ViParams::default()
        },
        ViParams {
            max_iter: 0,
            ..ViParams::default()
        },
        ViParams {
            tol: f64::NAN,
            ..ViParams::default()
        },
        ViParams {
            tol: -1.0,
            ..ViParams::default()
        },
        ViParams {
            prune_fraction: 1.0,
            ..ViParams::default()
        },
        ViParams {
            n_init: 0,
            ..ViParams::default()
        },
        ViParams {
            concentration: Concentration::Fixed(0.0),
            ..ViParams::default()
        },
        ViParams {
            truncation: 3,
            init: ViInit::Responsibilities(vec![1.0; 149]),
            ..ViParams::default()
        },
        ViParams {
            truncation: 3,
            init: ViInit::Responsibilities(vec![0.0; 150]),
            ..ViParams::default()
        },
        ViParams {
            truncation: 3,
            init: ViInit::Responsibilities(vec![-1.0; 150]),
            ..ViParams::default()
        },
    ];
    for p in &bad {
        assert!(run(&data, None, p).is_err(), "{p:?} accepted");
    }
    let e = run(&data, None, &bad[0]).unwrap_err();
    assert!(e.to_string().contains("truncation"), "{e}");
}

/// With `n_init` starts the fit is the one of highest final ELBO among them,
/// and the first start is the `n_init = 1` fit: the ELBO is never lower, and on
/// overlapping clusters, where the k-means++ start matters, it is higher for
/// some seeds (it would never be if the extra starts were ignored).
#[test]
fn several_starts_keep_the_best_elbo() {
    let means = [
        vec![0.0, 0.0],
        vec![2.5, 0.0],
        vec![1.2, 2.2],
        vec![6.0, 1.0],
    ];
    let (data, _) = blobs(400, &means, 1.0, 21);
    let prior = NiwPrior::from_data(&data, 2, None).unwrap();
    let last = |f: &ViFit| *f.elbo.last().unwrap();
    let mut better = 0;
    for seed in 0..8 {
        let one = fit_with(&prior, &data, None, &ViParams::default(), seed);
        let four = ViParams {
            n_init: 4,
            ..ViParams::default()
        };
        let best = fit_with(&prior, &data, None, &four, seed);
        assert!(
            last(&best) >= last(&one),
            "seed {seed}: n_init = 4 lost ELBO"
        );
        if last(&best) > last(&one) + 1e-9 * last(&one).abs() {
            better += 1;
        }
    }
    assert!(better >= 1, "four starts never beat the first");
}

#[test]
fn same_result_for_one_and_two_threads() {
    let means: Vec<Vec<f64>> = (0..5)
        .map(|c| vec![6.0 * c as f64, (c % 2) as f64 * 6.0])
        .collect();
    let (data, _) = blobs(3000, &means, 1.0, 50);
    let mut wrng = ChaCha8Rng::seed_from_u64(51);
    let w: Vec<f64> = (0..3000).map(|_| wrng.random::<f64>()).collect();
    let prior = NiwPrior::from_data(&data, 2, Some(&w)).unwrap();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| fit_with(&prior, &data, Some(&w), &ViParams::default(), 3))
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.elbo, b.elbo);
    assert_eq!(a.responsibilities, b.responsibilities);
    assert_eq!(a.labels, b.labels);
    assert_eq!(a.mixture, b.mixture);
}

/// The state machine: plain steps equal `fit_vi` without merges; merge rounds only
/// add non-decreasing iterations.
#[test]
fn state_machine_steps_match_fit() {
    let (data, _) = blobs(300, &three_2d(), 1.0, 60);
    let prior = NiwPrior::from_data(&data, 2, None).unwrap();
    let p = ViParams {
        merge_trials: 0,
        ..ViParams::default()
    };
    let f = fit_with(&prior, &data, None, &p, 8);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut st = ViState::new(prior.clone(), &data, None, &p, &mut rng).unwrap();
    for _ in 0..f.n_iter {
        let s = st.step().unwrap();
        assert_eq!(s.kind, ViMove::Iteration);
    }
    assert_eq!(st.elbo(), &f.elbo[..]);
    assert_eq!(st.converged(), f.converged);
    let before = *st.elbo().last().unwrap();
    let moved = st.merge_round().unwrap();
    let mut last = before;
    for s in &moved {
        assert!(s.elbo > last);
        last = s.elbo;
    }
    assert_eq!(st.n_iter(), f.n_iter + moved.len());
}

#[test]
fn params_round_trip_through_serde() {
    let p = ViParams {
        truncation: 7,
        init: ViInit::Random,
        concentration: Concentration::Fixed(2.0),
        ..ViParams::default()
    };
    let s = serde_json::to_string(&p).unwrap();
    let back: ViParams = serde_json::from_str(&s).unwrap();
    assert_eq!(back, p);
    let partial: ViParams = serde_json::from_str(r#"{"truncation": 5}"#).unwrap();
    assert_eq!(partial.truncation, 5);
    assert_eq!(partial.max_iter, ViParams::default().max_iter);
    assert!(serde_json::from_str::<ViParams>(r#"{"truncaton": 5}"#).is_err());
}

/// Over-segmented starts (T = 20 k-means++ centres) are merged back: ten 2-D
/// clusters and four 4-D clusters are found exactly.
#[test]
fn merges_recover_ten_2d_and_four_4d_clusters() {
    let ten: Vec<Vec<f64>> = (0..10)
        .map(|c| vec![8.0 * (c % 4) as f64, 8.0 * (c / 4) as f64])
        .collect();
    for (means, d) in [(ten, 2), (four_4d(), 4)] {
        let k = means.len();
        for seed in 0..2 {
            let (data, truth) = blobs(100 * k, &means, 1.0, 70 + seed);
            let prior = NiwPrior::from_data(&data, d, None).unwrap();
            let f = fit_with(&prior, &data, None, &ViParams::default(), seed);
            let what = format!("d={d} k={k} seed={seed}");
            assert!(f.converged, "{what}: {} iterations", f.n_iter);
            assert_eq!(
                f.mixture.n_components(),
                k,
                "{what}: {:?}",
                f.mixture.weights()
            );
            let score = nmi(&f.labels, &truth);
            assert!(score > 0.99, "{what}: NMI {score}");
            assert_non_decreasing(&f.elbo, &what);
        }
    }
}

/// One Gaussian started as a core and two pieces on either side (2-D, 20 000
/// points: x_0 < -1, |x_0| <= 1, x_0 > 1): merging the core with one piece loses
/// ELBO while the other piece still overlaps it, so only the merge of all three
/// ends at the one cluster there is.
#[test]
fn a_core_and_two_pieces_are_merged_into_one() {
    let (data, _) = blobs(20_000, &[vec![0.0, 0.0]], 1.0, 90);
    let t = 3;
    let r: Vec<f64> = data
        .chunks(2)
        .flat_map(|x| {
            let k = if x[0] < -1.0 {
                1
            } else if x[0] > 1.0 {
                2
            } else {
                0
            };
            (0..t).map(move |j| if j == k { 1.0 } else { 0.0 })
        })
        .collect();
    let prior = NiwPrior::from_data(&data, 2, None).unwrap();
    let p = ViParams {
        truncation: t,
        init: ViInit::Responsibilities(r),
        ..ViParams::default()
    };
    let f = fit_with(&prior, &data, None, &p, 0);
    assert_eq!(f.mixture.n_components(), 1, "{:?}", f.mixture.weights());
    assert!(
        f.trace
            .iter()
            .any(|s| matches!(s.kind, ViMove::MergeThree { .. })),
        "no merge of three"
    );
    assert_non_decreasing(&f.elbo, "core and pieces");
}

/// Data with a large common offset (two clusters 10 sd apart around 1e14, as
/// Unix times in microseconds are) get the partition and, to rounding, the
/// ELBO of the same data centred, for the learned prior (the CLI's default)
/// and the fixed data prior: the fit works on the data minus their mean.
/// Before, the sums sum_i r_ik x_i rounded at the scale of the offset: the
/// labels held up to 1e15 here but the ELBO was 6% off at 1e15, and above
/// 2e15 the two clusters were merged into one.
#[test]
fn a_large_common_offset_gives_the_fit_of_the_centred_data() {
    let params = ViParams::default();
    common::check_offsets_give_the_centred_fit(|base, x| {
        let f = fit_vi(base, x, None, &params, &mut ChaCha8Rng::seed_from_u64(3))?;
        Ok(common::OffsetFit {
            labels: f.labels,
            score: *f.elbo.last().unwrap(),
            means: f.mixture.means(),
            mu_0: f.prior.mu_0().to_vec(),
        })
    });
}

/// Weights whose sum overflows get an error that says what to change (before:
/// "the sample weights sum to inf"), and so do data whose variance overflows.
#[test]
fn overflowing_weights_and_data_get_errors_that_say_what_to_change() {
    let (data, _) = blobs(60, &three_2d(), 1.0, 41);
    let prior = NiwPrior::thesis(2).unwrap();
    let p = ViParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let w = vec![1e308; 60];
    let e = fit_vi(prior.clone(), &data, Some(&w), &p, &mut rng)
        .unwrap_err()
        .to_string();
    assert!(e.contains("weights sum to more than f64 can hold"), "{e}");
    let huge: Vec<f64> = data.iter().map(|v| v * 1e199).collect();
    let e = fit_vi(prior, &huge, None, &p, &mut rng)
        .unwrap_err()
        .to_string();
    assert!(e.contains("rescale the data"), "{e}");
}

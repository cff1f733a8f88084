//! The Gibbs sampler: unit weights are the unweighted sampler, warm starts,
//! recovery of separated clusters, and errors on bad input.

use infimix::dpmm::concentration::Concentration;
use infimix::dpmm::gibbs::{
    Estimate, GibbsFitParams, GibbsParams, GibbsSampler, Init, Variant, fit_gibbs,
    fit_gibbs_observed,
};
use infimix::metrics::clustering::ari;
use infimix::niw::{NiwHyperprior, NiwPrior};
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::common;

/// Three unit-variance 2-D clusters at distance 10, 60 points each.
fn three_clusters(seed: u64) -> (Vec<f64>, Vec<usize>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let centres = [[0.0, 0.0], [10.0, 0.0], [5.0, 9.0]];
    let mut x = Vec::new();
    let mut truth = Vec::new();
    for (k, c) in centres.iter().enumerate() {
        for _ in 0..60 {
            for cj in c {
                let z: f64 = StandardNormal.sample(&mut rng);
                x.push(cj + z);
            }
            truth.push(k);
        }
    }
    (x, truth)
}

/// An observer that stops the chain after sweep t gives the fit of t sweeps,
/// for either estimate (what `infimix cluster --max-seconds` relies on).
#[test]
fn a_chain_stopped_after_t_sweeps_is_the_fit_of_t_sweeps() {
    let (x, _) = three_clusters(2);
    let prior = NiwPrior::from_data(&x, 2, None).unwrap();
    for estimate in [Estimate::Last, Estimate::MaxJoint] {
        let params = |sweeps| GibbsFitParams {
            sampler: GibbsParams::default(),
            init: Init::Sequential,
            sweeps,
            estimate,
        };
        let short = fit_gibbs(
            prior.clone(),
            &x,
            None,
            &params(7),
            &mut ChaCha8Rng::seed_from_u64(3),
        )
        .unwrap();
        let mut seen = 0;
        let stopped = fit_gibbs_observed(
            prior.clone(),
            &x,
            None,
            &params(50),
            &mut ChaCha8Rng::seed_from_u64(3),
            |_, st| {
                seen += 1;
                if st.sweep == 7 {
                    std::ops::ControlFlow::Break(())
                } else {
                    std::ops::ControlFlow::Continue(())
                }
            },
        )
        .unwrap();
        assert_eq!(seen, 7);
        assert_eq!(stopped.trace, short.trace);
        assert_eq!(stopped.labels, short.labels);
        assert_eq!(stopped.chosen_sweep, short.chosen_sweep);
        assert_eq!(stopped.log_joint.to_bits(), short.log_joint.to_bits());
    }
}

#[test]
fn unit_weights_are_exactly_the_unweighted_sampler() {
    let (x, _) = three_clusters(1);
    let prior = NiwPrior::from_data(&x, 2, None).unwrap();
    for variant in [Variant::Collapsed, Variant::Uncollapsed] {
        let params = GibbsParams {
            variant,
            ..GibbsParams::default()
        };
        let ones = vec![1.0; x.len() / 2];
        let a = fit_gibbs(
            prior.clone(),
            &x,
            None,
            &GibbsFitParams {
                sampler: params.clone(),
                init: Init::Sequential,
                sweeps: 20,
                estimate: Estimate::Last,
            },
            &mut ChaCha8Rng::seed_from_u64(7),
        )
        .unwrap();
        let b = fit_gibbs(
            prior.clone(),
            &x,
            Some(&ones),
            &GibbsFitParams {
                sampler: params,
                init: Init::Sequential,
                sweeps: 20,
                estimate: Estimate::Last,
            },
            &mut ChaCha8Rng::seed_from_u64(7),
        )
        .unwrap();
        assert_eq!(a.labels, b.labels);
        assert_eq!(a.trace, b.trace);
    }
}

#[test]
fn recovers_separated_clusters_from_one_cluster_with_split_merge() {
    let (x, truth) = three_clusters(2);
    let prior = NiwPrior::from_data(&x, 2, None).unwrap();
    let fit = fit_gibbs(
        prior,
        &x,
        None,
        &GibbsFitParams {
            sampler: GibbsParams::default(),
            init: Init::OneCluster,
            sweeps: 30,
            estimate: Estimate::MaxJoint,
        },
        &mut ChaCha8Rng::seed_from_u64(3),
    )
    .unwrap();
    assert!(
        ari(&fit.labels, &truth).unwrap() > 0.99,
        "{:?}",
        fit.trace.last()
    );
    assert_eq!(fit.mixture.n_components(), 3);
    // The means are the clusters' sample means to the prior's tiny shrinkage.
    for m in fit.mixture.means() {
        assert!(m[0] > -1.0 && m[0] < 11.0);
    }
}

#[test]
fn warm_start_keeps_a_good_partition() {
    let (x, truth) = three_clusters(4);
    let prior = NiwPrior::from_data(&x, 2, None).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let params = GibbsParams {
        concentration: Concentration::Fixed(1.0),
        ..GibbsParams::default()
    };
    let mut s = GibbsSampler::new(
        prior,
        &x,
        None,
        params,
        &Init::Labels(truth.clone()),
        &mut rng,
    )
    .unwrap();
    assert_eq!(s.clusters(), 3);
    assert!(ari(&s.labels(), &truth).unwrap() > 0.999);
    let st = s.sweep(&mut rng).unwrap();
    assert_eq!(st.clusters, 3);
    assert!(ari(&s.labels(), &truth).unwrap() > 0.98);
}

#[test]
fn subsample_start_with_every_point_is_the_sequential_start() {
    let (x, _) = three_clusters(9);
    let prior = NiwPrior::from_data(&x, 2, None).unwrap();
    let run = |init: &Init| {
        fit_gibbs(
            prior.clone(),
            &x,
            None,
            &GibbsFitParams {
                sampler: GibbsParams::default(),
                init: init.clone(),
                sweeps: 5,
                estimate: Estimate::Last,
            },
            &mut ChaCha8Rng::seed_from_u64(10),
        )
        .unwrap()
    };
    let a = run(&Init::Sequential);
    let b = run(&Init::Subsample {
        points: 180,
        sweeps: 7,
    });
    assert_eq!(a.labels, b.labels);
    assert_eq!(a.trace, b.trace);
}

#[test]
fn subsample_start_is_a_consistent_partition_of_every_point() {
    let (x, truth) = three_clusters(11);
    let mut w = vec![1.0; truth.len()];
    w[3] = 0.0;
    w[70] = 2.5;
    let prior = NiwPrior::from_data(&x, 2, Some(&w)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let s = GibbsSampler::new(
        prior.clone(),
        &x,
        Some(&w),
        GibbsParams::default(),
        &Init::Subsample {
            points: 90,
            sweeps: 10,
        },
        &mut rng,
    )
    .unwrap();
    // Every point is seated (the starting state may keep a stray singleton or two,
    // as the sequential start does).
    assert_eq!(s.labels().len(), truth.len());
    assert!(ari(&s.labels(), &truth).unwrap() > 0.95);
    // The caches are those of the labels: the same state built from the labels has
    // the same joint density.
    let again = GibbsSampler::new(
        prior.clone(),
        &x,
        Some(&w),
        GibbsParams {
            concentration: Concentration::Fixed(s.alpha()),
            ..GibbsParams::default()
        },
        &Init::Labels(s.labels()),
        &mut rng,
    )
    .unwrap();
    let (a, b) = (s.log_joint(), again.log_joint());
    assert!((a - b).abs() < 1e-8 * a.abs(), "{a} against {b}");
    let err = GibbsSampler::new(
        prior,
        &x,
        None,
        GibbsParams::default(),
        &Init::Subsample {
            points: 1,
            sweeps: 10,
        },
        &mut rng,
    )
    .err()
    .unwrap()
    .to_string();
    assert!(err.contains("at least 2"), "{err}");
}

#[test]
fn zero_weight_points_sit_out_and_are_labelled_afterwards() {
    let (x, truth) = three_clusters(6);
    let mut w = vec![1.0; truth.len()];
    w[0] = 0.0;
    w[100] = 0.0;
    let prior = NiwPrior::from_data(&x, 2, Some(&w)).unwrap();
    let fit = fit_gibbs(
        prior,
        &x,
        Some(&w),
        &GibbsFitParams {
            sampler: GibbsParams::default(),
            init: Init::Sequential,
            sweeps: 20,
            estimate: Estimate::MaxJoint,
        },
        &mut ChaCha8Rng::seed_from_u64(8),
    )
    .unwrap();
    assert!(ari(&fit.labels, &truth).unwrap() > 0.98);
}

/// The fit's labels are the Bayes classifier of its mixture (each point to its
/// most probable component); the chosen state's own labels are draws, which put
/// some points between two overlapping clusters in the less probable one.
#[test]
fn labels_are_the_mixtures_argmax_and_beat_the_sampled_ones_on_overlaps() {
    // Two unit-variance 2-D Gaussians 2.5 apart, 400 points each.
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let (mut x, mut truth) = (Vec::new(), Vec::new());
    for (k, c) in [[0.0, 0.0], [2.5, 0.0]].iter().enumerate() {
        for _ in 0..400 {
            for cj in c {
                let z: f64 = StandardNormal.sample(&mut rng);
                x.push(cj + z);
            }
            truth.push(k);
        }
    }
    let prior = NiwHyperprior::from_data(&x, 2, None).unwrap();
    let fit = fit_gibbs(
        prior,
        &x,
        None,
        &GibbsFitParams::default(),
        &mut ChaCha8Rng::seed_from_u64(4),
    )
    .unwrap();
    assert_eq!(fit.mixture.n_components(), 2);
    let predicted: Vec<usize> = x.chunks(2).map(|p| fit.mixture.predict(p)).collect();
    assert_eq!(fit.labels, predicted);
    let moved = fit
        .labels
        .iter()
        .zip(&fit.state_labels)
        .filter(|(a, b)| a != b)
        .count();
    assert!(moved > 0, "the sampled labels are the argmax labels");
    let (argmax, sampled) = (
        ari(&fit.labels, &truth).unwrap(),
        ari(&fit.state_labels, &truth).unwrap(),
    );
    assert!(argmax > sampled, "argmax ARI {argmax} <= sampled {sampled}");
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let prior = NiwPrior::new(vec![0.0, 0.0], 1.0, vec![1.0, 0.0, 0.0, 1.0], 3.0).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let p = GibbsParams::default();
    let e = |data: &[f64], w: Option<&[f64]>, init: &Init| {
        GibbsSampler::new(
            prior.clone(),
            data,
            w,
            p.clone(),
            init,
            &mut ChaCha8Rng::seed_from_u64(0),
        )
        .err()
        .unwrap()
        .to_string()
    };
    assert!(e(&[1.0, f64::NAN], None, &Init::Sequential).contains("NaN"));
    assert!(e(&[1.0, 2.0, 3.0], None, &Init::Sequential).contains("2-dimensional"));
    assert!(e(&[], None, &Init::Sequential).contains("empty"));
    assert!(e(&[1.0, 2.0], Some(&[0.0]), &Init::Sequential).contains("sum to zero"));
    assert!(e(&[1.0, 2.0], None, &Init::Labels(vec![0, 1])).contains("2 labels for 1 points"));
    let bad = GibbsParams {
        concentration: Concentration::Fixed(-1.0),
        ..GibbsParams::default()
    };
    assert!(
        GibbsSampler::new(
            prior.clone(),
            &[1.0, 2.0],
            None,
            bad,
            &Init::Sequential,
            &mut rng
        )
        .is_err()
    );
    assert!(
        fit_gibbs(
            prior,
            &[1.0, 2.0],
            None,
            &GibbsFitParams {
                sampler: p,
                init: Init::Sequential,
                sweeps: 0,
                estimate: Estimate::Last,
            },
            &mut rng,
        )
        .is_err()
    );
}

/// Data with a large common offset (two clusters 10 sd apart around 1e14, as
/// Unix times in microseconds are) get the partition of the same data centred,
/// for the learned prior (the CLI's default) and the fixed data prior: the
/// sampler works on the data minus their mean. Before, the offset entered the
/// caches' rounding: at 1e14 the data prior gave 3 clusters, at 1e15 the
/// learned prior 4 and the data prior "covariance is not positive definite".
#[test]
fn a_large_common_offset_gives_the_partition_of_the_centred_data() {
    let params = GibbsFitParams::default();
    common::check_offsets_give_the_centred_fit(|base, x| {
        let f = fit_gibbs(base, x, None, &params, &mut ChaCha8Rng::seed_from_u64(3))?;
        Ok(common::OffsetFit {
            labels: f.labels,
            score: f.log_joint,
            means: f.mixture.means(),
            mu_0: f.prior.mu_0().to_vec(),
        })
    });
}

/// Data too large for the fit's arithmetic and weights whose sum overflows get
/// errors that say what to change, whichever prior the fit is given.
#[test]
fn overflowing_data_and_weights_get_errors_that_say_what_to_change() {
    let x: Vec<f64> = common::offset_clusters(10, 2)
        .iter()
        .map(|v| v * 1e199 + 1e200)
        .collect();
    let params = GibbsFitParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    // The default priors (before: "Psi_0 contains +infinity" and "the
    // hyperprior's shape D must be finite and positive").
    for e in [
        NiwPrior::from_data(&x, 2, None).unwrap_err(),
        NiwHyperprior::from_data(&x, 2, None).unwrap_err(),
        fit_gibbs(NiwPrior::thesis(2).unwrap(), &x, None, &params, &mut rng).unwrap_err(),
    ] {
        let e = e.to_string();
        assert!(
            e.contains("coordinate 0") && e.contains("rescale the data"),
            "{e}"
        );
        assert!(e.contains("divide every value by 1e200"), "{e}");
    }
    // Weights of 1e308 (before: "mixture weights sum to zero").
    let (x, _) = three_clusters(3);
    let w = vec![1e308; x.len() / 2];
    for e in [
        NiwPrior::from_data(&x, 2, Some(&w)).unwrap_err(),
        fit_gibbs(
            NiwPrior::thesis(2).unwrap(),
            &x,
            Some(&w),
            &params,
            &mut rng,
        )
        .unwrap_err(),
    ] {
        let e = e.to_string();
        assert!(e.contains("weights sum to more than f64 can hold"), "{e}");
        assert!(e.contains("--relative-weights"), "{e}");
    }
    // Rescaled as relative weights they fit like unit weights.
    let rel = infimix::dpmm::relative_weights(&w);
    assert!(
        rel.iter().all(|&v| (v - 1.0).abs() < 1e-12),
        "{:?}",
        &rel[..3]
    );
}

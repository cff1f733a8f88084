//! Data recorded on a lattice (grey levels, counts): the fits dequantise them
//! (`infimix::niw::resolution`), so that exact ties do not become clusters.

use infimix::dpmm::gibbs::{GibbsFitParams, fit_gibbs};
use infimix::dpmm::vi::{ViParams, fit_vi};
use infimix::metrics::clustering::ari;
use infimix::niw::{NiwHyperprior, resolution};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};

/// Three clusters of 150 points in 12 dimensions, on the integers as images
/// are: eight coordinates N(mu_k, 1.5^2) rounded (mu_k 6 apart), four "rare
/// pixels" that are 0 in nine points of ten and 1 otherwise, whatever the
/// cluster. Without dequantising, the points whose rare pixels are all 0 have
/// zero scatter there and the posterior groups them by those patterns instead
/// of by cluster.
fn grey_levels(seed: u64) -> (Vec<f64>, Vec<usize>, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 1.5).unwrap();
    let d = 12;
    let (mut x, mut labels) = (Vec::new(), Vec::new());
    for k in 0..3 {
        for _ in 0..150 {
            for j in 0..8 {
                let mu: f64 = if (j + k) % 3 == 0 { 6.0 } else { 0.0 };
                x.push((mu + noise.sample(&mut rng)).round());
            }
            for _ in 8..d {
                x.push(if rng.random::<f64>() < 0.1 { 1.0 } else { 0.0 });
            }
            labels.push(k);
        }
    }
    (x, labels, d)
}

#[test]
fn grey_levels_are_clustered_by_cluster_not_by_their_ties() {
    let (x, truth, d) = grey_levels(7);
    assert!(resolution(&x, d).iter().all(|&q| q == 1.0));
    for seed in 0..3 {
        let prior = NiwHyperprior::from_data(&x, d, None).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let g = fit_gibbs(
            prior.clone(),
            &x,
            None,
            &GibbsFitParams::default(),
            &mut rng,
        )
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let v = fit_vi(prior, &x, None, &ViParams::default(), &mut rng).unwrap();
        for (method, labels) in [("gibbs", &g.labels), ("vi", &v.labels)] {
            let a = ari(&truth, labels).unwrap();
            assert!(a > 0.95, "{method}, seed {seed}: ARI {a}");
        }
    }
}

/// Continuous data have no resolution, and neither have continuous data with
/// duplicated rows (ties off a lattice), so both are fitted as they are: integer
/// weights still give the fit of duplicated points (tests `vi::` and
/// `gibbs_enumeration::`).
#[test]
fn continuous_data_and_duplicated_rows_are_fitted_as_they_are() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let n01 = Normal::new(0.0, 1.0).unwrap();
    let x: Vec<f64> = (0..300).map(|_| n01.sample(&mut rng)).collect();
    assert_eq!(resolution(&x, 3), vec![0.0; 3]);
    let mut dup = x.clone();
    dup.extend_from_slice(&x[..60]);
    assert_eq!(resolution(&dup, 3), vec![0.0; 3]);
}

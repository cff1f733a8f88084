//! Fits a Dirichlet-process mixture of Gaussians to weighted points, by Gibbs
//! sampling and by variational inference: the number of clusters is inferred.
//! A weight is a multiplicity (weight 2 counts like a duplicated point).
//!
//! ```sh
//! cargo run --release --example fit_mixture
//! ```

use infimix::dpmm::gibbs::{GibbsFitParams, fit_gibbs};
use infimix::dpmm::vi::{ViParams, fit_vi};
use infimix::niw::NiwPrior;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

fn main() -> infimix::Result<()> {
    // Three round clusters in 2-D, 300 points each, one point per row (flat).
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let centres = [[-4.0, 0.0], [0.0, 4.0], [4.0, 0.0]];
    let mut data = Vec::new();
    let mut weights = Vec::new();
    for c in centres {
        for _ in 0..300 {
            for m in c {
                let z: f64 = StandardNormal.sample(&mut rng);
                data.push(m + 0.7 * z);
            }
            // Integer weights 1 to 3: the same fit as repeating the points.
            weights.push(rng.random_range(1..=3) as f64);
        }
    }
    // The prior set from the data (its mean and spread), which works at any scale.
    let prior = NiwPrior::from_data(&data, 2, Some(&weights))?;

    let gibbs = fit_gibbs(
        prior.clone(),
        &data,
        Some(&weights),
        &GibbsFitParams::default(),
        &mut ChaCha8Rng::seed_from_u64(1),
    )?;
    let vi = fit_vi(
        prior,
        &data,
        Some(&weights),
        &ViParams::default(),
        &mut ChaCha8Rng::seed_from_u64(1),
    )?;
    for (method, mixture) in [("Gibbs", &gibbs.mixture), ("VI", &vi.mixture)] {
        println!("{method}: {} clusters", mixture.n_components());
        for (w, mean) in mixture.weights().iter().zip(mixture.means()) {
            println!("  weight {w:.3}  mean ({:>6.3}, {:>6.3})", mean[0], mean[1]);
        }
    }
    Ok(())
}

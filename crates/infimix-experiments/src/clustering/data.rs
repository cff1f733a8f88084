//! The data sets of the clustering experiments (thesis Table 5.1).

use crate::args::PriorKind;
use infimix_io::csv::Points;
use rand::rngs::ChaCha8Rng;
use rand::seq::SliceRandom;
use rand_distr::{Distribution, StandardNormal};

/// Which experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Problem {
    /// Thesis 5.1.1.
    TwoD,
    /// Thesis 5.1.2.
    FourD,
}

impl Problem {
    pub(super) fn name(self) -> &'static str {
        match self {
            Problem::TwoD => "clustering-2d",
            Problem::FourD => "clustering-4d",
        }
    }
    /// True means (thesis Table 5.1).
    pub(super) fn means(self) -> Vec<Vec<f64>> {
        match self {
            Problem::TwoD => vec![
                vec![-5.0, 5.0],
                vec![-5.0, -5.0],
                vec![5.0, 5.0],
                vec![5.0, -5.0],
                vec![15.0, -5.0],
                vec![15.0, 5.0],
            ],
            Problem::FourD => vec![
                vec![-5.0, 5.0, -2.0, 2.0],
                vec![-5.0, -5.0, -2.0, -2.0],
                vec![5.0, 5.0, 2.0, 2.0],
                vec![5.0, -5.0, 2.0, -2.0],
            ],
        }
    }
    /// Points per cluster.
    pub(super) fn sizes(self) -> Vec<usize> {
        match self {
            Problem::TwoD => vec![17, 17, 17, 17, 16, 16],
            Problem::FourD => vec![50; 4],
        }
    }
}

pub(super) const PRIORS: [PriorKind; 3] = [PriorKind::Thesis, PriorKind::Data, PriorKind::Learned];
/// A cluster "counts" when it holds more than this fraction of the data (thesis 6.1).
pub(super) const BIG: f64 = 0.05;

/// One repeat's data.
pub(super) struct DataSet {
    pub(super) points: Points,
    pub(super) truth: Vec<usize>,
    pub(super) sample_means: Vec<Vec<f64>>,
}

pub(super) fn draw_data(problem: Problem, rng: &mut ChaCha8Rng) -> DataSet {
    let means = problem.means();
    let sizes = problem.sizes();
    let d = means[0].len();
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
    for (j, (mu, &m)) in means.iter().zip(&sizes).enumerate() {
        for _ in 0..m {
            let x: Vec<f64> = mu
                .iter()
                .map(|&c| {
                    let z: f64 = StandardNormal.sample(rng);
                    c + z
                })
                .collect();
            rows.push((j, x));
        }
    }
    rows.shuffle(rng);
    let n = rows.len();
    let mut sample_means = vec![vec![0.0; d]; means.len()];
    for (j, x) in &rows {
        for (s, v) in sample_means[*j].iter_mut().zip(x) {
            *s += v;
        }
    }
    for (s, &m) in sample_means.iter_mut().zip(&sizes) {
        for v in s.iter_mut() {
            *v /= m as f64;
        }
    }
    DataSet {
        truth: rows.iter().map(|r| r.0).collect(),
        points: Points {
            n,
            d,
            data: rows.iter().flat_map(|r| r.1.iter().copied()).collect(),
            header: None,
        },
        sample_means,
    }
}

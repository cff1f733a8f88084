//! One fit of one repeat and the summaries over repeats.

use super::data::{BIG, DataSet, Problem};
use crate::args::PriorKind;
use anyhow::Result;
use infimix::dpmm::concentration::Concentration;
use infimix::dpmm::gibbs::{Estimate, GibbsFitParams, GibbsParams, Init, fit_gibbs_observed};
use infimix::metrics::clustering::ari;
use rand::rngs::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// One fit of one repeat.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct FitRecord {
    pub(super) repeat: usize,
    pub(super) final_ari: f64,
    pub(super) clusters: usize,
    pub(super) big_clusters: usize,
    pub(super) right_k: bool,
    pub(super) chosen_sweep: usize,
    pub(super) alpha: f64,
    /// Per true cluster: the fitted component holding most of its points.
    pub(super) matched: Vec<usize>,
    /// Per true cluster: that component's mean.
    pub(super) recovered: Vec<Vec<f64>>,
    /// max over clusters of |recovered - sample mean|, per coordinate.
    pub(super) max_err_sample: Vec<f64>,
    /// max over clusters of |recovered - true mean|, per coordinate.
    pub(super) max_err_true: Vec<f64>,
    /// What the figures need and summary.json leaves out.
    #[serde(skip)]
    pub(super) detail: FitDetail,
}

/// The traces of a fit and its chosen state, for the figures.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub(super) struct FitDetail {
    /// Per sweep: ARI of the current state.
    pub(super) ari_trace: Vec<f64>,
    /// Per sweep: occupied clusters.
    pub(super) k_trace: Vec<f64>,
    /// Per sweep: clusters with more than 5% of the points.
    pub(super) big_trace: Vec<f64>,
    /// Labels and mixture of the chosen state, for the scatter.
    pub(super) labels: Vec<usize>,
    pub(super) mixture: Option<infimix::dpmm::mixture::Mixture>,
}

/// A fit as saved in the checkpoint: the record with its detail.
#[derive(Debug, Serialize, Deserialize)]
pub(super) struct SavedFit {
    pub(super) record: FitRecord,
    pub(super) detail: FitDetail,
}

impl SavedFit {
    pub(super) fn new(mut record: FitRecord) -> Self {
        let detail = std::mem::take(&mut record.detail);
        SavedFit { record, detail }
    }
    pub(super) fn into_record(self) -> FitRecord {
        FitRecord {
            detail: self.detail,
            ..self.record
        }
    }
}

pub(super) struct RepeatResult {
    pub(super) data: DataSet,
    pub(super) fits: Vec<FitRecord>,
}

pub(super) fn fit_one(
    problem: Problem,
    data: &DataSet,
    kind: PriorKind,
    params: &GibbsParams,
    sweeps: usize,
    repeat: usize,
    mut rng: ChaCha8Rng,
) -> Result<FitRecord> {
    let p = &data.points;
    let prior = kind.build(&p.data, p.d, None)?;
    let (mut ari_trace, mut k_trace, mut big_trace) = (vec![], vec![], vec![]);
    let mut err = None;
    let fit = GibbsFitParams {
        sampler: params.clone(),
        init: Init::Sequential,
        sweeps,
        estimate: Estimate::MaxJoint,
    };
    let chain = fit_gibbs_observed(prior, &p.data, None, &fit, &mut rng, |s, st| {
        let labels = s.labels();
        match ari(&data.truth, &labels) {
            Ok(a) => ari_trace.push(a),
            Err(e) => err = Some(e),
        }
        k_trace.push(st.clusters as f64);
        big_trace.push(count_big(&labels, st.clusters) as f64);
        std::ops::ControlFlow::Continue(())
    })?;
    if let Some(e) = err {
        return Err(e.into());
    }
    // The chosen state's partition, as the traces above and the thesis's
    // figures (the fit's argmax labels differ only at the clusters' borders).
    let final_ari = ari(&data.truth, &chain.state_labels)?;
    let weights = chain.mixture.weights();
    let big_clusters = weights.iter().filter(|&&w| w > BIG).count();
    let means = chain.mixture.means();
    let n_true = problem.means().len();
    // Majority label of each true cluster (ties: the smaller label).
    let k = weights.len();
    let mut counts = vec![vec![0usize; k]; n_true];
    for (&t, &l) in data.truth.iter().zip(&chain.state_labels) {
        counts[t][l] += 1;
    }
    let matched: Vec<usize> = counts
        .iter()
        .map(|c| {
            let mut best = 0;
            for (l, &v) in c.iter().enumerate() {
                if v > c[best] {
                    best = l;
                }
            }
            best
        })
        .collect();
    let recovered: Vec<Vec<f64>> = matched.iter().map(|&l| means[l].clone()).collect();
    let true_means = problem.means();
    let max_err = |refs: &[Vec<f64>]| -> Vec<f64> {
        (0..p.d)
            .map(|c| {
                recovered
                    .iter()
                    .zip(refs)
                    .map(|(r, s)| (r[c] - s[c]).abs())
                    .fold(0.0, f64::max)
            })
            .collect()
    };
    Ok(FitRecord {
        repeat,
        final_ari,
        clusters: k,
        big_clusters,
        right_k: big_clusters == n_true,
        chosen_sweep: chain.chosen_sweep,
        alpha: chain.alpha,
        max_err_sample: max_err(&data.sample_means),
        max_err_true: max_err(&true_means),
        matched,
        recovered,
        detail: FitDetail {
            ari_trace,
            k_trace,
            big_trace,
            labels: chain.state_labels,
            mixture: Some(chain.mixture),
        },
    })
}

pub(super) fn count_big(labels: &[usize], k: usize) -> usize {
    let mut c = vec![0usize; k.max(labels.iter().max().map_or(0, |m| m + 1))];
    for &l in labels {
        c[l] += 1;
    }
    let n = labels.len() as f64;
    c.iter().filter(|&&m| m as f64 > BIG * n).count()
}

/// Quantile with linear interpolation between order statistics (type 7).
pub(super) fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

pub(super) fn sorted(v: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = v.into_iter().collect();
    v.sort_by(f64::total_cmp);
    v
}

#[derive(Debug, Serialize)]
pub(super) struct Quartiles {
    pub(super) q1: Vec<f64>,
    pub(super) median: Vec<f64>,
    pub(super) q3: Vec<f64>,
}

pub(super) fn per_sweep(fits: &[&FitRecord], f: impl Fn(&FitDetail) -> &Vec<f64>) -> Quartiles {
    let sweeps = fits.first().map_or(0, |r| f(&r.detail).len());
    let mut q = Quartiles {
        q1: vec![],
        median: vec![],
        q3: vec![],
    };
    for s in 0..sweeps {
        let v = sorted(fits.iter().map(|r| f(&r.detail)[s]));
        q.q1.push(quantile(&v, 0.25));
        q.median.push(quantile(&v, 0.5));
        q.q3.push(quantile(&v, 0.75));
    }
    q
}

#[derive(Debug, Serialize)]
pub(super) struct MeanRow {
    pub(super) cluster: usize,
    pub(super) size: usize,
    pub(super) true_mean: Vec<f64>,
    pub(super) sample_mean: Vec<f64>,
    pub(super) recovered_mean: Vec<f64>,
    pub(super) component: usize,
}

#[derive(Debug, Serialize)]
pub(super) struct PriorSummary {
    pub(super) prior: &'static str,
    pub(super) prior_description: String,
    pub(super) median_ari: f64,
    pub(super) ari_q1: f64,
    pub(super) ari_q3: f64,
    pub(super) min_ari: f64,
    pub(super) mean_ari: f64,
    /// Repeats in which the number of clusters holding more than 5% of the points
    /// equals the truth.
    pub(super) right_k: usize,
    pub(super) repeats: usize,
    /// Histogram of that number: (clusters, repeats).
    pub(super) big_clusters_histogram: Vec<(usize, usize)>,
    pub(super) median_total_clusters: f64,
    pub(super) median_repeat: usize,
    pub(super) median_repeat_ari: f64,
    pub(super) median_repeat_means: Vec<MeanRow>,
    /// In the median repeat: max over clusters of |recovered - sample mean|, per coordinate.
    pub(super) median_repeat_max_err_sample: Vec<f64>,
    /// In the median repeat: max over clusters of |recovered - true mean|, per coordinate.
    pub(super) median_repeat_max_err_true: Vec<f64>,
    /// Over all repeats: median of max_c max_j |recovered - sample mean|.
    pub(super) median_over_repeats_max_err_sample: f64,
    pub(super) per_sweep_ari: Quartiles,
    pub(super) per_sweep_clusters: Quartiles,
    pub(super) per_sweep_big_clusters: Quartiles,
    pub(super) fits: Vec<FitRecord>,
}

#[derive(Debug, Serialize)]
pub(super) struct Summary {
    pub(super) experiment: &'static str,
    pub(super) version: &'static str,
    pub(super) command: String,
    pub(super) n: usize,
    pub(super) d: usize,
    pub(super) true_means: Vec<Vec<f64>>,
    pub(super) cluster_sizes: Vec<usize>,
    pub(super) repeats: usize,
    pub(super) sweeps: usize,
    pub(super) seed: u64,
    pub(super) concentration: Concentration,
    pub(super) gibbs: GibbsParams,
    pub(super) estimate: &'static str,
    pub(super) rng: &'static str,
    pub(super) priors: Vec<PriorSummary>,
}

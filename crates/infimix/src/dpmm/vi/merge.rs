//! Merge moves for variational inference ([`ViState::merge_round`]): the
//! relabelling of the components by decreasing N_k and merges of close pairs,
//! each kept only if the ELBO rises (Ueda et al. 2000; Hughes and Sudderth 2013).
//! They go through the state's methods: [`ViState::try_move`] changes the
//! responsibilities, iterates and keeps or undoes the move.

use super::state::{ViMove, ViState, ViStepStats};
use crate::error::Result;
use crate::linalg::Cholesky;

impl ViState {
    /// One round of moves that coordinate ascent cannot make (Ueda et al. 2000,
    /// SMEM; Hughes and Sudderth 2013, merge moves for memoized VI), each kept only
    /// if the ELBO after one iteration from it is higher than before by more than
    /// max(the last change of the ELBO, tol |L|, 1e-12 |L|) (what a plain iteration
    /// would roughly have gained), so the ELBO trace stays non-decreasing:
    ///
    /// 1. relabel the active components by decreasing N_k, the others after them in
    ///    index order (the stick-breaking prior favours
    ///    big components on early sticks; Kurihara, Welling and Teh 2007);
    /// 2. up to `merge_trials` merges of pairs of active components, closest pairs
    ///    first by the Bhattacharyya distance of their expected Gaussians, a
    ///    component taking part in at most one accepted merge per round: the
    ///    responsibilities of the later stick are added to the earlier one's;
    /// 3. when no merge of a pair was accepted, up to `merge_trials` merges of
    ///    three components, each the union of two of those pairs that share one
    ///    component (in the order of the pairs): one Gaussian fitted as a core
    ///    and two pieces on either side loses a little ELBO with each merge of two
    ///    (the merged component and the other piece still overlap) and gains with
    ///    the merge of all three (five well-separated 2-D Gaussians, n = 2e5: each
    ///    pairwise merge of such a core and piece lost 11-25 nats, the fit kept
    ///    11 components).
    ///
    /// Returns the accepted iterations (each also appended to the ELBO trace). Does
    /// nothing before the first [`step`](Self::step).
    pub fn merge_round(&mut self) -> Result<Vec<ViStepStats>> {
        let mut accepted = Vec::new();
        let elbo = self.elbo();
        if elbo.is_empty() {
            return Ok(accepted);
        }
        let t = self.truncation();
        let len = elbo.len();
        let last = elbo[len - 1];
        let last_change = if len >= 2 {
            (last - elbo[len - 2]).max(0.0)
        } else {
            0.0
        };
        let min_gain = last_change
            .max(self.params().tol * last.abs())
            .max(1e-12 * last.abs());
        // Active components by decreasing N_k, then the others in index order.
        let mut order = self.active_components();
        let nk = self.component_weights();
        order.sort_by(|&a, &b| nk[b].total_cmp(&nk[a]).then(a.cmp(&b)));
        let mut is_active = vec![false; t];
        for &k in &order {
            is_active[k] = true;
        }
        order.extend((0..t).filter(|&k| !is_active[k]));
        if order.iter().enumerate().any(|(r, &k)| r != k) {
            let perm = order.clone();
            let moved = self.try_move(ViMove::Reorder, min_gain, |resp, t| {
                let mut row = vec![0.0; t];
                for chunk in resp.chunks_exact_mut(t) {
                    for (r, &k) in perm.iter().enumerate() {
                        row[r] = chunk[k];
                    }
                    chunk.copy_from_slice(&row);
                }
            })?;
            accepted.extend(moved);
        }
        let mut pairs = self.merge_candidates()?;
        pairs.truncate(self.params().merge_trials);
        let mut touched = vec![false; t];
        for &(into, from) in &pairs {
            if self.n_iter() >= self.params().max_iter {
                break;
            }
            if touched[into] || touched[from] {
                continue;
            }
            let moved = self.try_move(ViMove::Merge { into, from }, min_gain, |resp, t| {
                for chunk in resp.chunks_exact_mut(t) {
                    chunk[into] += chunk[from];
                    chunk[from] = 0.0;
                }
            })?;
            if let Some(st) = moved {
                touched[into] = true;
                touched[from] = true;
                accepted.push(st);
            }
        }
        if touched.iter().any(|&v| v) {
            return Ok(accepted);
        }
        for [into, a, b] in merge_triples(&pairs, self.params().merge_trials) {
            if self.n_iter() >= self.params().max_iter {
                break;
            }
            if touched[into] || touched[a] || touched[b] {
                continue;
            }
            let kind = ViMove::MergeThree { into, from: [a, b] };
            let moved = self.try_move(kind, min_gain, |resp, t| {
                for chunk in resp.chunks_exact_mut(t) {
                    chunk[into] += chunk[a] + chunk[b];
                    chunk[a] = 0.0;
                    chunk[b] = 0.0;
                }
            })?;
            if let Some(st) = moved {
                for k in [into, a, b] {
                    touched[k] = true;
                }
                accepted.push(st);
            }
        }
        Ok(accepted)
    }

    /// Pairs (into, from) of active components with into < from, by increasing
    /// Bhattacharyya distance of N(mu_k', E\[Sigma_k\]).
    fn merge_candidates(&self) -> Result<Vec<(usize, usize)>> {
        let mut active = self.active_components();
        active.sort_unstable();
        let d = self.dim();
        let gauss: Vec<(Vec<f64>, nalgebra::DMatrix<f64>, f64)> = active
            .iter()
            .map(|&k| {
                let p = &self.centred_posteriors()[k];
                let cov = p.expected_covariance();
                let ld = Cholesky::from_matrix(&cov)?.log_det();
                Ok((p.mu_n.clone(), cov, ld))
            })
            .collect::<Result<_>>()?;
        let mut scored = Vec::new();
        let mut diff = vec![0.0; d];
        let mut work = vec![0.0; d];
        for a in 0..active.len() {
            for b in a + 1..active.len() {
                let (ma, ca, la) = &gauss[a];
                let (mb, cb, lb) = &gauss[b];
                let avg = (ca + cb) * 0.5;
                let chol = Cholesky::from_matrix(&avg)?;
                for j in 0..d {
                    diff[j] = ma[j] - mb[j];
                }
                let q = chol.inv_quad_form(&diff, &mut work);
                let db = 0.125 * q + 0.5 * (chol.log_det() - 0.5 * (la + lb));
                scored.push((db, active[a], active[b]));
            }
        }
        scored.sort_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
        Ok(scored.into_iter().map(|(_, a, b)| (a, b)).collect())
    }
}

/// Up to `limit` triples [into, a, b] (into < a < b), each the union of two of
/// the candidate `pairs` that share exactly one component, in the order of the
/// pairs (the pair found first, then its partner), without repeats.
fn merge_triples(pairs: &[(usize, usize)], limit: usize) -> Vec<[usize; 3]> {
    let mut triples: Vec<[usize; 3]> = Vec::new();
    if limit == 0 {
        return triples;
    }
    for (i, &(a, b)) in pairs.iter().enumerate() {
        for &(c, e) in &pairs[i + 1..] {
            let shared = [c, e].iter().filter(|&&k| k == a || k == b).count();
            if shared != 1 {
                continue;
            }
            let mut t = [a, b, if c == a || c == b { e } else { c }];
            t.sort_unstable();
            if !triples.contains(&t) {
                triples.push(t);
            }
            if triples.len() == limit {
                return triples;
            }
        }
    }
    triples
}

#[cfg(test)]
mod tests {
    use super::merge_triples;

    #[test]
    fn triples_are_pairs_sharing_one_component_in_the_pairs_order() {
        let pairs = [(2, 10), (3, 8), (2, 7), (4, 6), (3, 9), (7, 10)];
        assert_eq!(
            merge_triples(&pairs, 10),
            vec![[2, 7, 10], [3, 8, 9]],
            "(2, 10) with (2, 7) and with (7, 10) is one triple"
        );
        assert_eq!(merge_triples(&pairs, 1), vec![[2, 7, 10]]);
        assert!(merge_triples(&pairs, 0).is_empty());
        assert!(merge_triples(&[(0, 1), (2, 3)], 10).is_empty());
    }
}

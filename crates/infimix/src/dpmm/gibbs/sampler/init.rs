//! The starting partition ([`Init`]): one cluster, given labels, one sequential
//! pass of the restaurant, or a burn-in on a subsample first. It builds the
//! partition through the sampler's methods (`open_slot`, `add_point`, the
//! collapsed draw), as the sweeps do.

use super::{GibbsSampler, NONE};
use crate::dpmm::gibbs::params::{Init, Variant};
use crate::error::{Error, Result};
use crate::niw::BaseMeasure;
use rand::{Rng, RngExt};

impl GibbsSampler {
    /// Seats the points as `init` says (then draws theta for the uncollapsed
    /// sampler).
    pub(super) fn initialise<R: Rng + ?Sized>(&mut self, init: &Init, rng: &mut R) -> Result<()> {
        match init {
            Init::OneCluster => {
                let k = self.open_slot();
                for idx in 0..self.active_points().len() {
                    let i = self.active_points()[idx];
                    self.add_point(i, k);
                }
            }
            Init::Labels(given) => {
                if given.len() != self.n() {
                    return Err(Error::input(format!(
                        "the starting partition has {} labels for {} points; give one label per point",
                        given.len(),
                        self.n()
                    )));
                }
                let mut map = std::collections::BTreeMap::new();
                for idx in 0..self.active_points().len() {
                    let i = self.active_points()[idx];
                    let k = match map.get(&given[i]) {
                        Some(&k) => k,
                        None => {
                            let k = self.open_slot();
                            map.insert(given[i], k);
                            k
                        }
                    };
                    self.add_point(i, k);
                }
            }
            Init::Sequential => self.seat_remaining(rng),
            &Init::Subsample { points, sweeps } => {
                if points < 2 {
                    return Err(Error::param(format!(
                        "the subsample of Init::Subsample has {points} points; give at least 2"
                    )));
                }
                let na = self.active_points().len();
                if points < na {
                    self.seat_subsample(points, sweeps, rng)?;
                }
                self.seat_remaining(rng);
            }
        }
        if self.params().variant == Variant::Uncollapsed {
            self.sample_thetas(rng)?;
        }
        Ok(())
    }

    /// Seats every unseated active point in turn by the collapsed conditional
    /// given the points seated so far (one sequential pass of the restaurant).
    fn seat_remaining<R: Rng + ?Sized>(&mut self, rng: &mut R) {
        for idx in 0..self.active_points().len() {
            let i = self.active_points()[idx];
            if self.slot_of(i) == NONE {
                self.seat_collapsed(i, rng);
            }
        }
    }

    /// [`Init::Subsample`]'s burn-in: `points` active points drawn uniformly
    /// without replacement (partial Fisher-Yates), a sampler with the same prior
    /// (or hyperprior) and settings on them alone, `sweeps` sweeps, and its partition copied here.
    /// alpha stays the starting one: the subsample chain's is calibrated to its
    /// fewer points (larger for the same number of clusters) and would open
    /// needless tables when the other points are seated.
    fn seat_subsample<R: Rng + ?Sized>(
        &mut self,
        points: usize,
        sweeps: usize,
        rng: &mut R,
    ) -> Result<()> {
        let na = self.active_points().len();
        let mut order: Vec<usize> = (0..na).collect();
        for r in 0..points {
            let pick = rng.random_range(r..na);
            order.swap(r, pick);
        }
        let mut chosen: Vec<usize> = order[..points]
            .iter()
            .map(|&r| self.active_points()[r])
            .collect();
        chosen.sort_unstable();
        let mut sub_data = Vec::with_capacity(points * self.dim());
        let mut sub_weights = Vec::with_capacity(points);
        for &i in &chosen {
            sub_data.extend_from_slice(self.point(i));
            sub_weights.push(self.weights()[i]);
        }
        let base = match &self.hyper {
            Some((hp, _)) => BaseMeasure::Learned(hp.clone()),
            None => BaseMeasure::Fixed(self.centred_prior().clone()),
        };
        // The subsample and the prior are in this sampler's frame already.
        let mut sub = GibbsSampler::build(
            base,
            &sub_data,
            Some(&sub_weights),
            self.params().clone(),
            &Init::Sequential,
            rng,
            false,
        )?;
        for _ in 0..sweeps {
            sub.sweep(rng)?;
        }
        // A learned prior continues from where the burn-in left it.
        if let (Some((_, at)), Some((_, here))) = (&sub.hyper, &mut self.hyper) {
            *here = *at;
            self.prior = sub.prior.clone();
            self.set_new_table_terms();
        }
        let mut slot_of = vec![NONE; sub.slot_count()];
        for (r, &i) in chosen.iter().enumerate() {
            let l = sub.slot_of(r);
            if slot_of[l] == NONE {
                slot_of[l] = self.open_slot();
            }
            self.add_point(i, slot_of[l]);
        }
        Ok(())
    }
}

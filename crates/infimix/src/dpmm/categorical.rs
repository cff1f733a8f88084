//! Draws from a categorical distribution given by unnormalised log-probabilities,
//! the step every Gibbs update of a label ends with.
//!
//! [`sample_log_categorical`] is the plain draw: shift by the largest term,
//! exponentiate, cumulate, and find where u * total falls. [`LazyCategorical`]
//! makes *the same draw, bit for bit*, from terms of which some are known only
//! within bounds: it computes a term exactly only when its exponential could
//! change a bit of the cumulative sums the draw compares against. In a mixture
//! of well-separated clusters a point's term for a far cluster is hundreds of
//! nats below its own, so most of the logarithms and exponentials of a sweep are
//! never computed.

use rand::{Rng, RngExt};

/// exp(-x) is exactly 0 in f64 for x > 745.14: log-probabilities this far below the
/// largest contribute nothing to a draw.
const UNDERFLOW: f64 = 746.0;

/// Draws an index with probability proportional to exp(logp), max-shifted; the
/// buffer is overwritten with the unnormalised cumulative weights.
#[inline]
pub(crate) fn sample_log_categorical<R: Rng + ?Sized>(logp: &mut [f64], rng: &mut R) -> usize {
    let m = logp.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        // Only reachable through overflow; fall back to the new-table entry.
        return logp.len() - 1;
    }
    let acc = cumulate(logp, m);
    let u = rng.random::<f64>() * acc;
    choose(logp, u)
}

/// Overwrites log-probabilities with the cumulative sums of exp(logp - m) and
/// returns the total.
#[inline]
fn cumulate(logp: &mut [f64], m: f64) -> f64 {
    let mut acc = 0.0;
    for v in logp.iter_mut() {
        let t = *v - m;
        // exp(t) underflows to exactly 0 below -745.14: skip the call.
        if t > -UNDERFLOW {
            acc += t.exp();
        }
        *v = acc;
    }
    acc
}

/// The first index whose cumulative sum exceeds u (the last if none does).
#[inline]
fn choose(cum: &[f64], u: f64) -> usize {
    cum.iter().position(|&c| u < c).unwrap_or(cum.len() - 1)
}

/// One term of a [`LazyCategorical`] draw.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Term {
    /// The log-probability itself.
    Exact(f64),
    /// A log-probability of at most `hi`, computed on demand from `arg` (the
    /// caller's own datum, e.g. a quadratic form) by the draw's `exact` function.
    Bounded { hi: f64, arg: f64 },
}

/// A term that [`LazyCategorical`] leaves uncomputed is at least this many nats,
/// plus ln n for n terms, plus one nat of slack for rounding, below the largest:
/// each such exponential is below e^-41 / n, and all of them together below e^-41.
const NEGLIGIBLE: f64 = 40.0;

/// Half an ulp of any number of at least 1/8 is at least 2^-56 (1.4e-17), more
/// than e^-41 (1.6e-18): once the running sum is this large, adding a negligible
/// term changes none of its bits.
const ABSORBING_SUM: f64 = 0.125;

/// The draw of [`sample_log_categorical`] from terms that are computed only when
/// they can matter. Keeps its buffers between draws (no allocation in a sweep).
///
/// With m the largest term and m_lo <= m the largest exact one, a term whose
/// upper bound is below m_lo - 41 - ln n has exp(t - m) < e^-41 / n. Such a term
/// changes nothing in the plain draw:
/// - after the running sum has reached 1/8, adding it leaves the sum's bits as
///   they are (it is below half an ulp);
/// - before any term has contributed (a prefix of the list), all of them together
///   are below e^-41, less than half an ulp of the first term that follows if that
///   term is at least 1/8; if the first term is smaller, the prefix is computed;
/// - in the cumulative sums the draw compares against, such a prefix differs only
///   below e^-41, while u = r * total >= 2^-53 (the total is at least 1, the
///   largest term's exp(0)) unless r = 0; for r = 0 every term is computed.
///
/// Between a contributing term and a sum of 1/8 a term is computed. So the
/// returned index is the plain draw's for every r, and the draw uses one random
/// number as the plain one does.
#[derive(Debug, Clone)]
pub(crate) struct LazyCategorical {
    terms: Vec<Term>,
    cum: Vec<f64>,
    /// The largest exact term and the largest upper bound pushed so far.
    exact_max: f64,
    hi_max: f64,
    /// Whether the current draw skipped a prefix of terms while the sum was 0.
    skipped_prefix: bool,
    /// Terms computed by `exact` over all draws (for tests of the pruning).
    evaluated: u64,
}

impl Default for LazyCategorical {
    fn default() -> Self {
        Self {
            terms: Vec::new(),
            cum: Vec::new(),
            exact_max: f64::NEG_INFINITY,
            hi_max: f64::NEG_INFINITY,
            skipped_prefix: false,
            evaluated: 0,
        }
    }
}

impl LazyCategorical {
    /// Starts a new draw.
    #[inline]
    pub(crate) fn clear(&mut self) {
        self.terms.clear();
        self.exact_max = f64::NEG_INFINITY;
        self.hi_max = f64::NEG_INFINITY;
    }

    /// Adds a term to the current draw.
    #[inline]
    pub(crate) fn push(&mut self, term: Term) {
        // f64::max ignores NaN, as the plain draw's maximum does; a NaN bound
        // makes every bounded term a candidate.
        match term {
            Term::Exact(v) => self.exact_max = self.exact_max.max(v),
            Term::Bounded { hi, .. } => {
                self.hi_max = if hi.is_nan() {
                    f64::INFINITY
                } else {
                    self.hi_max.max(hi)
                }
            }
        }
        self.terms.push(term);
    }

    /// The number of terms computed by `exact` so far.
    #[cfg(test)]
    pub(crate) fn evaluated(&self) -> u64 {
        self.evaluated
    }

    /// Below this, with m_lo a lower bound of the largest of n terms, a term is
    /// negligible: callers that know m_lo early can push a term whose upper bound
    /// is below it as [`Term::Bounded`] and compute the others at once.
    #[inline]
    pub(crate) fn cut(m_lo: f64, n: usize) -> f64 {
        // ln n <= (number of binary digits of n) ln 2.
        let ln_n = (usize::BITS - n.leading_zeros()) as f64 * std::f64::consts::LN_2;
        m_lo - (NEGLIGIBLE + ln_n + 1.0)
    }

    /// Computes term j, if it is bounded.
    #[inline]
    fn materialise(&mut self, j: usize, exact: &mut impl FnMut(usize, f64) -> f64) -> f64 {
        match self.terms[j] {
            Term::Exact(v) => v,
            Term::Bounded { arg, .. } => {
                let v = exact(j, arg);
                self.terms[j] = Term::Exact(v);
                self.evaluated += 1;
                v
            }
        }
    }

    /// Draws an index of the terms pushed since [`clear`](Self::clear), with
    /// probability proportional to exp(term); `exact(j, arg)` gives the value of
    /// bounded term j. The same index as [`sample_log_categorical`] on the exact
    /// values with the same generator (see the type's docs).
    #[inline]
    pub(crate) fn draw<R: Rng + ?Sized>(
        &mut self,
        mut exact: impl FnMut(usize, f64) -> f64,
        rng: &mut R,
    ) -> usize {
        let Some((m, acc)) = self.cumulate(&mut exact) else {
            // Only reachable through overflow; fall back to the last entry.
            return self.terms.len() - 1;
        };
        let u = rng.random::<f64>() * acc;
        self.choose(u, m, &mut exact)
    }

    /// Computes the candidates and the cumulative sums; returns the largest term m
    /// and the total, or `None` when m is not finite.
    fn cumulate(&mut self, exact: &mut impl FnMut(usize, f64) -> f64) -> Option<(f64, f64)> {
        let n = self.terms.len();
        // m_lo <= m: the largest exact value. Candidates: every bounded term that
        // may be within the cut of the largest. Then the largest term is exact:
        // the bounded terms left are below the cut.
        let m_lo = self.exact_max;
        let cut = Self::cut(m_lo, n);
        let mut m = m_lo;
        if !(self.hi_max < cut) {
            for j in 0..n {
                if let Term::Bounded { hi, .. } = self.terms[j]
                    && !(hi < cut)
                {
                    m = m.max(self.materialise(j, exact));
                }
            }
        }
        if !m.is_finite() {
            return None;
        }
        self.cum.clear();
        self.cum.resize(n, 0.0);
        self.skipped_prefix = false;
        let mut acc = 0.0;
        for j in 0..n {
            let v = match self.terms[j] {
                Term::Exact(v) => v,
                Term::Bounded { .. } if acc >= ABSORBING_SUM => {
                    self.cum[j] = acc;
                    continue;
                }
                Term::Bounded { .. } if acc == 0.0 => {
                    self.skipped_prefix = true;
                    continue;
                }
                Term::Bounded { .. } => self.materialise(j, exact),
            };
            let t = v - m;
            if t > -UNDERFLOW {
                let e = t.exp();
                if self.skipped_prefix && acc == 0.0 && e > 0.0 && e < ABSORBING_SUM {
                    // The skipped prefix could change this sum's bits: compute it.
                    for p in 0..j {
                        let t = self.materialise(p, exact) - m;
                        if t > -UNDERFLOW {
                            acc += t.exp();
                        }
                        self.cum[p] = acc;
                    }
                    self.skipped_prefix = false;
                }
                acc += e;
            }
            self.cum[j] = acc;
        }
        Some((m, acc))
    }

    /// The index the plain draw picks for u = r * total.
    fn choose(&mut self, u: f64, m: f64, exact: &mut impl FnMut(usize, f64) -> f64) -> usize {
        if u == 0.0 && self.skipped_prefix {
            // r = 0 picks the first term of positive weight, which may be in the
            // skipped prefix: compute the prefix.
            let mut acc = 0.0;
            for j in 0..self.terms.len() {
                let t = self.materialise(j, exact) - m;
                if t > -UNDERFLOW {
                    acc += t.exp();
                }
                self.cum[j] = acc;
            }
        }
        choose(&self.cum, u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

    /// An upper bound that holds: the value plus up to `width`.
    fn bounded(v: f64, width: f64, rng: &mut ChaCha8Rng) -> Term {
        Term::Bounded {
            hi: v + width * rng.random::<f64>(),
            arg: v,
        }
    }

    /// Random term lists built to reach every branch: terms near the largest,
    /// terms just either side of the cut, long negligible prefixes before small
    /// contributions, -inf and underflowing terms, and ties.
    fn case(rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<Term>) {
        let n = 1 + rng.random_range(0..12usize);
        let scale = [1.0, 10.0, 45.0, 100.0, 800.0][rng.random_range(0..5usize)];
        let mut values = Vec::with_capacity(n);
        let mut terms = Vec::with_capacity(n);
        for _ in 0..n {
            let v = match rng.random_range(0..10u32) {
                0 => f64::NEG_INFINITY,
                1 => 0.0,
                2 => -(NEGLIGIBLE + 1.0 + rng.random::<f64>() * 4.0),
                _ => -scale * rng.random::<f64>(),
            } + 3.0;
            let t = match rng.random_range(0..3u32) {
                0 => Term::Exact(v),
                1 => bounded(v, 1e-6, rng),
                _ => bounded(v, 30.0 * rng.random::<f64>(), rng),
            };
            values.push(v);
            terms.push(t);
        }
        (values, terms)
    }

    #[test]
    fn the_lazy_draw_is_the_plain_draw_bit_for_bit() {
        let mut gen_rng = ChaCha8Rng::seed_from_u64(11);
        let mut lazy = LazyCategorical::default();
        let mut skipped = 0u64;
        let mut total = 0u64;
        for case_seed in 0..20_000u64 {
            let (values, terms) = case(&mut gen_rng);
            let mut plain = values.clone();
            let mut r1 = ChaCha8Rng::seed_from_u64(case_seed);
            let want = sample_log_categorical(&mut plain, &mut r1);
            let mut r2 = ChaCha8Rng::seed_from_u64(case_seed);
            lazy.clear();
            for &t in &terms {
                lazy.push(t);
            }
            let before = lazy.evaluated();
            let got = lazy.draw(|_, arg| arg, &mut r2);
            assert_eq!(got, want, "case {case_seed}: {values:?} {terms:?}");
            // The cumulative sums have the same bits, but for a skipped prefix
            // (0 here, below e^-41 in the plain draw).
            if values
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max)
                .is_finite()
            {
                for (j, (&c, &p)) in lazy.cum.iter().zip(&plain).enumerate() {
                    assert!(
                        c.to_bits() == p.to_bits() || (c == 0.0 && p < 1.6e-18),
                        "case {case_seed}, term {j}: {c:e} against {p:e}"
                    );
                }
            }
            // The same number of random draws.
            assert_eq!(r1.random::<u64>(), r2.random::<u64>());
            let bounded = terms
                .iter()
                .filter(|t| matches!(t, Term::Bounded { .. }))
                .count() as u64;
            total += bounded;
            skipped += bounded - (lazy.evaluated() - before);
        }
        // The pruning is not idle: a good share of the bounded terms (15% with
        // this generator) is never computed.
        assert!(skipped * 10 > total, "skipped {skipped} of {total}");
    }

    #[test]
    fn far_terms_are_not_computed() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut lazy = LazyCategorical::default();
        lazy.clear();
        // Far terms before and after the largest, all within tight bounds.
        for v in [-200.0, -90.0, 0.0, -70.0, -500.0] {
            lazy.push(Term::Bounded {
                hi: v + 0.01,
                arg: v,
            });
        }
        // The exact term that makes the largest one a candidate.
        lazy.push(Term::Exact(-20.0));
        assert_eq!(lazy.draw(|_, arg| arg, &mut rng), 2);
        assert_eq!(lazy.evaluated(), 1);
    }

    #[test]
    fn a_small_first_contribution_computes_the_skipped_prefix() {
        // The prefix is negligible against the largest term but not against the
        // first term that contributes (e^-10): it is computed, so that the sums
        // are the plain draw's.
        let values = [-45.0, -10.0, 0.0];
        let mut lazy = LazyCategorical::default();
        for r in 0..200u64 {
            lazy.clear();
            lazy.push(Term::Bounded {
                hi: -45.0,
                arg: -45.0,
            });
            lazy.push(Term::Exact(-10.0));
            lazy.push(Term::Exact(0.0));
            let mut r1 = ChaCha8Rng::seed_from_u64(r);
            let mut r2 = ChaCha8Rng::seed_from_u64(r);
            let mut plain = values.to_vec();
            let want = sample_log_categorical(&mut plain, &mut r1);
            assert_eq!(lazy.draw(|_, arg| arg, &mut r2), want);
            assert_eq!(lazy.cum, plain);
        }
        assert_eq!(lazy.evaluated(), 200);
    }

    #[test]
    fn a_zero_uniform_picks_the_first_term_of_positive_weight() {
        // u = 0 is the one draw where a skipped prefix decides: the plain draw
        // picks the prefix's first term, and so must the lazy one.
        let values = [-60.0, 0.0, -1.0];
        let mut plain = values.to_vec();
        cumulate(&mut plain, 0.0);
        assert_eq!(choose(&plain, 0.0), 0);
        let mut lazy = LazyCategorical::default();
        lazy.push(Term::Bounded {
            hi: -60.0,
            arg: -60.0,
        });
        lazy.push(Term::Exact(0.0));
        lazy.push(Term::Exact(-20.0));
        let mut exact = |_: usize, arg: f64| arg;
        let (m, _) = lazy.cumulate(&mut exact).unwrap();
        assert_eq!(lazy.evaluated(), 0);
        assert_eq!(lazy.choose(0.5, m, &mut exact), 1);
        assert_eq!(lazy.choose(0.0, m, &mut exact), 0);
        assert_eq!(lazy.evaluated(), 1);
    }
}

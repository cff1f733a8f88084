//! Probability distributions the samplers need: multivariate normal and
//! Student-t, Wishart and inverse-Wishart (Bartlett decomposition, real degrees
//! of freedom).

pub mod mvnormal;
pub mod mvt;
pub mod wishart;

use crate::error::Result;
use mvnormal::{check_len, check_point, with_work};
use rand::Rng;

/// The unchecked draw the checked ones of [`Multivariate`] are built on; in a
/// private module, so that no caller can pass it a buffer of the wrong length.
mod sealed {
    use rand::Rng;

    pub trait Fill {
        /// One draw into `out`, whose length the caller has checked to be `d`.
        fn fill_sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]);
    }
}

/// What the multivariate laws of points ([`mvnormal::MvNormal`],
/// [`mvt::MvStudentT`]) share: the log density as a hot-loop kernel, its
/// checked form, and draws without allocation (a draw as a new vector is
/// their [`rand_distr::Distribution`] implementation).
pub trait Multivariate: sealed::Fill {
    /// The dimension `d`.
    fn dim(&self) -> usize;

    /// ln p(x) with caller-provided scratch `work` of length at least `d`;
    /// never allocates. Returns NaN if `x.len() != d` or `work.len() < d`.
    fn log_pdf_with(&self, x: &[f64], work: &mut [f64]) -> f64;

    /// ln p(x), with no heap allocation for `d <= 16` (a stack buffer; larger
    /// `d` allocates `d` floats: use [`Multivariate::log_pdf_with`] in hot
    /// loops).
    ///
    /// A hot-loop kernel that does not validate: if `x.len() != d` it returns
    /// NaN; use [`Multivariate::try_log_pdf`] to get an error instead.
    fn log_pdf(&self, x: &[f64]) -> f64 {
        with_work(self.dim(), |work| self.log_pdf_with(x, work))
    }

    /// [`Multivariate::log_pdf`] that checks `x`: a wrong length or a
    /// non-finite entry is [`crate::Error::InvalidInput`].
    fn try_log_pdf(&self, x: &[f64]) -> Result<f64> {
        check_point(x, self.dim())?;
        Ok(self.log_pdf(x))
    }

    /// One draw written into `out` (length `d`), with no allocation.
    ///
    /// Errors: `out.len() != d` is [`crate::Error::InvalidInput`] (and nothing
    /// is drawn).
    fn sample_into<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) -> Result<()> {
        check_len("output buffer", out, self.dim())?;
        self.fill_sample(rng, out);
        Ok(())
    }
}

/// One draw of `law` as a new vector: what [`rand_distr::Distribution::sample`]
/// returns for each law.
fn draw<T: Multivariate, R: Rng + ?Sized>(law: &T, rng: &mut R) -> Vec<f64> {
    let mut out = vec![0.0; law.dim()];
    law.fill_sample(rng, &mut out);
    out
}

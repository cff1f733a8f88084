//! Dynamic movement primitives (DMPs): the trajectory representation of the
//! robot-skill problems (Ijspeert, Nakanishi, Hoffmann, Pastor and Schaal
//! 2013, "Dynamical movement primitives: learning attractor models for motor
//! behaviors", Neural Computation 25(2), eqs. 2.1-2.3).
//!
//! # The system
//!
//! Per dimension j, a critically damped spring towards the goal `g_j`, driven by a
//! learned forcing term `f_j`, and a canonical (phase) system `x` shared by all
//! dimensions:
//!
//! ```text
//! tau z_j' = alpha_z (beta_z (g_j - y_j) - z_j) + f_j(x),   tau y_j' = z_j,
//! tau x'   = -alpha_x x,                                      x(0) = 1,
//! f_j(x)   = alpha_z beta_z * sum_i psi_i(x) (x / c_i) theta_ji / sum_i psi_i(x),
//! psi_i(x) = exp(-(x - c_i)^2 / (2 sigma_i^2)).
//! ```
//!
//! The `n` basis centres `c_i = exp(-alpha_x t_i / tau)` sit at equally spaced
//! times `t_i = i tau / (n - 1)`, and each width `sigma_i` is half the distance to
//! the nearest neighbouring centre, so every basis function covers about the same
//! stretch of time.
//!
//! **Parametrisation.** This is Ijspeert's forcing term `sum psi_i w_i x / sum psi_i`
//! with the weights written as `w_ji = alpha_z beta_z theta_ji / c_i`. The factor
//! makes the parameters well scaled: around time `t_i` the forcing is about
//! `alpha_z beta_z theta_ji`, which moves the spring's rest point from `g_j` to
//! `g_j + theta_ji`, so `theta_ji` is an offset of the attractor in units of
//! length, whatever the phase. The forcing vanishes with `x`, but it is still
//! `x(tau) = exp(-alpha_x)` of its size at the end of the movement, so the last
//! parameters decide how close to the goal the movement ends.
//!
//! **Integration.** `steps` semi-implicit Euler steps of length `dt = tau / steps`
//! from rest at the start (`y' = 0`); the phase is the exact solution
//! `x_k = exp(-alpha_x k dt / tau)`. The trajectory is affine in theta.
//!
//! Defaults (Ijspeert et al. 2013): `alpha_z = 25`, `beta_z = alpha_z / 4`
//! (critical damping), `alpha_x = 3` (our choice: the forcing keeps 5% of its
//! weight at the end), `tau = 1`, 100 steps.

use crate::error::{Error, Result, check_positive};

/// The constants of a [`Dmp`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DmpParams {
    /// Basis functions per dimension, at least 2.
    pub n_basis: usize,
    /// Euler steps over the movement, at least 1. Default 100.
    pub steps: usize,
    /// Duration `tau` of the movement. Default 1.
    pub duration: f64,
    /// Spring constant `alpha_z`. Default 25.
    pub alpha_z: f64,
    /// Damping `beta_z`. Default `alpha_z / 4` (critical damping).
    pub beta_z: f64,
    /// Decay `alpha_x` of the phase. Default 3.
    pub alpha_x: f64,
}

impl DmpParams {
    /// The defaults with `n_basis` basis functions per dimension.
    pub fn with_basis(n_basis: usize) -> Self {
        DmpParams {
            n_basis,
            steps: 100,
            duration: 1.0,
            alpha_z: 25.0,
            beta_z: 25.0 / 4.0,
            alpha_x: 3.0,
        }
    }
}

/// A dynamic movement primitive in any number of dimensions; see the module
/// documentation. The parameter vector holds `n_basis` values per dimension,
/// dimension by dimension: `theta = (theta_1., theta_2., ...)`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Dmp {
    params: DmpParams,
    dt: f64,
    centres: Vec<f64>,
    /// `features[k * n + i] = psi_i(x_k) (x_k / c_i) / sum_l psi_l(x_k)` at step k.
    features: Vec<f64>,
}

/// One state of a rollout: position, velocity and acceleration per dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct DmpState<'a> {
    /// The step, 0 to `steps`.
    pub step: usize,
    /// The position `y`.
    pub position: &'a [f64],
    /// The velocity `y'`.
    pub velocity: &'a [f64],
    /// The acceleration `y''` at this state.
    pub acceleration: &'a [f64],
}

impl Dmp {
    /// A checked DMP.
    pub fn new(params: DmpParams) -> Result<Self> {
        if params.n_basis < 2 {
            return Err(Error::param(format!(
                "a DMP needs at least 2 basis functions per dimension, got {}",
                params.n_basis
            )));
        }
        if params.steps == 0 {
            return Err(Error::param("a DMP needs at least one integration step"));
        }
        for (name, v) in [
            ("duration", params.duration),
            ("alpha_z", params.alpha_z),
            ("beta_z", params.beta_z),
            ("alpha_x", params.alpha_x),
        ] {
            check_positive(format_args!("DMP {name}"), v)?;
        }
        let n = params.n_basis;
        let tau = params.duration;
        let dt = tau / params.steps as f64;
        let centres: Vec<f64> = (0..n)
            .map(|i| (-params.alpha_x * i as f64 / (n - 1) as f64).exp())
            .collect();
        let sigmas: Vec<f64> = (0..n)
            .map(|i| {
                let left = if i > 0 {
                    centres[i - 1] - centres[i]
                } else {
                    f64::INFINITY
                };
                let right = if i + 1 < n {
                    centres[i] - centres[i + 1]
                } else {
                    f64::INFINITY
                };
                0.5 * left.min(right)
            })
            .collect();
        let mut features = vec![0.0; (params.steps + 1) * n];
        for k in 0..=params.steps {
            let x = (-params.alpha_x * k as f64 * dt / tau).exp();
            let psi: Vec<f64> = (0..n)
                .map(|i| (-0.5 * ((x - centres[i]) / sigmas[i]).powi(2)).exp())
                .collect();
            // x lies between two neighbouring centres, at most half their distance
            // (one sigma) from the nearer, so the sum is at least exp(-1/2).
            let sum: f64 = psi.iter().sum::<f64>().max(f64::MIN_POSITIVE);
            for i in 0..n {
                features[k * n + i] = psi[i] * (x / centres[i]) / sum;
            }
        }
        Ok(Dmp {
            params,
            dt,
            centres,
            features,
        })
    }

    /// The constants.
    pub fn params(&self) -> &DmpParams {
        &self.params
    }

    /// Basis functions per dimension.
    pub fn n_basis(&self) -> usize {
        self.params.n_basis
    }

    /// Integration steps.
    pub fn steps(&self) -> usize {
        self.params.steps
    }

    /// The step length `tau / steps`.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The basis centres `c_i` in phase.
    pub fn centres(&self) -> &[f64] {
        &self.centres
    }

    /// The times `t_i` at which the basis functions peak.
    pub fn basis_times(&self) -> Vec<f64> {
        let n = self.params.n_basis;
        (0..n)
            .map(|i| self.params.duration * i as f64 / (n - 1) as f64)
            .collect()
    }

    /// Integrates the DMP from rest at `start` towards `goal` with parameters
    /// `theta` (`n_basis` per dimension) and calls `visit` with each of the
    /// `steps + 1` states, in order. `start`, `goal` and `theta` must have
    /// matching lengths (`theta.len() == start.len() * n_basis`); otherwise
    /// nothing is visited and an error is returned.
    pub fn rollout_with(
        &self,
        start: &[f64],
        goal: &[f64],
        theta: &[f64],
        mut visit: impl FnMut(&DmpState),
    ) -> Result<()> {
        let dims = start.len();
        let n = self.params.n_basis;
        if goal.len() != dims || theta.len() != dims * n || dims == 0 {
            return Err(Error::input(format!(
                "a DMP rollout needs start and goal of the same dimension D > 0 and D * {n} \
                 parameters; got start {}, goal {}, parameters {}",
                start.len(),
                goal.len(),
                theta.len()
            )));
        }
        let p = &self.params;
        let (az, bz, tau) = (p.alpha_z, p.beta_z, p.duration);
        let k_f = az * bz;
        let mut y = start.to_vec();
        let mut v = vec![0.0; dims];
        let mut a = vec![0.0; dims];
        for k in 0..=p.steps {
            let feat = &self.features[k * n..(k + 1) * n];
            for j in 0..dims {
                let th = &theta[j * n..(j + 1) * n];
                let f: f64 = feat.iter().zip(th).map(|(u, w)| u * w).sum::<f64>() * k_f;
                a[j] = (az * (bz * (goal[j] - y[j]) - tau * v[j]) + f) / (tau * tau);
            }
            visit(&DmpState {
                step: k,
                position: &y,
                velocity: &v,
                acceleration: &a,
            });
            if k < p.steps {
                for j in 0..dims {
                    v[j] += a[j] * self.dt;
                    y[j] += v[j] * self.dt;
                }
            }
        }
        Ok(())
    }

    /// The positions of a rollout (see [`Dmp::rollout_with`]), one per state,
    /// each of the dimension of `start`.
    pub fn positions(&self, start: &[f64], goal: &[f64], theta: &[f64]) -> Result<Vec<Vec<f64>>> {
        let mut out = Vec::with_capacity(self.params.steps + 1);
        self.rollout_with(start, goal, theta, |s| out.push(s.position.to_vec()))?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_forcing_converges_to_the_goal_from_rest() {
        let dmp = Dmp::new(DmpParams::with_basis(5)).unwrap();
        let theta = vec![0.0; 10];
        let pos = dmp.positions(&[0.0, 0.0], &[1.0, 0.0], &theta).unwrap();
        assert_eq!(pos.len(), 101);
        assert_eq!(pos[0], vec![0.0, 0.0]);
        let end = pos.last().unwrap();
        assert!((end[0] - 1.0).abs() < 1e-3, "{end:?}");
        assert_eq!(end[1], 0.0);
        // Critically damped: no overshoot.
        assert!(pos.iter().all(|p| p[0] <= 1.0 + 1e-12));
    }

    #[test]
    fn a_constant_offset_moves_the_attractor() {
        // theta_i = delta for all i keeps the rest point near g + delta while the
        // forcing lasts: the path bends towards it.
        let dmp = Dmp::new(DmpParams::with_basis(6)).unwrap();
        let mut theta = vec![0.0; 12];
        for t in &mut theta[6..] {
            *t = 0.3;
        }
        let pos = dmp.positions(&[0.0, 0.0], &[1.0, 0.0], &theta).unwrap();
        let mid = &pos[50];
        assert!(mid[1] > 0.2 && mid[1] < 0.31, "{mid:?}");
        // Affine in theta and odd in the y parameters: mirror symmetry.
        for t in &mut theta[6..] {
            *t = -0.3;
        }
        let neg = dmp.positions(&[0.0, 0.0], &[1.0, 0.0], &theta).unwrap();
        for (p, q) in pos.iter().zip(&neg) {
            assert_eq!(p[0], q[0]);
            assert_eq!(p[1], -q[1]);
        }
    }

    #[test]
    fn bad_shapes_and_constants_are_errors() {
        assert!(Dmp::new(DmpParams::with_basis(1)).is_err());
        let mut p = DmpParams::with_basis(3);
        p.alpha_z = f64::NAN;
        assert!(Dmp::new(p).is_err());
        let dmp = Dmp::new(DmpParams::with_basis(3)).unwrap();
        let e = dmp
            .positions(&[0.0, 0.0], &[1.0, 0.0], &[0.0; 5])
            .unwrap_err()
            .to_string();
        assert!(e.contains("parameters"), "{e}");
    }
}

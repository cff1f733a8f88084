//! `via-obstacle`: a point mass moves from a start to a goal in the plane, past
//! circular obstacles, along a dynamic movement primitive (DMP).
//!
//! The movement is a DMP with `n` basis functions per plane dimension
//! ([`super::movement_primitive`]; weights `theta = (theta_x1..theta_xn,
//! theta_y1..theta_yn)`, each an offset of the spring's attractor in units of
//! length), so the problem has `2 n` parameters: 10 for `via-obstacle` (one
//! obstacle, 5 basis functions per dimension) and 20 for `via-obstacle:2` (two
//! obstacles, 10 per dimension).
//!
//! **Parameters: offsets from a demonstration.** As in robot skill learning,
//! where policy search starts from a demonstrated movement and adapts it, the
//! built-in tasks' parameters are offsets `x` from a demonstration: the weights
//! are `theta = theta_demo + x`, with `theta_demo` the best movement when the
//! obstacles are ignored (a smooth straight movement from the start to the
//! goal, which drives through the obstacles; [`ViaObstacle::demonstration`]),
//! and `x` in `[-0.5, 0.5]^(2n)`. The box is large enough for every good
//! movement (their offsets stay within 0.3) and small enough that uniform
//! samples in it are movements near the task rather than arbitrary scribbles.
//! [`Parametrisation::Absolute`] uses the weights themselves instead.
//!
//! # Reward
//!
//! With the rollout `y_0 .. y_K` (K = 100 steps of `dt = 0.01` over one second),
//! velocities `v_k` and accelerations `a_k`,
//!
//! ```text
//! R(theta) = - [ w_goal |y_K - g|^2 + w_vel |v_K|^2        (reach the goal, at rest)
//!              + w_acc sum_k |a_k|^2 dt                     (smoothness)
//!              + w_obs sum_k sum_o max(0, r_o - |y_k - c_o|)^2 dt ]   (collisions)
//! ```
//!
//! with `w_goal = 100`, `w_vel = 1`, `w_acc = 1e-3`, `w_obs = 1e4`: a miss of the
//! goal by 0.1 costs 1; the smoothness term of the best movements is 0.015 to
//! 0.04; driving straight through the obstacles costs 4 to 14, so every good
//! movement goes around them. The reward is continuously differentiable.
//!
//! # Solution classes
//!
//! A movement passes each obstacle on the left or on the right (as seen by the
//! mover travelling from the start to the goal). [`ViaObstacle::classify`]
//! decides it for *any* parameter vector by the winding angle of the trajectory
//! around the obstacle's centre: the sum over steps of the signed angle between
//! `y_k - c` and `y_{k+1} - c`. Passing on the left (the obstacle on the mover's
//! right) turns clockwise, a negative winding angle; passing on the right, a
//! positive one. It needs no threshold and is defined for movements that hit
//! the obstacle, miss the goal or loop. With K obstacles there are `2^K` classes,
//! indexed by the bits `side_o` (bit o set: right of obstacle o).
//!
//! One obstacle on the line from start to goal: the two classes are mirror
//! images (`theta_y -> -theta_y`) and have the same best reward. Two obstacles on
//! that line: "left-left" and "right-right" (one arc over both) are mirror
//! images, and so are "left-right" and "right-left" (a slalom); the slalom costs
//! more (best rewards -0.0155 for the arcs, -0.0390 for the slaloms), so the four
//! classes have two different best rewards. (With one obstacle, both classes
//! have the best reward -0.0371.)
//!
//! [`ViaObstacle::class_optima`] computes the best movement of every class
//! (BFGS from a movement that passes each obstacle on the wanted side, see
//! [`maximise_locally`]); they are the problem's known optima.

use super::movement_primitive::{Dmp, DmpParams};
use super::{Bounds, Problem};
use crate::error::{Error, Result};
use std::sync::OnceLock;

/// A disc the mover must not enter.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Obstacle {
    /// The centre.
    pub centre: [f64; 2],
    /// The radius.
    pub radius: f64,
}

/// The weights of the reward's terms (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RewardWeights {
    /// Squared distance of the end point to the goal.
    pub goal: f64,
    /// Squared speed at the end.
    pub end_velocity: f64,
    /// Integrated squared acceleration.
    pub acceleration: f64,
    /// Integrated squared penetration depth into the obstacles.
    pub obstacle: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights {
            goal: 100.0,
            end_velocity: 1.0,
            acceleration: 1e-3,
            obstacle: 1e4,
        }
    }
}

/// The reward's terms at one parameter vector, each as a cost (>= 0, weights
/// applied); the reward is minus their sum.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RewardTerms {
    /// `w_goal |y_K - g|^2 + w_vel |v_K|^2`.
    pub goal: f64,
    /// `w_acc sum_k |a_k|^2 dt`.
    pub smoothness: f64,
    /// `w_obs sum_k sum_o max(0, r_o - |y_k - c_o|)^2 dt`.
    pub collision: f64,
}

impl RewardTerms {
    /// The reward, `-(goal + smoothness + collision)`.
    pub fn reward(&self) -> f64 {
        -(self.goal + self.smoothness + self.collision)
    }
}

/// The side on which a movement passes an obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Side {
    /// On the mover's left (the obstacle on its right; clockwise around it).
    Left,
    /// On the mover's right (counter-clockwise around it).
    Right,
}

/// The best movement of one solution class.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClassOptimum {
    /// The class index (bit o set: right of obstacle o).
    pub class: usize,
    /// The parameters.
    pub x: Vec<f64>,
    /// The reward.
    pub reward: f64,
}

/// How the parameters map to the DMP's weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Parametrisation {
    /// The parameters are the DMP weights themselves.
    Absolute,
    /// The parameters are offsets from a demonstration: the DMP weights are
    /// `theta_demo + x`, with `theta_demo` the best movement when there are no
    /// obstacles (see the module documentation).
    FromDemonstration,
}

/// Everything that defines a [`ViaObstacle`] task.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ViaObstacleSpec {
    /// The problem's name.
    pub name: String,
    /// The start, where the mover is at rest.
    pub start: [f64; 2],
    /// The goal.
    pub goal: [f64; 2],
    /// The obstacles.
    pub obstacles: Vec<Obstacle>,
    /// DMP basis functions per plane dimension (the problem has twice as many
    /// parameters).
    pub n_basis: usize,
    /// The reward's weights.
    pub weights: RewardWeights,
    /// Every parameter lies in `[-half_width, half_width]`.
    pub half_width: f64,
    /// Absolute DMP weights or offsets from the demonstration.
    pub parametrisation: Parametrisation,
}

/// The point-mass task; see the module documentation.
#[derive(Debug)]
pub struct ViaObstacle {
    name: String,
    start: [f64; 2],
    goal: [f64; 2],
    obstacles: Vec<Obstacle>,
    weights: RewardWeights,
    dmp: Dmp,
    bounds: Bounds,
    /// The DMP weights at x = 0.
    nominal: Vec<f64>,
    optima: OnceLock<Vec<ClassOptimum>>,
}

/// Half-width of the built-in tasks' parameter box: every offset from the
/// demonstration lies in `[-0.5, 0.5]`.
pub const VIA_OBSTACLE_HALF_WIDTH: f64 = 0.5;

impl ViaObstacle {
    /// A checked task.
    pub fn new(spec: ViaObstacleSpec) -> Result<Self> {
        let ViaObstacleSpec {
            name,
            start,
            goal,
            obstacles,
            n_basis,
            weights,
            half_width,
            parametrisation,
        } = spec;
        let finite = start.iter().chain(&goal).all(|v| v.is_finite());
        if !finite || start == goal {
            return Err(Error::input(
                "via-obstacle: start and goal must be finite and distinct points",
            ));
        }
        for (i, o) in obstacles.iter().enumerate() {
            if !(o.centre.iter().all(|v| v.is_finite()) && o.radius > 0.0 && o.radius.is_finite()) {
                return Err(Error::input(format!(
                    "via-obstacle: obstacle {i} needs a finite centre and a radius > 0"
                )));
            }
        }
        for (name, w) in [
            ("goal", weights.goal),
            ("end_velocity", weights.end_velocity),
            ("acceleration", weights.acceleration),
            ("obstacle", weights.obstacle),
        ] {
            if !(w >= 0.0 && w.is_finite()) {
                return Err(Error::param(format!(
                    "via-obstacle: reward weight {name} = {w} must be finite and >= 0"
                )));
            }
        }
        let dmp = Dmp::new(DmpParams::with_basis(n_basis))?;
        let bounds = Bounds::cube(2 * n_basis, -half_width, half_width)?;
        let mut task = ViaObstacle {
            name,
            start,
            goal,
            obstacles,
            weights,
            dmp,
            bounds,
            nominal: vec![0.0; 2 * n_basis],
            optima: OnceLock::new(),
        };
        if parametrisation == Parametrisation::FromDemonstration {
            task.nominal = task.demonstration();
        }
        Ok(task)
    }

    /// The built-in geometry: from (0, 0) to (1, 0), offsets from the
    /// demonstration in `[-0.5, 0.5]`, default reward weights.
    fn builtin(name: &str, obstacles: Vec<Obstacle>, n_basis: usize) -> Self {
        Self::new(ViaObstacleSpec {
            name: name.to_string(),
            start: [0.0, 0.0],
            goal: [1.0, 0.0],
            obstacles,
            n_basis,
            weights: RewardWeights::default(),
            half_width: VIA_OBSTACLE_HALF_WIDTH,
            parametrisation: Parametrisation::FromDemonstration,
        })
        .expect("the built-in task is valid")
    }

    /// `via-obstacle`: from (0, 0) to (1, 0) past a disc of radius 0.2 at
    /// (0.5, 0); 5 basis functions per dimension (10 parameters).
    pub fn one_obstacle() -> Self {
        Self::builtin(
            "via-obstacle",
            vec![Obstacle {
                centre: [0.5, 0.0],
                radius: 0.2,
            }],
            5,
        )
    }

    /// `via-obstacle:2`: from (0, 0) to (1, 0) past discs of radius 0.1 at
    /// (1/3, 0) and (2/3, 0); 10 basis functions per dimension (20 parameters).
    pub fn two_obstacles() -> Self {
        Self::builtin(
            "via-obstacle:2",
            vec![
                Obstacle {
                    centre: [1.0 / 3.0, 0.0],
                    radius: 0.1,
                },
                Obstacle {
                    centre: [2.0 / 3.0, 0.0],
                    radius: 0.1,
                },
            ],
            10,
        )
    }

    /// The DMP weights at parameters `x`: the nominal weights (zero, or the
    /// demonstration's) plus `x`.
    pub fn dmp_weights(&self, x: &[f64]) -> Vec<f64> {
        self.nominal.iter().zip(x).map(|(a, b)| a + b).collect()
    }

    /// The DMP weights at `x = 0`.
    pub fn nominal(&self) -> &[f64] {
        &self.nominal
    }

    /// The demonstration: the DMP weights of the best movement when the
    /// obstacles are ignored (the collision term dropped), found by BFGS
    /// ([`maximise_locally`]) from the attractor moving linearly from the start
    /// to the goal, with the weights in `[-3, 3]`.
    pub fn demonstration(&self) -> Vec<f64> {
        let n = self.dmp.n_basis();
        let times = self.dmp.basis_times();
        let mut theta = vec![0.0; 2 * n];
        for (i, t) in times.iter().enumerate() {
            for j in 0..2 {
                theta[j * n + i] = (self.start[j] - self.goal[j]) * (1.0 - t);
            }
        }
        let wide = Bounds::cube(2 * n, -3.0, 3.0).expect("a valid box");
        let free = |w: &[f64]| {
            self.terms_of_weights(w)
                .map_or(f64::NAN, |t| -(t.goal + t.smoothness))
        };
        maximise_locally(&free, &theta, &wide, 500).0
    }

    /// The start point.
    pub fn start(&self) -> [f64; 2] {
        self.start
    }

    /// The goal.
    pub fn goal(&self) -> [f64; 2] {
        self.goal
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The movement primitive.
    pub fn dmp(&self) -> &Dmp {
        &self.dmp
    }

    /// The number of solution classes, `2^(number of obstacles)`.
    pub fn class_count(&self) -> usize {
        1 << self.obstacles.len()
    }

    /// A name for class `class`: the side of each obstacle in order, e.g.
    /// "left" or "left-right".
    pub fn class_name(&self, class: usize) -> String {
        (0..self.obstacles.len())
            .map(|o| if class >> o & 1 == 0 { "left" } else { "right" })
            .collect::<Vec<_>>()
            .join("-")
    }

    /// The trajectory's positions (101 points) for parameters `x`.
    pub fn trajectory(&self, x: &[f64]) -> Result<Vec<[f64; 2]>> {
        self.check_len(x)?;
        let theta = self.dmp_weights(x);
        let mut out = Vec::with_capacity(self.dmp.steps() + 1);
        self.dmp
            .rollout_with(&self.start, &self.goal, &theta, |s| {
                out.push([s.position[0], s.position[1]])
            })?;
        Ok(out)
    }

    fn check_len(&self, x: &[f64]) -> Result<()> {
        if x.len() != self.bounds.dim() {
            return Err(Error::input(format!(
                "{} has {} parameters but got {}",
                self.name,
                self.bounds.dim(),
                x.len()
            )));
        }
        Ok(())
    }

    /// The reward's terms at `x` (see the module documentation).
    pub fn reward_terms(&self, x: &[f64]) -> Result<RewardTerms> {
        self.check_len(x)?;
        self.terms_of_weights(&self.dmp_weights(x))
    }

    /// The reward's terms of the movement with DMP weights `theta`.
    fn terms_of_weights(&self, theta: &[f64]) -> Result<RewardTerms> {
        let w = &self.weights;
        let dt = self.dmp.dt();
        let last = self.dmp.steps();
        let (mut acc, mut pen, mut goal) = (0.0, 0.0, 0.0);
        self.dmp.rollout_with(&self.start, &self.goal, theta, |s| {
            let (p, v, a) = (s.position, s.velocity, s.acceleration);
            acc += (a[0] * a[0] + a[1] * a[1]) * dt;
            for o in &self.obstacles {
                let d = ((p[0] - o.centre[0]).powi(2) + (p[1] - o.centre[1]).powi(2)).sqrt();
                if d < o.radius {
                    pen += (o.radius - d).powi(2) * dt;
                }
            }
            if s.step == last {
                let e = (p[0] - self.goal[0]).powi(2) + (p[1] - self.goal[1]).powi(2);
                goal = w.goal * e + w.end_velocity * (v[0] * v[0] + v[1] * v[1]);
            }
        })?;
        Ok(RewardTerms {
            goal,
            smoothness: w.acceleration * acc,
            collision: w.obstacle * pen,
        })
    }

    /// The winding angle of the trajectory of `x` around each obstacle's centre
    /// (radians; negative: clockwise, passing on the left).
    pub fn winding_angles(&self, x: &[f64]) -> Result<Vec<f64>> {
        let traj = self.trajectory(x)?;
        Ok(self
            .obstacles
            .iter()
            .map(|o| {
                traj.windows(2)
                    .map(|w| {
                        let (ax, ay) = (w[0][0] - o.centre[0], w[0][1] - o.centre[1]);
                        let (bx, by) = (w[1][0] - o.centre[0], w[1][1] - o.centre[1]);
                        (ax * by - ay * bx).atan2(ax * bx + ay * by)
                    })
                    .sum()
            })
            .collect())
    }

    /// The side on which the movement of `x` passes each obstacle (see the
    /// module documentation).
    pub fn classify(&self, x: &[f64]) -> Result<Vec<Side>> {
        Ok(self
            .winding_angles(x)?
            .into_iter()
            .map(|a| if a < 0.0 { Side::Left } else { Side::Right })
            .collect())
    }

    /// The class index of `x`: bit o set when it passes obstacle o on the right.
    pub fn class_of(&self, x: &[f64]) -> Result<usize> {
        Ok(self
            .classify(x)?
            .iter()
            .enumerate()
            .map(|(o, s)| usize::from(*s == Side::Right) << o)
            .sum())
    }

    /// The parameters of [`ViaObstacle::demonstration`] (zero when the
    /// parameters are offsets from it), clamped into the box.
    pub fn free_movement(&self) -> Vec<f64> {
        let mut x: Vec<f64> = self
            .demonstration()
            .iter()
            .zip(&self.nominal)
            .map(|(a, b)| a - b)
            .collect();
        self.bounds.clamp(&mut x);
        x
    }

    /// A movement of class `class`: [`ViaObstacle::free_movement`] with its
    /// attractor pushed sideways, by `amplitude` times the obstacle's radius,
    /// at the basis functions active `lag` seconds before the free movement
    /// passes each obstacle (a start for [`ViaObstacle::class_optima`]'s local
    /// search).
    pub fn class_template(&self, class: usize, lag: f64, amplitude: f64) -> Vec<f64> {
        let n = self.dmp.n_basis();
        let times = self.dmp.basis_times();
        let (dx, dy) = (self.goal[0] - self.start[0], self.goal[1] - self.start[1]);
        let len2 = dx * dx + dy * dy;
        let len = len2.sqrt();
        // The mover's left: the direction of travel turned by +90 degrees.
        let (nx, ny) = (-dy / len, dx / len);
        let mut theta = self.free_movement();
        let free = self.trajectory(&theta).unwrap_or_default();
        // When the free movement passes each obstacle's projection on the line.
        let passing: Vec<f64> = self
            .obstacles
            .iter()
            .map(|ob| {
                let s = ((ob.centre[0] - self.start[0]) * dx + (ob.centre[1] - self.start[1]) * dy)
                    / len2;
                let k = free
                    .iter()
                    .position(|p| {
                        ((p[0] - self.start[0]) * dx + (p[1] - self.start[1]) * dy) / len2 >= s
                    })
                    .unwrap_or(self.dmp.steps());
                k as f64 * self.dmp.dt()
            })
            .collect();
        let mut gap = f64::INFINITY;
        for a in 0..passing.len() {
            for b in a + 1..passing.len() {
                gap = gap.min((passing[a] - passing[b]).abs());
            }
        }
        let width = (0.4 * gap).clamp(0.02, 0.12);
        for (o, ob) in self.obstacles.iter().enumerate() {
            let sign = if class >> o & 1 == 0 { 1.0 } else { -1.0 };
            let amp = sign * amplitude * ob.radius;
            let t_o = passing[o] - lag;
            for (i, t) in times.iter().enumerate() {
                let b = amp * (-0.5 * ((t - t_o) / width).powi(2)).exp();
                theta[i] += b * nx;
                theta[n + i] += b * ny;
            }
        }
        self.bounds.clamp(&mut theta);
        theta
    }

    /// The best movement of every class, in class order: BFGS
    /// ([`maximise_locally`]) from [`ViaObstacle::class_template`]s with lags of
    /// 0.1, 0, 0.2 and 0.05 s and amplitudes 1.5 and 3, keeping the first that
    /// ends inside the class. Computed once and cached. A class that no start
    /// reaches keeps its first template and that template's (poor) reward; the
    /// tests check that this does not happen for the built-in tasks.
    pub fn class_optima(&self) -> &[ClassOptimum] {
        self.optima.get_or_init(|| {
            let f = |x: &[f64]| self.evaluate(x);
            (0..self.class_count())
                .map(|c| {
                    for amplitude in [1.5, 3.0] {
                        for lag in [0.1, 0.0, 0.2, 0.05] {
                            let x0 = self.class_template(c, lag, amplitude);
                            let (x, reward) = maximise_locally(&f, &x0, &self.bounds, 2000);
                            if self.class_of(&x).ok() == Some(c) {
                                return ClassOptimum {
                                    class: c,
                                    x,
                                    reward,
                                };
                            }
                        }
                    }
                    let x0 = self.class_template(c, 0.1, 1.5);
                    ClassOptimum {
                        class: c,
                        reward: self.evaluate(&x0),
                        x: x0,
                    }
                })
                .collect()
        })
    }
}

impl Problem for ViaObstacle {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    /// `R(theta)`; NaN if `x` has the wrong length.
    fn evaluate(&self, x: &[f64]) -> f64 {
        self.reward_terms(x).map_or(f64::NAN, |t| t.reward())
    }
    /// The best movement of every class ([`ViaObstacle::class_optima`]).
    fn known_optima(&self) -> Option<Vec<Vec<f64>>> {
        Some(self.class_optima().iter().map(|o| o.x.clone()).collect())
    }
    /// The sides of the obstacles ([`ViaObstacle::class_of`],
    /// [`ViaObstacle::class_name`]), e.g. "left-right".
    fn solution_class(&self, x: &[f64]) -> Option<String> {
        self.class_of(x).ok().map(|c| self.class_name(c))
    }
    fn best_value(&self) -> Option<f64> {
        self.class_optima()
            .iter()
            .map(|o| o.reward)
            .max_by(|a, b| a.total_cmp(b))
    }
}

/// A local maximum of `f` near `x0` inside `bounds`, with its value: BFGS on
/// `-f` (Nocedal and Wright 2006, algorithm 6.1) with central-difference
/// gradients, a backtracking (Armijo) line search and steps projected onto the
/// box, for at most `max_iterations` iterations. Deterministic; meant for
/// reference solutions of smooth problems of a few dozen dimensions.
pub fn maximise_locally(
    f: &dyn Fn(&[f64]) -> f64,
    x0: &[f64],
    bounds: &Bounds,
    max_iterations: usize,
) -> (Vec<f64>, f64) {
    let d = x0.len();
    let cost = |x: &[f64]| -f(x);
    let grad = |x: &[f64]| -> Vec<f64> {
        let mut g = vec![0.0; d];
        let mut y = x.to_vec();
        for i in 0..d {
            let h = 1e-6 * (1.0 + x[i].abs());
            y[i] = x[i] + h;
            let up = cost(&y);
            y[i] = x[i] - h;
            let down = cost(&y);
            y[i] = x[i];
            g[i] = (up - down) / (2.0 * h);
        }
        g
    };
    let mut x = x0.to_vec();
    bounds.clamp(&mut x);
    let mut fx = cost(&x);
    let mut g = grad(&x);
    // Inverse Hessian approximation, row-major.
    let mut h = vec![0.0; d * d];
    for i in 0..d {
        h[i * d + i] = 1.0;
    }
    for _ in 0..max_iterations {
        // The projected gradient: coordinates held at a bound by the gradient
        // take no part in the step.
        let active: Vec<bool> = (0..d)
            .map(|i| {
                (x[i] <= bounds.lower[i] && g[i] > 0.0) || (x[i] >= bounds.upper[i] && g[i] < 0.0)
            })
            .collect();
        let pg: Vec<f64> = (0..d).map(|i| if active[i] { 0.0 } else { g[i] }).collect();
        let gnorm = pg.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(gnorm > 1e-10) {
            break;
        }
        let mut p: Vec<f64> = (0..d)
            .map(|i| {
                if active[i] {
                    0.0
                } else {
                    -(0..d).map(|j| h[i * d + j] * pg[j]).sum::<f64>()
                }
            })
            .collect();
        let mut slope: f64 = p.iter().zip(&pg).map(|(a, b)| a * b).sum();
        if !(slope < 0.0) {
            // Not a descent direction: restart from steepest descent.
            for i in 0..d {
                for j in 0..d {
                    h[i * d + j] = if i == j { 1.0 } else { 0.0 };
                }
            }
            p = pg.iter().map(|v| -v).collect();
            slope = -gnorm * gnorm;
        }
        let mut step = 1.0;
        let mut accepted = None;
        for _ in 0..60 {
            let mut xn: Vec<f64> = x.iter().zip(&p).map(|(a, b)| a + step * b).collect();
            bounds.clamp(&mut xn);
            let fn_ = cost(&xn);
            if fn_ <= fx + 1e-4 * step * slope {
                accepted = Some((xn, fn_));
                break;
            }
            step *= 0.5;
        }
        let Some((xn, fn_)) = accepted else {
            break;
        };
        let gn = grad(&xn);
        let s: Vec<f64> = xn.iter().zip(&x).map(|(a, b)| a - b).collect();
        let yv: Vec<f64> = gn.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy: f64 = s.iter().zip(&yv).map(|(a, b)| a * b).sum();
        let moved = s.iter().map(|v| v * v).sum::<f64>().sqrt();
        x = xn;
        fx = fn_;
        g = gn;
        if !(moved > 1e-15) {
            break;
        }
        if sy > 1e-12 {
            // H <- (I - rho s y^T) H (I - rho y s^T) + rho s s^T.
            let rho = 1.0 / sy;
            let hy: Vec<f64> = (0..d)
                .map(|i| (0..d).map(|j| h[i * d + j] * yv[j]).sum())
                .collect();
            let yhy: f64 = yv.iter().zip(&hy).map(|(a, b)| a * b).sum();
            for i in 0..d {
                for j in 0..d {
                    h[i * d + j] +=
                        (1.0 + rho * yhy) * rho * s[i] * s[j] - rho * (hy[i] * s[j] + s[i] * hy[j]);
                }
            }
        }
    }
    (x, -fx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_maximiser_finds_a_quadratic_peak_and_respects_the_box() {
        let b = Bounds::cube(3, -1.0, 1.0).unwrap();
        let f =
            |x: &[f64]| -(x[0] - 0.3).powi(2) - 2.0 * (x[1] + 0.2).powi(2) - (x[2] - 3.0).powi(2);
        let (x, v) = maximise_locally(&f, &[0.0, 0.0, 0.0], &b, 200);
        assert!(
            (x[0] - 0.3).abs() < 1e-6 && (x[1] + 0.2).abs() < 1e-6,
            "{x:?}"
        );
        assert_eq!(x[2], 1.0);
        assert!((v + 4.0).abs() < 1e-9, "{v}");
    }
}

//! The CEC 2013 niching benchmark: 20 maximisation problems with several global
//! optima each.
//!
//! X. Li, A. Engelbrecht and M. G. Epitropakis (2013), "Benchmark Functions for
//! CEC'2013 Special Session and Competition on Niching Methods for Multimodal
//! Function Optimization", technical report, RMIT University. Where the
//! report's PDF and its reference code differ, the code is followed (F5 without
//! the factor -4, the `+1` shift of EF8F2, the first largest weight of the
//! compositions kept undamped).
//!
//! | P | function | D | optima | f* | r | MaxFEs |
//! |---|---|---|---|---|---|---|
//! | 1 | F1 five-uneven-peak trap | 1 | 2 | 200 | 0.01 | 50 000 |
//! | 2 | F2 equal maxima | 1 | 5 | 1 | 0.01 | 50 000 |
//! | 3 | F3 uneven decreasing maxima | 1 | 1 | 1 | 0.01 | 50 000 |
//! | 4 | F4 Himmelblau | 2 | 4 | 200 | 0.01 | 50 000 |
//! | 5 | F5 six-hump camel back | 2 | 2 | 1.031628453489877 | 0.5 | 50 000 |
//! | 6 | F6 Shubert | 2 | 18 | 186.7309088310239 | 0.5 | 200 000 |
//! | 7 | F7 Vincent | 2 | 36 | 1 | 0.2 | 200 000 |
//! | 8 | F6 Shubert | 3 | 81 | 2709.093505572820 | 0.5 | 400 000 |
//! | 9 | F7 Vincent | 3 | 216 | 1 | 0.2 | 400 000 |
//! | 10 | F8 modified Rastrigin | 2 | 12 | -2 | 0.01 | 200 000 |
//! | 11 | CF1 | 2 | 6 | 0 | 0.01 | 200 000 |
//! | 12 | CF2 | 2 | 8 | 0 | 0.01 | 200 000 |
//! | 13 | CF3 | 2 | 6 | 0 | 0.01 | 200 000 |
//! | 14 | CF3 | 3 | 6 | 0 | 0.01 | 400 000 |
//! | 15 | CF4 | 3 | 8 | 0 | 0.01 | 400 000 |
//! | 16 | CF3 | 5 | 6 | 0 | 0.01 | 400 000 |
//! | 17 | CF4 | 5 | 8 | 0 | 0.01 | 400 000 |
//! | 18 | CF3 | 10 | 6 | 0 | 0.01 | 400 000 |
//! | 19 | CF4 | 10 | 8 | 0 | 0.01 | 400 000 |
//! | 20 | CF4 | 20 | 8 | 0 | 0.01 | 400 000 |
//!
//! Problems 1 to 10 need no data. Problems 11 to 20 need the reference code's
//! data files (optima and rotation matrices, see [`data`]), read from a
//! directory given at run time or named by the environment variable
//! `INFIMIX_CEC2013_DATA`. The functions are defined on their boxes only (F3 and
//! F7 are undefined for negative arguments), so [`Cec2013`] clamps every point
//! onto the box before evaluating it.
//!
//! `f*` is the benchmark's value; the true maximum of problem 3 is
//! 0.99999982845 (the scorer's smallest epsilon, 1e-5, covers the difference),
//! and that of problem 5 is 1.0316284534898774.
//!
//! The niche radius `r`, the global optimum value `f*` and the number of global
//! optima are used only to score a final solution set (see
//! [`crate::metrics::niching`]), never by a search.

pub mod basic;
pub mod composition;
pub mod data;

use std::path::Path;

use crate::error::{Error, Result};
use crate::problems::{Bounds, Problem};

use basic::MODIFIED_RASTRIGIN_K_2D;
use composition::{Composition, CompositionKind};
use data::Table;

/// The function behind a CEC 2013 problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cec2013Function {
    /// F1, five-uneven-peak trap.
    FiveUnevenPeakTrap,
    /// F2, equal maxima.
    EqualMaxima,
    /// F3, uneven decreasing maxima.
    UnevenDecreasingMaxima,
    /// F4, Himmelblau (`200 - f`).
    Himmelblau,
    /// F5, six-hump camel back.
    SixHumpCamelBack,
    /// F6, Shubert.
    Shubert,
    /// F7, Vincent.
    Vincent,
    /// F8, modified Rastrigin.
    ModifiedRastrigin,
    /// One of the compositions CF1 to CF4.
    Composition(CompositionKind),
}

impl Cec2013Function {
    /// The report's short name: `F1` to `F8`, `CF1` to `CF4`.
    pub fn short_name(self) -> String {
        match self {
            Cec2013Function::FiveUnevenPeakTrap => "F1".into(),
            Cec2013Function::EqualMaxima => "F2".into(),
            Cec2013Function::UnevenDecreasingMaxima => "F3".into(),
            Cec2013Function::Himmelblau => "F4".into(),
            Cec2013Function::SixHumpCamelBack => "F5".into(),
            Cec2013Function::Shubert => "F6".into(),
            Cec2013Function::Vincent => "F7".into(),
            Cec2013Function::ModifiedRastrigin => "F8".into(),
            Cec2013Function::Composition(k) => format!("CF{}", k.index()),
        }
    }
}

/// One row of the benchmark's table (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Cec2013Info {
    /// The problem number, 1 to 20.
    pub problem: usize,
    /// The function.
    pub function: Cec2013Function,
    /// The dimension `D`.
    pub dim: usize,
    /// Lower bounds of the box, length `D`.
    pub lower: &'static [f64],
    /// Upper bounds of the box, length `D`.
    pub upper: &'static [f64],
    /// The number of global optima.
    pub n_global_optima: usize,
    /// The global optimum value `f*` used in scoring.
    pub f_star: f64,
    /// The niche radius `r` used in scoring.
    pub niche_radius: f64,
    /// The evaluation budget `MaxFEs` of one run.
    pub max_fes: usize,
}

/// The number of problems of the benchmark.
pub const N_PROBLEMS: usize = 20;

// A private table builder: one argument per column of the table.
#[allow(clippy::too_many_arguments)]
const fn row(
    problem: usize,
    function: Cec2013Function,
    dim: usize,
    lower: &'static [f64],
    upper: &'static [f64],
    n_global_optima: usize,
    f_star: f64,
    niche_radius: f64,
    max_fes: usize,
) -> Cec2013Info {
    Cec2013Info {
        problem,
        function,
        dim,
        lower,
        upper,
        n_global_optima,
        f_star,
        niche_radius,
        max_fes,
    }
}

use Cec2013Function as F;
use CompositionKind::{Cf1, Cf2, Cf3, Cf4};

/// The table of the 20 problems (Li, Engelbrecht and Epitropakis 2013, table I),
/// one row each: problem, function, `D`, lower and upper bounds, number of
/// global optima, `f*`, niche radius `r`, `MaxFEs`.
#[rustfmt::skip]
pub const PROBLEMS: [Cec2013Info; N_PROBLEMS] = [
    row(1,  F::FiveUnevenPeakTrap,     1,  &[0.0],        &[30.0],     2,   200.0,                 0.01, 50_000),
    row(2,  F::EqualMaxima,            1,  &[0.0],        &[1.0],      5,   1.0,                   0.01, 50_000),
    row(3,  F::UnevenDecreasingMaxima, 1,  &[0.0],        &[1.0],      1,   1.0,                   0.01, 50_000),
    row(4,  F::Himmelblau,             2,  &[-6.0; 2],    &[6.0; 2],   4,   200.0,                 0.01, 50_000),
    row(5,  F::SixHumpCamelBack,       2,  &[-1.9, -1.1], &[1.9, 1.1], 2,   1.031_628_453_489_877, 0.5,  50_000),
    row(6,  F::Shubert,                2,  &[-10.0; 2],   &[10.0; 2],  18,  186.730_908_831_023_9, 0.5,  200_000),
    row(7,  F::Vincent,                2,  &[0.25; 2],    &[10.0; 2],  36,  1.0,                   0.2,  200_000),
    row(8,  F::Shubert,                3,  &[-10.0; 3],   &[10.0; 3],  81,  2_709.093_505_572_82,  0.5,  400_000),
    row(9,  F::Vincent,                3,  &[0.25; 3],    &[10.0; 3],  216, 1.0,                   0.2,  400_000),
    row(10, F::ModifiedRastrigin,      2,  &[0.0; 2],     &[1.0; 2],   12,  -2.0,                  0.01, 200_000),
    row(11, F::Composition(Cf1),       2,  &[-5.0; 2],    &[5.0; 2],   6,   0.0,                   0.01, 200_000),
    row(12, F::Composition(Cf2),       2,  &[-5.0; 2],    &[5.0; 2],   8,   0.0,                   0.01, 200_000),
    row(13, F::Composition(Cf3),       2,  &[-5.0; 2],    &[5.0; 2],   6,   0.0,                   0.01, 200_000),
    row(14, F::Composition(Cf3),       3,  &[-5.0; 3],    &[5.0; 3],   6,   0.0,                   0.01, 400_000),
    row(15, F::Composition(Cf4),       3,  &[-5.0; 3],    &[5.0; 3],   8,   0.0,                   0.01, 400_000),
    row(16, F::Composition(Cf3),       5,  &[-5.0; 5],    &[5.0; 5],   6,   0.0,                   0.01, 400_000),
    row(17, F::Composition(Cf4),       5,  &[-5.0; 5],    &[5.0; 5],   8,   0.0,                   0.01, 400_000),
    row(18, F::Composition(Cf3),       10, &[-5.0; 10],   &[5.0; 10],  6,   0.0,                   0.01, 400_000),
    row(19, F::Composition(Cf4),       10, &[-5.0; 10],   &[5.0; 10],  8,   0.0,                   0.01, 400_000),
    row(20, F::Composition(Cf4),       20, &[-5.0; 20],   &[5.0; 20],  8,   0.0,                   0.01, 400_000),
];

/// The table row of problem `p` (1 to 20).
pub fn info(p: usize) -> Result<&'static Cec2013Info> {
    if (1..=N_PROBLEMS).contains(&p) {
        Ok(&PROBLEMS[p - 1])
    } else {
        Err(Error::input(format!(
            "there is no CEC 2013 problem {p}; the problems are numbered 1 to {N_PROBLEMS}"
        )))
    }
}

/// The name of the data file listing the optima of basic-function problem `p`
/// (1 to 10), e.g. `F6_2D_opt.dat`.
pub fn basic_optima_file(p: usize) -> Option<&'static str> {
    Some(match p {
        1 => "F1_opt.dat",
        2 => "F2_opt.dat",
        3 => "F3_opt.dat",
        4 => "F4_opt.dat",
        5 => "F5_opt.dat",
        6 => "F6_2D_opt.dat",
        7 => "F7_2D_opt.dat",
        8 => "F6_3D_opt.dat",
        9 => "F7_3D_opt.dat",
        10 => "F8_2D_opt.dat",
        _ => return None,
    })
}

/// The optima of problems 1 to 10 in closed form (or precomputed to machine
/// precision, see [`basic`]).
fn computed_optima(function: Cec2013Function, dim: usize) -> Option<Vec<Vec<f64>>> {
    Some(match function {
        F::FiveUnevenPeakTrap => basic::five_uneven_peak_trap_optima(),
        F::EqualMaxima => basic::equal_maxima_optima(),
        F::UnevenDecreasingMaxima => basic::uneven_decreasing_maxima_optima(),
        F::Himmelblau => basic::himmelblau_optima(),
        F::SixHumpCamelBack => basic::camel_back_optima(),
        F::Shubert => basic::shubert_optima(dim),
        F::Vincent => basic::vincent_optima(dim),
        F::ModifiedRastrigin => basic::modified_rastrigin_optima(&MODIFIED_RASTRIGIN_K_2D),
        F::Composition(_) => return None,
    })
}

#[derive(Debug, Clone)]
enum Evaluator {
    Basic(Cec2013Function),
    Composition(Box<Composition>),
}

/// The largest dimension clamped on the stack in [`Cec2013::evaluate`].
const STACK_DIM: usize = 32;

/// One of the 20 CEC 2013 niching problems, ready to evaluate (maximised).
///
/// Points outside the box are clamped onto it before evaluation; a point of
/// the wrong length evaluates to NaN.
#[derive(Debug, Clone)]
pub struct Cec2013 {
    info: &'static Cec2013Info,
    bounds: Bounds,
    evaluator: Evaluator,
    optima: Option<Vec<Vec<f64>>>,
}

impl Cec2013 {
    /// Problem `p` (1 to 20). The data directory is `data_dir` or, if `None`,
    /// the environment variable `INFIMIX_CEC2013_DATA` (see
    /// [`Cec2013::from_data_dir`]).
    ///
    /// Problems 11 to 20 without a data directory give [`Error::MissingData`].
    pub fn new(p: usize, data_dir: Option<&Path>) -> Result<Self> {
        let dir = data::resolve_data_dir(data_dir);
        Self::from_data_dir(p, dir.as_deref())
    }

    /// Problem `p` with the data directory `dir` only (the environment is not
    /// read).
    ///
    /// Problems 11 to 20 read their optima (`CF{c}_M_D{D}_opt.dat`) and, for
    /// CF3 and CF4, their matrices (`CF{c}_M_D{D}.dat`) from `dir`, and give
    /// [`Error::MissingData`] without it. Problems 1 to 10 work without data;
    /// when `dir` holds their optima file (e.g. `F6_2D_opt.dat`) the listed
    /// optima are read from it, otherwise they are computed in closed form.
    /// Malformed files give an error naming the file and line.
    pub fn from_data_dir(p: usize, dir: Option<&Path>) -> Result<Self> {
        let inf = info(p)?;
        match inf.function {
            F::Composition(kind) => {
                let Some(dir) = dir else {
                    return Err(Error::MissingData(format!(
                        "CEC 2013 problem {p} ({}, D = {}) needs data files: {}",
                        inf.function.short_name(),
                        inf.dim,
                        data::DATA_HINT
                    )));
                };
                let optima =
                    Table::read(&dir.join(data::composition_optima_file(kind.index(), inf.dim)))?;
                let matrices = if kind.rotated() {
                    Some(Table::read(&dir.join(data::composition_matrices_file(
                        kind.index(),
                        inf.dim,
                    )))?)
                } else {
                    None
                };
                Self::from_tables(p, Some(&optima), matrices.as_ref())
            }
            _ => {
                let table = match (dir, basic_optima_file(p)) {
                    (Some(dir), Some(name)) => {
                        let path = dir.join(name);
                        if path.is_file() {
                            Some(Table::read(&path)?)
                        } else {
                            None
                        }
                    }
                    _ => None,
                };
                Self::from_tables(p, table.as_ref(), None)
            }
        }
    }

    /// Problem `p` from tables already parsed (e.g. by [`Table::parse`] from
    /// text the caller read): `optima` is the optima file (required for
    /// problems 11 to 20, optional for 1 to 10), `matrices` the matrix file
    /// (required for CF3 and CF4, problems 13 to 20, ignored otherwise).
    pub fn from_tables(p: usize, optima: Option<&Table>, matrices: Option<&Table>) -> Result<Self> {
        let inf = info(p)?;
        let bounds = Bounds::new(inf.lower.to_vec(), inf.upper.to_vec())?;
        let (evaluator, optima) = match inf.function {
            F::Composition(kind) => {
                let n = kind.n_components();
                let missing = |what: &str| {
                    Error::MissingData(format!(
                        "CEC 2013 problem {p} ({}, D = {}) needs its {what}: {}",
                        inf.function.short_name(),
                        inf.dim,
                        data::DATA_HINT
                    ))
                };
                let table = optima.ok_or_else(|| {
                    missing(&format!(
                        "optima ({})",
                        data::composition_optima_file(kind.index(), inf.dim)
                    ))
                })?;
                let points = table.points(n, inf.dim, false)?;
                let ms = if kind.rotated() {
                    let t = matrices.ok_or_else(|| {
                        missing(&format!(
                            "matrices ({})",
                            data::composition_matrices_file(kind.index(), inf.dim)
                        ))
                    })?;
                    Some(t.matrices(n, inf.dim)?)
                } else {
                    None
                };
                let c = Composition::new(kind, inf.dim, &points, ms.as_deref()).map_err(|e| {
                    Error::MissingData(format!("the data of {} is unusable: {e}", table.source()))
                })?;
                (Evaluator::Composition(Box::new(c)), Some(points))
            }
            function => {
                let optima = match optima {
                    Some(t) => Some(t.points(inf.n_global_optima, inf.dim, true)?),
                    None => computed_optima(function, inf.dim),
                };
                (Evaluator::Basic(function), optima)
            }
        };
        Ok(Cec2013 {
            info: inf,
            bounds,
            evaluator,
            optima,
        })
    }

    /// The problem number, 1 to 20.
    pub fn problem(&self) -> usize {
        self.info.problem
    }

    /// The problem's table row.
    pub fn info(&self) -> &'static Cec2013Info {
        self.info
    }

    /// The number of global optima.
    pub fn n_global_optima(&self) -> usize {
        self.info.n_global_optima
    }

    /// The global optimum value `f*` used in scoring.
    pub fn f_star(&self) -> f64 {
        self.info.f_star
    }

    /// The niche radius `r` used in scoring.
    pub fn niche_radius(&self) -> f64 {
        self.info.niche_radius
    }

    /// The evaluation budget `MaxFEs` of one run.
    pub fn max_fes(&self) -> usize {
        self.info.max_fes
    }

    /// The composition behind problems 11 to 20 (`None` for 1 to 10).
    pub fn composition(&self) -> Option<&Composition> {
        match &self.evaluator {
            Evaluator::Composition(c) => Some(c),
            Evaluator::Basic(_) => None,
        }
    }

    /// The number of global optima found in the final solution set `points` at
    /// accuracy `epsilon`, by the benchmark's procedure
    /// ([`crate::metrics::niching::count_global_optima`] with this problem's
    /// `f*`, number of optima and niche radius); each point is evaluated once.
    pub fn count_global_optima(&self, points: &[Vec<f64>], epsilon: f64) -> Result<usize> {
        let solutions = self.scored(points)?;
        self.count_scored(&solutions, epsilon)
    }

    /// The global optima found by the final solution set `points` at each of
    /// the benchmark's [`ACCURACY_LEVELS`](crate::metrics::niching::ACCURACY_LEVELS)
    /// (the score of one run; each point is evaluated once, so that what
    /// counts is the true fitness of the reported points, not an algorithm's
    /// estimate of it).
    pub fn optima_found(&self, points: &[Vec<f64>]) -> Result<Vec<usize>> {
        let solutions = self.scored(points)?;
        self.counts_scored(&solutions)
    }

    /// Which of the known global optima ([`Problem::known_optima`], in the
    /// order of the data files: for the composition functions, the order of
    /// their components) the solution set `points` found at accuracy
    /// `epsilon`: a point within the niche radius of the optimum whose fitness
    /// is within `epsilon` of `f*`. Empty when the optima are not known. (The
    /// official count, [`Self::count_global_optima`], does not say which; this
    /// attributes each found optimum, as the per-component analyses of the
    /// composition functions need.)
    pub fn known_optima_found(&self, points: &[Vec<f64>], epsilon: f64) -> Result<Vec<bool>> {
        let solutions = self.scored(points)?;
        Ok(self.known_scored(&solutions, epsilon))
    }

    /// [`Self::optima_found`] and [`Self::known_optima_found`] at `epsilon`
    /// together, from one evaluation of each point (the score of a benchmark run).
    pub fn run_score(&self, points: &[Vec<f64>], epsilon: f64) -> Result<(Vec<usize>, Vec<bool>)> {
        let solutions = self.scored(points)?;
        Ok((
            self.counts_scored(&solutions)?,
            self.known_scored(&solutions, epsilon),
        ))
    }

    fn counts_scored(&self, solutions: &[(Vec<f64>, f64)]) -> Result<Vec<usize>> {
        crate::metrics::niching::ACCURACY_LEVELS
            .iter()
            .map(|&eps| self.count_scored(solutions, eps))
            .collect()
    }

    fn known_scored(&self, solutions: &[(Vec<f64>, f64)], epsilon: f64) -> Vec<bool> {
        let r2 = self.niche_radius() * self.niche_radius();
        self.optima
            .iter()
            .flatten()
            .map(|o| {
                solutions
                    .iter()
                    .any(|(x, f)| self.f_star() - f <= epsilon && crate::dpmm::sq_dist(x, o) <= r2)
            })
            .collect()
    }

    /// The points with their fitness, checked for this problem's dimension.
    fn scored(&self, points: &[Vec<f64>]) -> Result<Vec<(Vec<f64>, f64)>> {
        for (i, x) in points.iter().enumerate() {
            if x.len() != self.dim() {
                return Err(Error::input(format!(
                    "solution {i} has {} coordinates; problem {} has dimension {}",
                    x.len(),
                    self.problem(),
                    self.dim()
                )));
            }
        }
        Ok(points
            .iter()
            .map(|x| (x.clone(), self.evaluate(x)))
            .collect())
    }

    fn count_scored(&self, solutions: &[(Vec<f64>, f64)], epsilon: f64) -> Result<usize> {
        crate::metrics::niching::count_global_optima(
            solutions,
            self.f_star(),
            self.n_global_optima(),
            self.niche_radius(),
            epsilon,
        )
    }

    fn evaluate_clamped(&self, x: &[f64]) -> f64 {
        match &self.evaluator {
            Evaluator::Composition(c) => c.evaluate(x),
            Evaluator::Basic(function) => match function {
                F::FiveUnevenPeakTrap => basic::five_uneven_peak_trap(x[0]),
                F::EqualMaxima => basic::equal_maxima(x[0]),
                F::UnevenDecreasingMaxima => basic::uneven_decreasing_maxima(x[0]),
                F::Himmelblau => basic::himmelblau_200(x[0], x[1]),
                F::SixHumpCamelBack => basic::camel_back(x[0], x[1]),
                F::Shubert => basic::shubert(x),
                F::Vincent => basic::vincent(x),
                F::ModifiedRastrigin => basic::modified_rastrigin(x, &MODIFIED_RASTRIGIN_K_2D),
                F::Composition(_) => f64::NAN,
            },
        }
    }
}

impl Problem for Cec2013 {
    /// `cec2013:P`.
    fn name(&self) -> String {
        format!("cec2013:{}", self.info.problem)
    }
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    /// The reward at `x` clamped onto the box; NaN if `x.len() != dim()` or
    /// `x` holds a NaN.
    fn evaluate(&self, x: &[f64]) -> f64 {
        let d = self.info.dim;
        if x.len() != d {
            return f64::NAN;
        }
        if self.bounds.contains(x) {
            return self.evaluate_clamped(x);
        }
        if x.iter().any(|v| v.is_nan()) {
            return f64::NAN;
        }
        if d <= STACK_DIM {
            let mut buf = [0.0; STACK_DIM];
            buf[..d].copy_from_slice(x);
            self.bounds.clamp(&mut buf[..d]);
            self.evaluate_clamped(&buf[..d])
        } else {
            let mut v = x.to_vec();
            self.bounds.clamp(&mut v);
            self.evaluate_clamped(&v)
        }
    }
    /// The global optima: read from the data files when available (always for
    /// problems 11 to 20), else computed (problems 1 to 10).
    fn known_optima(&self) -> Option<Vec<Vec<f64>>> {
        self.optima.clone()
    }
    /// `f*`.
    fn best_value(&self) -> Option<f64> {
        Some(self.info.f_star)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Check values at (1, ..., 1) from the reference code (SPEC).
    const CHECK_1_TO_10: [f64; 10] = [
        120.0,
        5.27e-92,
        0.025_014_719_259_286_1,
        94.0,
        -3.233_333_333_333_33,
        -3.180_351_204_844_41,
        0.0,
        5.671_691_788_907_34,
        0.0,
        -38.0,
    ];

    /// Each known optimum is attributed to the points near it: a point on it
    /// finds it, one beyond the niche radius or below the accuracy does not,
    /// and the count agrees with the official one.
    #[test]
    fn known_optima_found_names_which_optima_a_solution_set_holds() {
        let prob = Cec2013::from_data_dir(4, None).unwrap(); // Himmelblau, 4 optima
        let optima = prob.known_optima().unwrap();
        let r = prob.niche_radius();
        let mut far = optima[2].clone();
        far[0] += 1.5 * r;
        let points = vec![optima[0].clone(), optima[3].clone(), far];
        let found = prob.known_optima_found(&points, 1e-4).unwrap();
        assert_eq!(found, [true, false, false, true]);
        let counted = prob.count_global_optima(&points, 1e-4).unwrap();
        assert_eq!(found.iter().filter(|f| **f).count(), counted);
        // The benchmark's one-pass score is the two scores.
        let (levels, optima_of_run) = prob.run_score(&points, 1e-4).unwrap();
        assert_eq!(levels, prob.optima_found(&points).unwrap());
        assert_eq!(
            levels[3], 2,
            "1e-4 is the fourth accuracy level: {levels:?}"
        );
        assert_eq!(optima_of_run, found);
        assert!(prob.run_score(&[vec![0.0; 3]], 1e-4).is_err());
        // A point within the radius but below f* - epsilon is not a find.
        let mut near = optima[1].clone();
        near[1] += 0.5 * r;
        assert!(prob.f_star() - prob.evaluate(&near) > 1e-4);
        assert_eq!(prob.known_optima_found(&[near], 1e-4).unwrap(), [false; 4]);
        assert!(prob.known_optima_found(&[vec![0.0; 3]], 1e-4).is_err());
    }

    #[test]
    fn table_is_consistent() {
        for (i, inf) in PROBLEMS.iter().enumerate() {
            assert_eq!(inf.problem, i + 1);
            assert_eq!(inf.lower.len(), inf.dim);
            assert_eq!(inf.upper.len(), inf.dim);
            if let F::Composition(k) = inf.function {
                assert_eq!(k.n_components(), inf.n_global_optima);
            }
        }
        assert!(info(0).is_err() && info(21).is_err());
        assert!(Cec2013::from_data_dir(21, None).is_err());
    }

    #[test]
    fn basic_problems_without_data() {
        for p in 1..=10 {
            let prob = Cec2013::from_data_dir(p, None).unwrap();
            assert_eq!(prob.name(), format!("cec2013:{p}"));
            let x = vec![1.0; prob.dim()];
            let v = prob.evaluate(&x);
            let c = CHECK_1_TO_10[p - 1];
            if p == 2 {
                assert!((v / c - 1.0).abs() < 1e-2, "P2: {v}");
            } else {
                assert!(
                    (v - c).abs() <= 1e-12 * c.abs().max(1.0),
                    "P{p}: {v} vs {c}"
                );
            }
            let optima = prob.known_optima().unwrap();
            assert_eq!(optima.len(), prob.n_global_optima(), "P{p}");
            for o in &optima {
                assert!(prob.bounds().contains(o), "P{p}: {o:?}");
                let v = prob.evaluate(o);
                assert!((v - prob.f_star()).abs() < 1e-6, "P{p}: {v} at {o:?}");
            }
            assert!(prob.evaluate(&vec![0.5; prob.dim() + 1]).is_nan());
        }
    }

    #[test]
    fn points_are_clamped_onto_the_box() {
        let p7 = Cec2013::from_data_dir(7, None).unwrap();
        assert_eq!(p7.evaluate(&[-1.0, 20.0]), p7.evaluate(&[0.25, 10.0]));
        assert!(p7.evaluate(&[-1.0, 1.0]).is_finite());
        let p3 = Cec2013::from_data_dir(3, None).unwrap();
        assert_eq!(p3.evaluate(&[-0.5]), p3.evaluate(&[0.0]));
        let p1 = Cec2013::from_data_dir(1, None).unwrap();
        assert_eq!(p1.evaluate(&[31.0]), 200.0);
        assert!(p1.evaluate(&[f64::NAN]).is_nan());
        assert_eq!(p1.evaluate(&[f64::NEG_INFINITY]), 200.0);
    }

    #[test]
    fn compositions_need_data() {
        for p in 11..=20 {
            let e = Cec2013::from_data_dir(p, None).unwrap_err();
            assert!(matches!(e, Error::MissingData(_)), "P{p}: {e:?}");
            let msg = e.to_string();
            assert!(msg.contains("--cec-data DIR") && msg.contains("INFIMIX_CEC2013_DATA"));
            assert!(msg.contains("CF*_M_D*.dat"));
            assert!(Cec2013::from_tables(p, None, None).is_err());
        }
    }

    #[test]
    fn compositions_from_in_memory_tables() {
        // CF1 in 2-D from synthetic text.
        let text = "1 1\n-1 -1\n2 -2\n-2 2\n3 3\n-3 -3\n4 4\n-4 -4\n";
        let t = Table::parse("synthetic", text).unwrap();
        let p = Cec2013::from_tables(11, Some(&t), None).unwrap();
        assert_eq!(p.known_optima().unwrap().len(), 6);
        for o in p.known_optima().unwrap() {
            assert_eq!(p.evaluate(&o), 0.0);
        }
        assert!(p.evaluate(&[0.0, 0.0]) < 0.0);
        // CF3 needs matrices.
        let e = Cec2013::from_tables(13, Some(&t), None).unwrap_err();
        assert!(e.to_string().contains("CF3_M_D2.dat"), "{e}");
        // Too few optima.
        let short = Table::parse("short.dat", "1 1\n2 2\n").unwrap();
        let e = Cec2013::from_tables(11, Some(&short), None).unwrap_err();
        assert!(e.to_string().contains("short.dat"), "{e}");
    }

    #[test]
    fn scoring_a_solution_set() {
        let p = Cec2013::from_data_dir(4, None).unwrap();
        let mut points = p.known_optima().unwrap();
        points.push(points[0].clone());
        points.push(vec![0.0, 0.0]);
        assert_eq!(p.count_global_optima(&points, 1e-5).unwrap(), 4);
        assert_eq!(p.count_global_optima(&points[..2], 1e-5).unwrap(), 2);
        assert!(p.count_global_optima(&[vec![1.0]], 1e-5).is_err());
    }
}

//! `infimix eval`: evaluate a built-in problem at given points.

use super::Context;
use anyhow::{Context as _, Result, bail};
use clap::Parser;
use infimix::problems::registry::{PROBLEM_NAMES, by_name};
use infimix_io::csv as io;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `infimix eval`.
#[derive(Debug, Parser)]
#[command(
    about = "Evaluate a built-in problem at points read from CSV",
    long_about = "Read points (one per row, comma-separated, an optional header line) from a file \
or standard input and write the problem's value (the reward, maximised) at each, one per line, \
with 17 significant digits.\n\nEvery problem is defined on its search box (see `infimix solve --help`): a \
point outside it is refused, as is a value that is not finite, with the point's number; nothing \
is written then.\n\nExample:\n  echo 3,2 | infimix eval --problem himmelblau\n  \
infimix eval --problem cec2013:12 --cec-data DIR --input points.csv"
)]
pub struct Args {
    /// The problem: himmelblau, himmelblau-variant:SEED, camel or cec2013:P (P = 1..20).
    #[arg(long, short)]
    pub problem: String,
    /// The points (CSV); default: standard input.
    #[arg(long, short, value_name = "FILE")]
    pub input: Option<PathBuf>,
    /// Directory of the CEC 2013 data files (for cec2013:11..20). Default: the
    /// environment variable INFIMIX_CEC2013_DATA.
    #[arg(long, value_name = "DIR")]
    pub cec_data: Option<PathBuf>,
}

/// Formats a value with 17 significant digits (enough to round-trip an f64).
pub fn full_precision(v: f64) -> String {
    format!("{v:.16e}")
}

pub fn run(_ctx: &Context, args: Args) -> Result<()> {
    let problem = by_name(&args.problem, args.cec_data.as_deref()).with_context(|| {
        format!(
            "--problem {} (choose one of: {PROBLEM_NAMES})",
            args.problem
        )
    })?;
    let path = args
        .input
        .clone()
        .unwrap_or_else(|| PathBuf::from("/dev/stdin"));
    let points = io::read_points(&path)?;
    let first_line = if points.header.is_some() { 2 } else { 1 };
    if points.d != problem.dim() {
        bail!(
            "{}: the points have {} coordinates but {} has dimension {}; give {} numbers per row (first row, line {first_line})",
            path.display(),
            points.d,
            args.problem,
            problem.dim(),
            problem.dim()
        );
    }
    let bounds = problem.bounds();
    let mut values = Vec::with_capacity(points.n);
    for i in 0..points.n {
        let x = points.point(i);
        if let Some(j) =
            (0..x.len()).find(|&j| !(bounds.lower[j]..=bounds.upper[j]).contains(&x[j]))
        {
            bail!(
                "{}: point {} lies outside the search box of {}: coordinate {} is {} but the box \
                 is [{}, {}]; {} is defined on its box only",
                path.display(),
                i + 1,
                args.problem,
                j + 1,
                x[j],
                bounds.lower[j],
                bounds.upper[j],
                args.problem
            );
        }
        let v = problem.evaluate(x);
        if !v.is_finite() {
            bail!(
                "{}: the value of {} at point {} is {v}, not a finite number",
                path.display(),
                args.problem,
                i + 1
            );
        }
        values.push(v);
    }
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    for v in values {
        writeln!(out, "{}", full_precision(v))?;
    }
    out.flush()?;
    Ok(())
}

//! Sizes checked before anything is allocated: the batch sizes of a run
//! against its evaluation budget, and the memory a run or a mixture fit needs
//! against the memory the machine has, so that a size no run can use is an
//! error that says what fits, not an allocation failure or the kernel's OOM
//! killer.
//!
//! # The budget
//!
//! Algorithms are told only complete batches ([`crate::search::session`]): a
//! batch larger than the whole budget is never told, so a run whose
//! sub-policy, option or exploration batch exceeds the budget cannot work
//! (only its first `budget` points are evaluated, for the archive). Each such
//! size is refused, naming it ("dp-reps: exploration.samples = 1000000000000
//! exceeds the budget of 5000 evaluations"). The archive, which can hold at
//! most one point per evaluation, is instead limited to the budget by
//! [`crate::search::config::RunConfig::run_options`]: an `archive_size` of the
//! budget or more keeps every distinct point, a meaningful request, and every
//! such value gives the same run.
//!
//! # Memory
//!
//! [`AlgorithmParams::footprint`] estimates, with saturating 128-bit
//! arithmetic (no overflow for `1e12` samples in `1e4` dimensions), the bytes
//! a run certainly needs: its first batches (an exploration batch, one
//! sub-policy's or option's samples, each held about [`BATCH_COPIES`] times:
//! the algorithm's pending batch, the session's, the copy handed out and the
//! flat copy of a fit), the `d x d` covariances and Cholesky factors of its
//! Gaussians, the mixture fits of its batches, and the archive. It is a lower
//! bound of what a run uses (64 live sub-policies need 64 batches), so a run
//! it refuses could not have run. [`available_memory`] reads what the machine
//! has: `MemAvailable` of `/proc/meminfo`, lowered by a cgroup's `memory.max`
//! and by the address-space limit (`ulimit -v`) where they are set; where
//! none can be read (not Linux) only the sizes that no address space can hold
//! are refused ([`isize::MAX`] bytes). This is the one place the library reads
//! anything of the system, and only these files.

use crate::error::{Error, Result};
use crate::search::algorithms::dp_reps::DpRepsParams;
use crate::search::algorithms::options::OptionsParams;
use crate::search::registry::AlgorithmParams;

/// How many times a batch is held while it is asked and told (see the module
/// documentation).
pub const BATCH_COPIES: u128 = 4;

/// One part of what a run holds in memory, and its bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Part {
    /// What it is ("an exploration batch of exploration.samples = 1000 points").
    pub what: String,
    /// Its bytes (saturating).
    pub bytes: u128,
}

/// The bytes of `n` points of dimension `d` held as `Vec<Vec<f64>>`.
pub fn points_bytes(n: u128, d: u128) -> u128 {
    n.saturating_mul(d.saturating_mul(8).saturating_add(24))
}

/// The bytes of `k` row-major `d x d` matrices of f64.
pub fn matrices_bytes(k: u128, d: u128) -> u128 {
    k.saturating_mul(d.saturating_mul(d)).saturating_mul(8)
}

/// The total of `parts`.
pub fn total(parts: &[Part]) -> u128 {
    parts.iter().fold(0u128, |s, p| s.saturating_add(p.bytes))
}

/// `bytes` in B, kB, MB, GB, ... (powers of 1000), e.g. "7.2 GB".
pub fn human(bytes: u128) -> String {
    const UNITS: [&str; 9] = ["B", "kB", "MB", "GB", "TB", "PB", "EB", "ZB", "YB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1000.0 && u + 1 < UNITS.len() {
        v /= 1000.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else if v >= 100.0 {
        format!("{v:.0} {}", UNITS[u])
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// The bytes of memory this process can still allocate, as far as the system
/// tells (see the module documentation); `None` where it tells nothing.
pub fn available_memory() -> Option<u64> {
    let read = |p: &str| std::fs::read_to_string(p).ok();
    let mut limits = Vec::new();
    if let Some(m) = read("/proc/meminfo") {
        limits.extend(kb_field(&m, "MemAvailable:"));
    }
    // cgroup v2: memory.max ("max" when unlimited) less memory.current.
    if let (Some(max), Some(cur)) = (
        read("/sys/fs/cgroup/memory.max"),
        read("/sys/fs/cgroup/memory.current"),
    ) && let (Ok(max), Ok(cur)) = (max.trim().parse::<u64>(), cur.trim().parse::<u64>())
    {
        limits.push(max.saturating_sub(cur));
    }
    // The address-space limit (ulimit -v) less the address space in use.
    if let (Some(l), Some(s)) = (read("/proc/self/limits"), read("/proc/self/status"))
        && let Some(limit) = address_space_limit(&l)
    {
        let used = kb_field(&s, "VmSize:").unwrap_or(0);
        limits.push(limit.saturating_sub(used));
    }
    limits.into_iter().min()
}

/// The value in bytes of a `Name:   123 kB` line.
fn kb_field(text: &str, name: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(name))?;
    let kb: u64 = line[name.len()..].split_whitespace().next()?.parse().ok()?;
    Some(kb.saturating_mul(1024))
}

/// The soft limit of `Max address space` in `/proc/self/limits` (bytes), if set.
fn address_space_limit(limits: &str) -> Option<u64> {
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))?;
    line["Max address space".len()..]
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// The memory to compare a footprint with: `available`, or [`isize::MAX`]
/// bytes (the most any allocation can be) when it is unknown.
fn limit(available: Option<u64>) -> u128 {
    available.map_or(isize::MAX as u128, u128::from)
}

/// Checks a run of `algorithm` in `d` dimensions under a budget of `budget`
/// evaluations, with an archive of `archive_size` points, against `available`
/// bytes of memory (`None`: unknown, see [`available_memory`]): every batch
/// size within the budget, and the memory the run needs
/// ([`AlgorithmParams::footprint`]) within what is available. The error names
/// every size that does not fit, the largest parts of the memory, and the
/// largest dimension that fits with these settings.
pub fn check_run(
    algorithm: &AlgorithmParams,
    d: usize,
    budget: usize,
    archive_size: usize,
    available: Option<u64>,
) -> Result<()> {
    let archive = archive_size.min(budget);
    let limit = limit(available);
    let over_budget = |d: usize| -> Vec<(String, u128)> {
        algorithm
            .batch_sizes(d)
            .into_iter()
            .filter(|(_, n)| *n > budget as u128)
            .collect()
    };
    let fits =
        |d: usize| over_budget(d).is_empty() && total(&algorithm.footprint(d, archive)) <= limit;
    if fits(d) {
        return Ok(());
    }
    let mut problems = Vec::new();
    let over = over_budget(d);
    if !over.is_empty() {
        let sizes: Vec<String> = over.iter().map(|(w, n)| format!("{w} = {n}")).collect();
        problems.push(format!(
            "{} {} the budget of {budget} evaluations (a batch larger than the budget is never \
             told to the algorithm)",
            sizes.join(" and "),
            if over.len() == 1 { "exceeds" } else { "exceed" }
        ));
    }
    let parts = algorithm.footprint(d, archive);
    let need = total(&parts);
    if need > limit {
        let mut largest = parts;
        largest.sort_by_key(|p| std::cmp::Reverse(p.bytes));
        let detail: Vec<String> = largest
            .iter()
            .take(3)
            .map(|p| format!("{} ({})", p.what, human(p.bytes)))
            .collect();
        let have = match available {
            Some(b) => format!("this machine has {} available", human(u128::from(b))),
            None => format!("no allocation can exceed {}", human(limit)),
        };
        problems.push(format!(
            "it needs about {} of memory, for {}, and {have}",
            human(need),
            detail.join(", ")
        ));
    }
    // Everything grows with d: the largest d that fits, by bisection.
    let hint = if d > 1 && fits(1) {
        let (mut lo, mut hi) = (1usize, d);
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if fits(mid) { lo = mid } else { hi = mid }
        }
        format!(
            "With these settings and this budget at most d = {lo} fits; or lower the batch \
             sizes or raise the budget"
        )
    } else {
        "Lower the batch sizes or raise the budget".to_string()
    };
    Err(Error::param(format!(
        "{} in {d} dimensions cannot run: {}. {hint}",
        algorithm.name(),
        problems.join("; ")
    )))
}

/// A batch of `n` points in `d` dimensions held [`BATCH_COPIES`] times, and
/// the whitened copy of its particles that a mixture fit takes.
fn batch(what: String, n: u128, d: u128, fitted: bool) -> Part {
    let held = points_bytes(n, d).saturating_mul(BATCH_COPIES);
    let fit = if fitted {
        n.saturating_mul(d).saturating_mul(8)
    } else {
        0
    };
    Part {
        what,
        bytes: held.saturating_add(fit),
    }
}

/// `k` Gaussians: means, covariances and Cholesky factors.
fn gaussians(what: String, k: u128, d: u128) -> Part {
    Part {
        what,
        bytes: matrices_bytes(k.saturating_mul(2), d).saturating_add(points_bytes(k, d)),
    }
}

/// A Dirichlet-process mixture fit in `d` dimensions: its prior (scale and
/// factor) and at least `clusters` clusters (scatter, posterior scale, factor).
fn mixture_fit(what: String, clusters: u128, d: u128) -> Part {
    Part {
        what,
        bytes: matrices_bytes(clusters.saturating_mul(3).saturating_add(2), d),
    }
}

/// How a size was set: "population" or "population (default for d = 100)".
fn named(name: &str, explicit: bool, d: usize) -> String {
    if explicit {
        name.to_string()
    } else {
        format!("{name} (the default for d = {d})")
    }
}

impl AlgorithmParams {
    /// The batch sizes of a run in `d` dimensions that must fit in the budget,
    /// by name (see the module documentation).
    pub fn batch_sizes(&self, d: usize) -> Vec<(String, u128)> {
        match self {
            AlgorithmParams::DpReps(p) => vec![
                (
                    named("population", p.population.is_some(), d),
                    population_u128(p.population, d),
                ),
                (
                    named("exploration.samples", p.exploration.samples.is_some(), d),
                    explore_u128(p, d),
                ),
            ],
            AlgorithmParams::DpRepsThesis(p) => vec![("samples".into(), p.samples as u128)],
            AlgorithmParams::Reps(p) => vec![(
                named("population", p.population.is_some(), d),
                population_u128(p.population, d),
            )],
            AlgorithmParams::HiReps(p) => vec![options_batch(&p.options, d)],
            AlgorithmParams::Ladips(p) => vec![options_batch(&p.options, d)],
        }
    }

    /// What a run in `d` dimensions with an archive of `archive` points
    /// certainly holds in memory (see the module documentation).
    pub fn footprint(&self, d: usize, archive: usize) -> Vec<Part> {
        let dd = d as u128;
        let mut parts = vec![Part {
            what: format!("an archive of {archive} points"),
            bytes: points_bytes(archive as u128, dd),
        }];
        match self {
            AlgorithmParams::DpReps(p) => {
                let e = largest_explore_u128(p, d);
                let pop = population_u128(p.population, d);
                parts.push(batch(
                    format!("an exploration batch of {e} points"),
                    e,
                    dd,
                    true,
                ));
                parts.push(mixture_fit("its mixture fit".into(), 3, dd));
                parts.push(batch(
                    format!("a sub-policy's batch of population = {pop} points"),
                    pop,
                    dd,
                    true,
                ));
                parts.push(gaussians(
                    "a sub-policy's covariance and factor".into(),
                    1,
                    dd,
                ));
            }
            AlgorithmParams::DpRepsThesis(p) => {
                let n = p.samples as u128;
                parts.push(batch(
                    format!("a batch of samples = {n} points"),
                    n,
                    dd,
                    true,
                ));
                parts.push(mixture_fit("its mixture fit".into(), 3, dd));
            }
            AlgorithmParams::Reps(p) => {
                let pop = population_u128(p.population, d);
                parts.push(batch(
                    format!("a batch of population = {pop} points"),
                    pop,
                    dd,
                    true,
                ));
                parts.push(gaussians("its covariance and factor".into(), 2, dd));
            }
            AlgorithmParams::HiReps(p) => parts.extend(options_footprint(&p.options, d)),
            AlgorithmParams::Ladips(p) => parts.extend(options_footprint(&p.options, d)),
        }
        parts
    }
}

/// The population of a Gaussian (`reps`'s default `max(20, 2 d (d + 3))`
/// when unset), without overflow.
fn population_u128(set: Option<usize>, d: usize) -> u128 {
    match set {
        Some(n) => n as u128,
        None => {
            let d = d as u128;
            d.saturating_mul(d + 3).saturating_mul(2).max(20)
        }
    }
}

/// The exploration batch of `dp-reps` (default `max(200, 100 d)`), without overflow.
fn explore_u128(p: &DpRepsParams, d: usize) -> u128 {
    match p.exploration.samples {
        Some(n) => n as u128,
        None => (d as u128).saturating_mul(100).max(200),
    }
}

/// The largest exploration batch of `dp-reps`, the first doubled `doublings`
/// times (what memory must hold; the budget need only hold the first).
fn largest_explore_u128(p: &DpRepsParams, d: usize) -> u128 {
    explore_u128(p, d).saturating_mul(1u128 << p.doublings(d).min(127))
}

/// The batch `K lambda` of `hireps` and `ladips`.
fn options_batch(o: &OptionsParams, d: usize) -> (String, u128) {
    let lambda = population_u128(o.population, d);
    let name = if o.population.is_some() {
        format!(
            "the batch options.k x options.population = {} x {lambda}",
            o.k
        )
    } else {
        format!(
            "the batch options.k x options.population = {} x {lambda} (the default for d = {d})",
            o.k
        )
    };
    (name, (o.k as u128).saturating_mul(lambda))
}

fn options_footprint(o: &OptionsParams, d: usize) -> Vec<Part> {
    let dd = d as u128;
    let (_, n) = options_batch(o, d);
    vec![
        batch(format!("a batch of {n} points"), n, dd, true),
        gaussians(
            format!("the covariances and factors of options.k = {} options", o.k),
            (o.k as u128).saturating_mul(2),
            dd,
        ),
    ]
}

/// What a Dirichlet-process mixture fit of `n` points in `d` dimensions
/// certainly holds: the data and its whitened copy, the prior, and
/// `clusters` clusters (for variational inference its truncation; for Gibbs
/// sampling at least the one it starts from and the two of a split proposal).
pub fn mixture_footprint(n: usize, d: usize, clusters: usize) -> Vec<Part> {
    let (n, dd) = (n as u128, d as u128);
    vec![
        Part {
            what: format!("the {n} x {d} data and a copy"),
            bytes: n.saturating_mul(dd).saturating_mul(16),
        },
        Part {
            what: format!("the prior's {d} x {d} scale and factor"),
            bytes: matrices_bytes(2, dd),
        },
        Part {
            what: format!("{clusters} clusters' {d} x {d} statistics"),
            bytes: matrices_bytes((clusters as u128).saturating_mul(3), dd),
        },
    ]
}

/// [`check_mixture_memory`] against the memory available now, for the fits
/// of the library: a fit whose footprint is below 256 MiB is let through
/// without reading the machine's limits (dp-reps fits small mixtures many
/// times per iteration).
pub fn check_mixture_fits(n: usize, d: usize, clusters: usize) -> Result<()> {
    if total(&mixture_footprint(n, d, clusters)) < 256 << 20 {
        return Ok(());
    }
    check_mixture_memory(n, d, clusters, available_memory())
}

/// The error when a mixture fit of `n` points in `d` dimensions with at least
/// `clusters` clusters needs more memory than `available` (see
/// [`mixture_footprint`]).
pub fn check_mixture_memory(
    n: usize,
    d: usize,
    clusters: usize,
    available: Option<u64>,
) -> Result<()> {
    let limit = limit(available);
    let parts = mixture_footprint(n, d, clusters);
    let need = total(&parts);
    if need <= limit {
        return Ok(());
    }
    let have = match available {
        Some(b) => format!("this machine has {} available", human(u128::from(b))),
        None => format!("no allocation can exceed {}", human(limit)),
    };
    // The d x d matrices dominate: the largest d whose fit fits.
    let (mut lo, mut hi) = (0usize, d);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if total(&mixture_footprint(n, mid, clusters)) <= limit {
            lo = mid
        } else {
            hi = mid
        }
    }
    let detail: Vec<String> = parts
        .iter()
        .map(|p| format!("{} ({})", p.what, human(p.bytes)))
        .collect();
    Err(Error::param(format!(
        "a mixture of {n} points in {d} dimensions needs about {} of memory ({}): every cluster \
         and the prior hold {d} x {d} matrices; {have}; at most {lo} columns fit. Reduce the \
         columns (e.g. by PCA) first",
        human(need),
        detail.join(", ")
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::config::{RunConfig, RunSpec};

    const GB8: Option<u64> = Some(8_000_000_000);

    fn algo(tree: serde_json::Value) -> AlgorithmParams {
        RunSpec::from_tree(serde_json::json!({ "algorithm": tree }))
            .and_then(RunSpec::resolve)
            .unwrap()
            .algorithm
    }

    #[test]
    fn the_fits_of_the_library_refuse_matrices_no_machine_holds() {
        check_mixture_fits(1000, 10, 20).unwrap();
        // 3 points in 30 000 dimensions, a truncation of 200: 600 matrices of
        // 7.2 GB (4.3 TB), more than a machine has.
        let e = check_mixture_fits(3, 30_000, 200).unwrap_err().to_string();
        assert!(e.contains("at most") && e.contains("columns fit"), "{e}");
    }

    #[test]
    fn batch_sizes_above_the_budget_are_named() {
        for (tree, needle) in [
            (
                serde_json::json!({"exploration": {"samples": 1e12 as u64}}),
                "dp-reps in 2 dimensions cannot run: exploration.samples = 1000000000000 \
                 exceeds the budget of 5000 evaluations",
            ),
            (
                serde_json::json!({"population": 1e12 as u64}),
                "population = 1000000000000 exceeds the budget of 5000",
            ),
            (
                serde_json::json!({"name": "reps", "population": 1e12 as u64}),
                "population = 1000000000000 exceeds the budget of 5000",
            ),
            (
                serde_json::json!({"name": "dp-reps-thesis", "samples": 1e12 as u64}),
                "samples = 1000000000000 exceeds the budget of 5000",
            ),
            (
                serde_json::json!({"name": "hireps", "options": {"population": 1e12 as u64}}),
                "8 x 1000000000000 = 8000000000000 exceeds the budget of 5000",
            ),
        ] {
            let e = check_run(&algo(tree.clone()), 2, 5000, 10, GB8)
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{tree}: {e}");
            assert!(e.contains("of memory"), "{tree}: {e}");
        }
    }

    #[test]
    fn a_dimension_too_large_says_what_fits() {
        let dp = AlgorithmParams::default();
        let e = check_run(&dp, 10_000, 50_000, 10, GB8)
            .unwrap_err()
            .to_string();
        for needle in [
            "dp-reps in 10000 dimensions cannot run",
            "population (the default for d = 10000) = 200060000",
            "needs about 80.5 TB of memory",
            "this machine has 8.0 GB available",
            // 2 d (d + 3) <= 50 000.
            "at most d = 156 fits",
        ] {
            assert!(e.contains(needle), "{needle}: {e}");
        }
        assert!(check_run(&dp, 156, 50_000, 10, GB8).is_ok());
        assert!(check_run(&dp, 157, 50_000, 10, GB8).is_err());
        // With the budget out of the way, the memory decides.
        let e = check_run(&dp, 10_000, usize::MAX, 10, GB8)
            .unwrap_err()
            .to_string();
        assert!(e.contains("at most d = 445 fits"), "{e}");
        // No overflow, whatever the sizes; an unknown memory is the address space.
        for d in [usize::MAX, usize::MAX / 2, 1 << 40] {
            let e = check_run(&dp, d, usize::MAX, usize::MAX, None).unwrap_err();
            assert!(e.to_string().contains("no allocation can exceed"), "{e}");
        }
    }

    #[test]
    fn normal_runs_pass_and_the_archive_is_limited_by_the_budget() {
        for name in [
            "dp-reps",
            "dp-reps-hd",
            "dp-reps-thesis",
            "reps",
            "hireps",
            "ladips",
        ] {
            let a: AlgorithmParams = name.parse().unwrap();
            for d in [1, 2, 10, 50] {
                check_run(&a, d, 200_000, 10, Some(1_000_000_000)).unwrap();
            }
        }
        // An archive of 1e11 points under a budget of 5 000 holds at most 5 000.
        let a = AlgorithmParams::default();
        check_run(&a, 2, 5000, 100_000_000_000, Some(100_000_000)).unwrap();
        let config = RunConfig {
            archive_size: 100_000_000_000,
            budget: Some(5000),
            ..RunConfig::default()
        };
        assert_eq!(config.run_options(1).archive_size, 5000);
        assert_eq!(RunConfig::default().run_options(50_000).archive_size, 10);
        // The options are checked first: a budget of 0 is that, not a batch over it.
        let zero = RunConfig {
            budget: Some(0),
            ..RunConfig::default()
        };
        let bounds = crate::problems::Bounds::cube(2, 0.0, 1.0).unwrap();
        let e = zero.new_session(bounds).unwrap_err().to_string();
        assert!(e.contains("must be at least 1"), "{e}");
    }

    #[test]
    fn a_mixture_too_wide_says_how_many_columns_fit() {
        let e = check_mixture_memory(3, 30_000, 3, GB8)
            .unwrap_err()
            .to_string();
        for needle in [
            "3 points in 30000 dimensions",
            "needs about 79",
            "at most 9534 columns",
        ] {
            assert!(e.contains(needle), "{needle}: {e}");
        }
        check_mixture_memory(10_000, 100, 3, GB8).unwrap();
        assert!(check_mixture_memory(10, 10, usize::MAX, None).is_err());
    }

    #[test]
    fn sizes_read_from_the_system_are_parsed() {
        let meminfo = "MemTotal:       24683768 kB\nMemAvailable:   22162364 kB\n";
        assert_eq!(kb_field(meminfo, "MemAvailable:"), Some(22162364 * 1024));
        let limits = "Limit                     Soft Limit           Hard Limit           Units\n\
                      Max address space         8192000000           unlimited            bytes\n";
        assert_eq!(address_space_limit(limits), Some(8_192_000_000));
        let unlimited =
            "Max address space         unlimited            unlimited            bytes\n";
        assert_eq!(address_space_limit(unlimited), None);
        assert_eq!(human(999), "999 B");
        assert_eq!(human(7_200_000_000), "7.2 GB");
        assert_eq!(human(176_000_000_000_000), "176 TB");
    }
}

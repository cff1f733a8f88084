//! Built-in problems by name, for the command line and the bindings.
//!
//! - `himmelblau`: reward -f on [-6, 6]^2, four zeros;
//! - `himmelblau-variant:SEED`: a rotated and shifted Himmelblau from a seed;
//! - `camel`: the six-hump camel back (CEC 2013 F5), two global optima;
//! - `cec2013:P` for P in 1..=20: the CEC 2013 niching problems (11 to 20 need the
//!   data directory);
//! - `arm-reach`, `arm-reach:N`: a planar arm of 2 (or N) unit links reaching for a
//!   target, two elbow solutions for N = 2, a continuum for N >= 3;
//! - `via-obstacle`, `via-obstacle:2`: a point mass moving past one (two)
//!   obstacles along a movement primitive, 10 (20) parameters, 2 (4) classes;
//! - `funnels:D`, `funnels:D:K`, `funnels:D:K:SEED`: K (default 4) equal optima
//!   at the bottoms of quadratic funnels of different shapes and sizes in D
//!   dimensions (seed default 0).

use super::Problem;
use super::arm::ArmReach;
use super::camel::SixHumpCamel;
use super::cec2013::Cec2013;
use super::funnels::Funnels;
use super::himmelblau::{Himmelblau, HimmelblauVariant};
use super::via_obstacle::ViaObstacle;
use crate::error::{Error, Result};
use std::path::Path;

/// The names and forms [`by_name`] accepts, for help texts.
pub const PROBLEM_NAMES: &str = "himmelblau, himmelblau-variant:SEED, camel, cec2013:P (P = 1..20), \
arm-reach, arm-reach:N (N = 1..50 links), via-obstacle, via-obstacle:2, \
funnels:D[:K[:SEED]] (D = 1..100 dimensions, K = 1..32 optima, default 4)";

/// The problem called `name`; `cec_data` is the CEC 2013 data directory (or
/// `None` to use `INFIMIX_CEC2013_DATA`).
pub fn by_name(name: &str, cec_data: Option<&Path>) -> Result<Box<dyn Problem>> {
    let unknown = || {
        Error::input(format!(
            "unknown problem '{name}'; choose one of: {PROBLEM_NAMES}"
        ))
    };
    if let Some(p) = name.strip_prefix("cec2013:") {
        let p: usize = p.parse().map_err(|_| {
            Error::input(format!(
                "'{name}': the CEC 2013 problem number must be an integer 1..20"
            ))
        })?;
        return Ok(Box::new(Cec2013::new(p, cec_data)?));
    }
    if let Some(seed) = name.strip_prefix("himmelblau-variant:") {
        let seed: u64 = seed.parse().map_err(|_| {
            Error::input(format!(
                "'{name}': the variant's seed must be a non-negative integer"
            ))
        })?;
        return Ok(Box::new(HimmelblauVariant::from_seed(seed)));
    }
    if let Some(n) = name.strip_prefix("arm-reach:") {
        let n: usize = n
            .parse()
            .ok()
            .filter(|n| (1..=50).contains(n))
            .ok_or_else(|| {
                Error::input(format!(
                    "'{name}': the number of links must be an integer 1..50"
                ))
            })?;
        return Ok(Box::new(ArmReach::new(n)?));
    }
    if let Some(args) = funnels_args(name) {
        let (d, k, seed) = args?;
        return Ok(Box::new(Funnels::new(d, k, seed)?));
    }
    match name {
        "arm-reach" => Ok(Box::new(ArmReach::new(2)?)),
        "via-obstacle" | "via-obstacle:1" => Ok(Box::new(ViaObstacle::one_obstacle())),
        "via-obstacle:2" => Ok(Box::new(ViaObstacle::two_obstacles())),
        "himmelblau" => Ok(Box::new(Himmelblau::new())),
        "camel" => Ok(Box::new(SixHumpCamel::new())),
        _ => Err(unknown()),
    }
}

/// `(D, K, SEED)` of a name `funnels:D[:K[:SEED]]` (K default 4, SEED 0);
/// `None` for a name of another family. The ranges are [`Funnels::new`]'s.
fn funnels_args(name: &str) -> Option<Result<(usize, usize, u64)>> {
    let args = name.strip_prefix("funnels:")?;
    let parts: Vec<&str> = args.split(':').collect();
    let bad = || {
        Error::input(format!(
            "'{name}': write funnels:D, funnels:D:K or funnels:D:K:SEED with non-negative \
             integers (D = 1..100 dimensions, K = 1..32 funnels)"
        ))
    };
    if parts.len() > 3 {
        return Some(Err(bad()));
    }
    let num = |i: usize, default: u64| -> Result<u64> {
        parts
            .get(i)
            .map_or(Ok(default), |s| s.parse::<u64>().map_err(|_| bad()))
    };
    let parsed = (|| {
        let d = usize::try_from(num(0, 0)?).map_err(|_| bad())?;
        let k = usize::try_from(num(1, 4)?).map_err(|_| bad())?;
        Ok((d, k, num(2, 0)?))
    })();
    Some(parsed)
}

/// The default evaluation budget for `name`: the CEC 2013 MaxFEs for `cec2013:P`
/// (50 000 for Himmelblau and the camel back, as in CEC 2013); 200 000 for
/// `via-obstacle`, 400 000 for `via-obstacle:2` and `max(50 000, 10 000 D)`
/// for `funnels:D...`.
pub fn default_budget(name: &str) -> usize {
    match name {
        "via-obstacle" | "via-obstacle:1" => return 200_000,
        "via-obstacle:2" => return 400_000,
        _ => {}
    }
    if let Some(Ok((d, _, _))) = funnels_args(name) {
        return d.saturating_mul(10_000).max(50_000);
    }
    name.strip_prefix("cec2013:")
        .and_then(|p| p.parse::<usize>().ok())
        .and_then(|p| super::cec2013::PROBLEMS.get(p.wrapping_sub(1)))
        .map_or(50_000, |info| info.max_fes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_resolve_and_errors_explain() {
        assert_eq!(by_name("himmelblau", None).unwrap().dim(), 2);
        assert_eq!(by_name("himmelblau-variant:3", None).unwrap().dim(), 2);
        assert_eq!(by_name("camel", None).unwrap().dim(), 2);
        assert_eq!(by_name("cec2013:4", None).unwrap().dim(), 2);
        let e = by_name("rosenbrock", None).err().unwrap().to_string();
        assert!(e.contains("himmelblau"), "{e}");
        assert!(by_name("cec2013:x", None).is_err());
        assert!(by_name("cec2013:21", None).is_err());
        assert_eq!(default_budget("cec2013:6"), 200_000);
        assert_eq!(default_budget("cec2013:20"), 400_000);
        assert_eq!(default_budget("himmelblau"), 50_000);
        assert_eq!(by_name("arm-reach", None).unwrap().dim(), 2);
        assert_eq!(by_name("arm-reach:5", None).unwrap().name(), "arm-reach:5");
        assert_eq!(by_name("via-obstacle", None).unwrap().dim(), 10);
        assert_eq!(by_name("via-obstacle:2", None).unwrap().dim(), 20);
        assert!(by_name("arm-reach:0", None).is_err());
        assert!(by_name("arm-reach:x", None).is_err());
        assert!(by_name("via-obstacle:3", None).is_err());
        assert_eq!(default_budget("via-obstacle:2"), 400_000);
        assert_eq!(default_budget("funnels:20:4:3"), 200_000);
        assert_eq!(default_budget("funnels:2"), 50_000);
        assert_eq!(by_name("funnels:5", None).unwrap().name(), "funnels:5:4:0");
        assert_eq!(by_name("funnels:7:3:9", None).unwrap().dim(), 7);
        for bad in [
            "funnels:",
            "funnels:x",
            "funnels:5:0",
            "funnels:5:4:1:2",
            "funnels:0",
        ] {
            assert!(by_name(bad, None).is_err(), "{bad}");
        }
        assert!(PROBLEM_NAMES.contains("arm-reach:N") && PROBLEM_NAMES.contains("via-obstacle:2"));
    }
}

//! The CEC 2013 niching benchmark against its data files, its reference check
//! values and an independent Python implementation
//! (`benchmarks/reference/cec2013_reference.py`, whose output is
//! `tests/data/cec2013_reference.csv`).
//!
//! The data files are read from the directory that `INFIMIX_CEC2013_DATA`
//! names, else from `../shared/cec2013/data` beside the repository. Without
//! them the data tests are skipped, each with a line on standard error that
//! says how to supply them, unless `INFIMIX_REQUIRE_CEC_DATA=1` (which CI
//! sets), in which case they fail.

use std::collections::HashMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use infimix::Error;
use infimix::metrics::niching::{ACCURACY_LEVELS, count_global_optima};
use infimix::problems::Problem;
use infimix::problems::cec2013::{Cec2013, N_PROBLEMS, basic_optima_file, data, info};

const BESIDE_REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/cec2013/data");

/// The data directory, or `None` (and a visible line) when it is missing and
/// not required.
fn data_dir() -> Option<PathBuf> {
    let dir = std::env::var_os(data::DATA_ENV_VAR)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(BESIDE_REPO));
    if dir.is_dir() {
        return Some(dir);
    }
    let how = format!(
        "the CEC 2013 data files were not found at {} (set {} to their directory, or put them \
         in shared/cec2013/data beside the repository)",
        dir.display(),
        data::DATA_ENV_VAR
    );
    if std::env::var("INFIMIX_REQUIRE_CEC_DATA").as_deref() == Ok("1") {
        panic!("{how}; INFIMIX_REQUIRE_CEC_DATA=1 requires them");
    }
    // Straight to the terminal: the test harness captures eprintln! of a
    // passing test.
    let _ = writeln!(std::io::stderr(), "skipped: {how}");
    None
}

/// Check values at x = (1, ..., 1) of the reference code.
const CHECK_AT_ONES: [f64; N_PROBLEMS] = [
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
    -268.663_810_150_343,
    -758.933_262_083_113,
    -613.541_237_979_774,
    -1_838.547_211_669_21,
    -1_049.536_479_976_21,
    -1_484.167_266_482_5,
    -1_238.159_742_658_16,
    -1_683.184_684_375_38,
    -1_342.833_032_860_75,
    -1_337.852_441_333_49,
];

fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

#[test]
fn check_values_at_ones_without_data() {
    for p in 1..=10 {
        let prob = Cec2013::from_data_dir(p, None).unwrap();
        let v = prob.evaluate(&vec![1.0; prob.dim()]);
        let c = CHECK_AT_ONES[p - 1];
        // P2's check value is given to three digits only ("about 5.27e-92").
        let ok = if p == 2 {
            close(v, c, 1e-3, 0.0)
        } else {
            close(v, c, 1e-9, 1e-14)
        };
        assert!(ok, "P{p}: {v} but the reference gives {c}");
    }
}

#[test]
fn check_values_at_ones_with_data() {
    let Some(dir) = data_dir() else { return };
    for p in 1..=N_PROBLEMS {
        let prob = Cec2013::new(p, Some(&dir)).unwrap();
        let v = prob.evaluate(&vec![1.0; prob.dim()]);
        let c = CHECK_AT_ONES[p - 1];
        if c != 0.0 {
            eprintln!(
                "P{p}: {v:.15e}, relative difference {:.1e}",
                (v - c).abs() / c.abs()
            );
        }
        // The reference values have 15 digits; the compositions reproduce
        // them to a few 1e-15 (see `weierstrass_coordinate`), so this is
        // stricter than the 1e-9 the benchmark needs.
        let ok = if p == 2 {
            close(v, c, 1e-3, 0.0)
        } else {
            close(v, c, 1e-12, 1e-14)
        };
        assert!(ok, "P{p}: {v} but the reference gives {c}");
    }
}

#[test]
fn every_listed_optimum_has_value_f_star() {
    let Some(dir) = data_dir() else { return };
    for p in 1..=N_PROBLEMS {
        let prob = Cec2013::new(p, Some(&dir)).unwrap();
        let optima = prob.known_optima().expect("optima are known with data");
        assert_eq!(optima.len(), prob.n_global_optima(), "P{p}");
        for o in &optima {
            assert_eq!(o.len(), prob.dim());
            assert!(
                prob.bounds().contains(o),
                "P{p}: optimum {o:?} outside the box"
            );
            let v = prob.evaluate(o);
            assert!(
                (v - prob.f_star()).abs() <= 1e-5,
                "P{p}: {v} at the listed optimum {o:?}, f* = {}",
                prob.f_star()
            );
        }
        // The listed optima are all found, at every accuracy level.
        let sols: Vec<(Vec<f64>, f64)> = optima
            .iter()
            .map(|o| (o.clone(), prob.evaluate(o)))
            .collect();
        for eps in ACCURACY_LEVELS {
            let n = count_global_optima(
                &sols,
                prob.f_star(),
                prob.n_global_optima(),
                prob.niche_radius(),
                eps,
            )
            .unwrap();
            assert_eq!(n, prob.n_global_optima(), "P{p} at epsilon {eps}");
        }
    }
}

/// Each point of `a` has a point of `b` within `tol`, and the other way round.
fn same_point_sets(a: &[Vec<f64>], b: &[Vec<f64>], tol: f64) -> bool {
    let near = |x: &Vec<f64>, set: &[Vec<f64>]| {
        set.iter().any(|y| {
            x.iter()
                .zip(y)
                .map(|(u, v)| (u - v) * (u - v))
                .sum::<f64>()
                .sqrt()
                <= tol
        })
    };
    a.len() == b.len() && a.iter().all(|x| near(x, b)) && b.iter().all(|y| near(y, a))
}

#[test]
fn computed_optima_match_the_data_files() {
    let Some(dir) = data_dir() else { return };
    for p in 1..=10 {
        let computed = Cec2013::from_data_dir(p, None)
            .unwrap()
            .known_optima()
            .unwrap();
        let listed = Cec2013::from_data_dir(p, Some(&dir))
            .unwrap()
            .known_optima()
            .unwrap();
        let file = basic_optima_file(p).unwrap();
        assert!(dir.join(file).is_file());
        // The files list 9 to 15 digits (F4's are good to 1e-7 only).
        assert!(
            same_point_sets(&computed, &listed, 1e-6),
            "P{p}: {file} differs"
        );
        // The computed ones are at least as good.
        let prob = Cec2013::from_data_dir(p, None).unwrap();
        let worst = |set: &[Vec<f64>]| {
            set.iter()
                .map(|o| (prob.evaluate(o) - prob.f_star()).abs())
                .fold(0.0, f64::max)
        };
        assert!(worst(&computed) <= worst(&listed) + 1e-12, "P{p}");
    }
}

#[test]
fn compositions_without_data_are_missing_data_errors() {
    for p in 11..=N_PROBLEMS {
        let e = Cec2013::from_data_dir(p, None).unwrap_err();
        let Error::MissingData(msg) = &e else {
            panic!("P{p}: expected MissingData, got {e:?}");
        };
        assert!(
            msg.contains("pass --cec-data DIR or set INFIMIX_CEC2013_DATA"),
            "{msg}"
        );
        assert!(msg.contains("CF*_M_D*.dat"), "{msg}");
        // Through `new`, the environment decides; without it the same error.
        if data::resolve_data_dir(None).is_none() {
            assert!(matches!(Cec2013::new(p, None), Err(Error::MissingData(_))));
        }
    }
    // Problems 1 to 10 need nothing.
    for p in 1..=10 {
        assert!(Cec2013::from_data_dir(p, None).is_ok());
    }
}

/// A fresh scratch directory under the target directory's temp space.
fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("infimix-cec2013-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn malformed_or_missing_files_are_named() {
    let dir = scratch_dir("malformed");
    // A bad number on line 3.
    std::fs::write(
        dir.join("CF1_M_D2_opt.dat"),
        "1 2\n3 4\n5 x\n7 8\n9 1\n2 3\n",
    )
    .unwrap();
    let e = Cec2013::new(11, Some(&dir)).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, Error::MissingData(_)));
    assert!(
        msg.contains("CF1_M_D2_opt.dat") && msg.contains("line 3"),
        "{msg}"
    );
    // A short row.
    std::fs::write(
        dir.join("CF2_M_D2_opt.dat"),
        "1 2\n3\n5 6\n7 8\n9 1\n2 3\n4 5\n6 7\n",
    )
    .unwrap();
    let msg = Cec2013::new(12, Some(&dir)).unwrap_err().to_string();
    assert!(
        msg.contains("CF2_M_D2_opt.dat") && msg.contains("line 2"),
        "{msg}"
    );
    // Too few optima.
    std::fs::write(dir.join("CF2_M_D2_opt.dat"), "1 2\n3 4\n").unwrap();
    let msg = Cec2013::new(12, Some(&dir)).unwrap_err().to_string();
    assert!(
        msg.contains("CF2_M_D2_opt.dat") && msg.contains("at least 8"),
        "{msg}"
    );
    // Good optima, matrices missing: the error names the missing file.
    std::fs::write(
        dir.join("CF3_M_D2_opt.dat"),
        "1 1\n2 2\n3 3\n-1 -1\n-2 -2\n-3 -3\n",
    )
    .unwrap();
    let msg = Cec2013::new(13, Some(&dir)).unwrap_err().to_string();
    assert!(msg.contains("CF3_M_D2.dat"), "{msg}");
    // Matrices with a bad row.
    let rows = format!("1 0\n0 1\n1 0\n0\n{}", "1 0\n0 1\n".repeat(4));
    std::fs::write(dir.join("CF3_M_D2.dat"), rows).unwrap();
    let msg = Cec2013::new(13, Some(&dir)).unwrap_err().to_string();
    assert!(
        msg.contains("CF3_M_D2.dat") && msg.contains("line 4"),
        "{msg}"
    );
    // A malformed optima file of a basic problem is an error too.
    std::fs::write(dir.join("F4_opt.dat"), "3 2\n1 oops\n").unwrap();
    let msg = Cec2013::new(4, Some(&dir)).unwrap_err().to_string();
    assert!(
        msg.contains("F4_opt.dat") && msg.contains("line 2"),
        "{msg}"
    );
    // An absent one falls back to the computed optima.
    assert_eq!(
        Cec2013::new(6, Some(&dir))
            .unwrap()
            .known_optima()
            .unwrap()
            .len(),
        18
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The rows of the committed reference CSV: (problem, x, value).
fn reference_rows() -> Vec<(usize, Vec<f64>, f64)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cec2013_reference.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        let p: usize = fields[0]
            .parse()
            .unwrap_or_else(|_| panic!("line {}", i + 1));
        let nums: Vec<f64> = fields[1..]
            .iter()
            .map(|s| s.parse().unwrap_or_else(|_| panic!("line {}: {s}", i + 1)))
            .collect();
        let (x, v) = nums.split_at(nums.len() - 1);
        assert_eq!(x.len(), info(p).unwrap().dim, "line {}", i + 1);
        rows.push((p, x.to_vec(), v[0]));
    }
    rows
}

#[test]
fn agrees_with_the_independent_python_implementation() {
    let rows = reference_rows();
    assert_eq!(rows.len(), 20 * N_PROBLEMS);
    let dir = data_dir();
    let mut problems: HashMap<usize, Cec2013> = HashMap::new();
    let mut worst_rel = 0.0f64;
    let mut worst_abs = 0.0f64;
    let mut worst_small = 0.0f64;
    for (p, x, expected) in rows {
        if p > 10 && dir.is_none() {
            continue;
        }
        let prob = problems
            .entry(p)
            .or_insert_with(|| Cec2013::from_data_dir(p, dir.as_deref()).unwrap());
        let v = prob.evaluate(&x);
        // Relative 1e-9, with an absolute floor for values near 0. The script
        // evaluates the Weierstrass cosines directly in f64, which costs up to
        // ~1e-10 relative (our exactly reduced ones match the reference's
        // check values to 5e-15); next to an optimum a composition's value is
        // a small difference of O(D) sums, good to about 1e-12 absolute only,
        // while its values elsewhere are O(1000).
        let floor = if p > 10 { 1e-10 } else { 1e-12 };
        assert!(
            close(v, expected, 1e-9, floor),
            "P{p} at {x:?}: {v}, the Python reference gives {expected}"
        );
        worst_abs = worst_abs.max((v - expected).abs());
        if expected.abs() >= 1.0 {
            worst_rel = worst_rel.max((v - expected).abs() / expected.abs());
        } else {
            worst_small = worst_small.max((v - expected).abs());
        }
    }
    eprintln!(
        "largest difference from the Python reference: {worst_abs:e} absolute, \
         {worst_rel:e} relative where |value| >= 1, {worst_small:e} where |value| < 1"
    );
}

#[test]
fn scorer_on_a_composition() {
    let Some(dir) = data_dir() else { return };
    let prob = Cec2013::new(13, Some(&dir)).unwrap();
    let optima = prob.known_optima().unwrap();
    // Two optima, each found twice (within the radius), plus a poor point.
    let mut points = vec![optima[0].clone(), optima[3].clone()];
    let mut near = optima[0].clone();
    near[0] += 0.004;
    points.push(near);
    points.push(vec![0.0, 0.0]);
    assert_eq!(prob.count_global_optima(&points, 1e-1).unwrap(), 2);
    assert_eq!(prob.count_global_optima(&optima, 1e-5).unwrap(), 6);
}

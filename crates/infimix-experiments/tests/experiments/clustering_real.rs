//! `experiment clustering-real` on a small directory of its own: the files it
//! writes, the fits (two well-separated blobs are found by both methods), the
//! peers read from peers.json, and clear errors for a directory without data
//! and for classes that do not match the points.

use super::common;
use common::{is_png, json};
use infimix_experiments::Silent;
use infimix_experiments::clustering_real::{self, Args};
use std::fs;
use std::path::Path;

fn write_set(dir: &Path, name: &str, n_per: usize) {
    let mut csv = String::from("a,b,c\n");
    let mut labels = String::new();
    for i in 0..2 * n_per {
        let c = (i % 2) as f64 * 12.0;
        // A deterministic scatter of spread about 1 around each centre.
        let t = i as f64 * 0.7;
        csv.push_str(&format!(
            "{},{},{}\n",
            c + t.sin(),
            c + (1.3 * t).cos(),
            (2.1 * t).sin()
        ));
        labels.push_str(&format!("{}\n", i % 2));
    }
    fs::write(dir.join(format!("{name}.csv")), csv).unwrap();
    fs::write(dir.join(format!("{name}.labels")), labels).unwrap();
}

fn args(data: &Path, out: &Path) -> Args {
    Args {
        data: data.to_path_buf(),
        seeds: 2,
        sets: None,
        out: out.to_path_buf(),
        resume: false,
    }
}

#[test]
fn fits_every_set_and_reads_the_peers() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    fs::create_dir(&data).unwrap();
    write_set(&data, "blobs", 40);
    write_set(&data, "small", 15);
    fs::write(
        data.join("peers.json"),
        r#"{"seeds": [0], "peers": {"blobs": {"bgmm": [{"ari": 0.5}], "gmm_bic": [{"ari": 0.9}],
            "mclust": {"ari": 0.95}}}}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    clustering_real::run(&args(&data, &out), &Silent).unwrap();
    for f in [
        "summary.md",
        "summary.json",
        "report.html",
        "checkpoint.cbor",
    ] {
        assert!(fs::metadata(out.join(f)).unwrap().len() > 0, "{f}");
    }
    is_png(&out.join("ari.png"));
    let s = json(&out.join("summary.json"));
    let rows = s.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["data"], "blobs");
    assert_eq!(rows[0]["n"], 80);
    assert_eq!(rows[0]["d"], 3);
    for r in rows {
        for m in ["gibbs", "vi"] {
            assert_eq!(r[m]["median_ari"], 1.0, "{}: {m}", r["data"]);
            assert_eq!(r[m]["fits"].as_array().unwrap().len(), 2);
        }
    }
    assert_eq!(rows[0]["best_peer"][0], "mclust");
    assert_eq!(rows[0]["best_peer"][1], 0.95);
    assert!(rows[1]["best_peer"].is_null());
    let md = fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("0.950 (mclust)"), "{md}");
}

#[test]
fn a_directory_without_data_or_with_wrong_classes_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let e = clustering_real::run(&args(dir.path(), &out), &Silent).unwrap_err();
    assert!(format!("{e:#}").contains("clustering_real.py"), "{e:#}");
    write_set(dir.path(), "x", 5);
    fs::write(dir.path().join("x.labels"), "0\n1\n").unwrap();
    let e = clustering_real::run(&args(dir.path(), &out), &Silent).unwrap_err();
    assert!(
        format!("{e:#}").contains("2 classes for 10 points"),
        "{e:#}"
    );
    let mut a = args(dir.path(), &out);
    a.sets = Some("y".into());
    let e = clustering_real::run(&a, &Silent).unwrap_err();
    assert!(format!("{e:#}").contains("--sets: no y.csv"), "{e:#}");
}

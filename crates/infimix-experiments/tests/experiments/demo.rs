//! The demo: dp-reps on Himmelblau, drawn where `--plot` says.

use super::common;
use common::{args, is_png};
use infimix_experiments::Silent;
use infimix_experiments::demo::{self, Args};
use std::fs;

/// With the default budget the picture's title says that all four zeros were
/// found (an SVG picture, to read it); the directories of `--plot` are created.
#[test]
fn finds_all_four_zeros_and_draws_them() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("a/b/demo.svg");
    let a: Args = args(&["--plot", svg.to_str().unwrap()]);
    assert_eq!(a.budget, 50_000, "the default budget");
    demo::run(&a, &Silent).unwrap();
    let text = fs::read_to_string(&svg).unwrap();
    assert!(
        text.starts_with("<svg") || text.starts_with("<?xml"),
        "{}",
        &text[..100]
    );
    assert!(
        text.contains("dp-reps on Himmelblau (seed 0): 4 of 4 zeros found"),
        "the title"
    );
    assert!(text.contains("iteration 1 ("), "a snapshot of iteration 1");
}

/// A PNG picture, another seed and a small budget.
#[test]
fn draws_a_png() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("demo.png");
    let a: Args = args(&[
        "--seed",
        "3",
        "--budget",
        "2000",
        "--plot",
        png.to_str().unwrap(),
    ]);
    demo::run(&a, &Silent).unwrap();
    is_png(&png);
}

/// The default picture is out/demo/demo.png (the tests above write elsewhere).
#[test]
fn the_default_picture_path() {
    let a: Args = args(&[]);
    assert_eq!(a.plot, std::path::Path::new("out/demo/demo.png"));
    assert_eq!(a.seed, 0);
}

//! Pictures of a search on a 2-D problem: the reward landscape as filled
//! contours, the samples, the search distribution's components (2-sigma
//! ellipses), the solutions found and the known optima; one panel per snapshot.

use super::{Figure, colour};
use anyhow::{Result, anyhow};
use infimix::problems::Problem;
use infimix::search::ask_tell::ComponentView;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The state of a search at one iteration, as drawn.
pub struct Snapshot {
    /// The panel's title.
    pub title: String,
    /// Samples of the iteration (first two coordinates).
    pub samples: Vec<[f64; 2]>,
    /// The search distribution's components after the update.
    pub components: Vec<ComponentView>,
    /// The solutions reported so far.
    pub solutions: Vec<[f64; 2]>,
}

/// Panels of snapshots over the reward landscape of a 2-D problem.
pub struct Landscape<'a> {
    /// The figure's title.
    pub title: String,
    /// The problem (drawn on its box).
    pub problem: &'a dyn Problem,
    /// The panels.
    pub snapshots: Vec<Snapshot>,
}

const GRID: usize = 110;

impl Landscape<'_> {
    /// Rewards on a GRID x GRID grid, mapped to [0, 1] by rank of
    /// ln(1 + max R - R) (so that narrow peaks stay visible).
    fn shading(&self) -> Vec<f64> {
        let b = self.problem.bounds();
        let (x0, y0) = (b.lower[0], b.lower[1]);
        let (w, h) = (b.upper[0] - x0, b.upper[1] - y0);
        let vals: Vec<f64> = (0..GRID * GRID)
            .map(|k| {
                let (i, j) = (k % GRID, k / GRID);
                let x = [
                    x0 + (i as f64 + 0.5) * w / GRID as f64,
                    y0 + (j as f64 + 0.5) * h / GRID as f64,
                ];
                self.problem.evaluate(&x)
            })
            .collect();
        let max = vals
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        let t: Vec<f64> = vals
            .iter()
            .map(|v| (1.0 + (max - v).max(0.0)).ln())
            .collect();
        let tmax = t
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max)
            .max(1e-300);
        t.iter()
            .map(|v| if v.is_finite() { v / tmax } else { 1.0 })
            .collect()
    }
}

fn ellipse(c: &ComponentView) -> Vec<(f64, f64)> {
    let d = c.mean.len();
    let (a, b, cc) = (c.cov[0], c.cov[1], c.cov[d + 1]);
    let l11 = a.max(0.0).sqrt();
    let l21 = if l11 > 0.0 { b / l11 } else { 0.0 };
    let l22 = (cc - l21 * l21).max(0.0).sqrt();
    (0..=72)
        .map(|s| {
            let t = std::f64::consts::TAU * s as f64 / 72.0;
            let (u, v) = (t.cos(), t.sin());
            (
                c.mean[0] + 2.0 * l11 * u,
                c.mean[1] + 2.0 * (l21 * u + l22 * v),
            )
        })
        .collect()
}

fn pr<T, E: std::fmt::Debug>(r: std::result::Result<T, E>) -> Result<T> {
    r.map_err(|e| anyhow!("drawing failed: {e:?}"))
}

impl Figure for Landscape<'_> {
    fn size(&self) -> (u32, u32) {
        let n = self.snapshots.len().max(1) as u32;
        let cols = n.min(2);
        let rows = n.div_ceil(cols);
        (560 * cols, 540 * rows + 40)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        pr(root.fill(&WHITE))?;
        let root = pr(root.titled(&self.title, ("sans-serif", 22)))?;
        let n = self.snapshots.len().max(1);
        let cols = n.min(2);
        let rows = n.div_ceil(cols);
        let areas = root.split_evenly((rows, cols));
        let shade = self.shading();
        let b = self.problem.bounds();
        let (x0, x1, y0, y1) = (b.lower[0], b.upper[0], b.lower[1], b.upper[1]);
        let optima: Vec<Vec<f64>> = self.problem.known_optima().unwrap_or_default();
        for (snap, area) in self.snapshots.iter().zip(&areas) {
            let mut chart = pr(ChartBuilder::on(area)
                .caption(&snap.title, ("sans-serif", 17))
                .margin(10)
                .x_label_area_size(34)
                .y_label_area_size(44)
                .build_cartesian_2d(x0..x1, y0..y1))?;
            pr(chart
                .configure_mesh()
                .disable_mesh()
                .label_style(("sans-serif", 13))
                .draw())?;
            let (dx, dy) = ((x1 - x0) / GRID as f64, (y1 - y0) / GRID as f64);
            pr(chart.draw_series((0..GRID * GRID).map(|k| {
                let (i, j) = (k % GRID, k / GRID);
                let v = shade[k];
                // Light (good) to dark blue (bad), banded like contours.
                let band = (v * 12.0).floor() / 12.0;
                let c = RGBColor(
                    (250.0 - 170.0 * band) as u8,
                    (250.0 - 130.0 * band) as u8,
                    (255.0 - 60.0 * band) as u8,
                );
                let (xa, ya) = (x0 + i as f64 * dx, y0 + j as f64 * dy);
                Rectangle::new([(xa, ya), (xa + dx, ya + dy)], c.filled())
            })))?;
            pr(chart.draw_series(
                snap.samples
                    .iter()
                    .map(|s| Circle::new((s[0], s[1]), 2, RGBColor(90, 90, 90).filled())),
            ))?;
            for (k, c) in snap.components.iter().enumerate() {
                pr(chart.draw_series(LineSeries::new(ellipse(c), colour(k).stroke_width(2))))?;
            }
            pr(chart.draw_series(
                optima
                    .iter()
                    .map(|o| Circle::new((o[0], o[1]), 8, BLACK.stroke_width(2))),
            ))?;
            pr(chart.draw_series(
                snap.solutions
                    .iter()
                    .map(|s| Cross::new((s[0], s[1]), 7, RGBColor(200, 0, 0).stroke_width(3))),
            ))?;
        }
        Ok(())
    }
}

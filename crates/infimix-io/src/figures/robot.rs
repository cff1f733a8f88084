//! Figures of the robot-skill tasks: the arm configurations found, drawn over
//! each other, and the point mass's trajectories over the obstacles; one panel
//! per algorithm, coloured by solution class.

use super::{Figure, colour};
use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;

fn pr<T, E: std::fmt::Debug>(r: std::result::Result<T, E>) -> Result<T> {
    r.map_err(|e| anyhow!("drawing failed: {e:?}"))
}

/// One drawn polyline (an arm configuration or a trajectory) and its class.
pub struct Path {
    /// The points, in order.
    pub points: Vec<[f64; 2]>,
    /// The solution class, which picks the colour.
    pub class: usize,
}

/// One panel: the paths one run found.
pub struct RobotPanel {
    /// The panel's title (e.g. the algorithm and what it found).
    pub title: String,
    /// The paths.
    pub paths: Vec<Path>,
}

/// The scene shared by the panels.
pub enum Scene {
    /// A planar arm with its base at the origin reaching for `target`.
    Arm {
        /// The target.
        target: [f64; 2],
        /// The arm's reach (the sum of its link lengths), for the axes.
        reach: f64,
    },
    /// A point mass from `start` to `goal` past discs `(centre, radius)`.
    Obstacles {
        /// The start.
        start: [f64; 2],
        /// The goal.
        goal: [f64; 2],
        /// The obstacles.
        discs: Vec<([f64; 2], f64)>,
    },
}

/// Panels side by side over one scene, with a legend of the class names.
pub struct RobotFigure {
    /// The figure's title.
    pub title: String,
    /// The scene.
    pub scene: Scene,
    /// The name of each class, indexed by class.
    pub class_names: Vec<String>,
    /// The panels.
    pub panels: Vec<RobotPanel>,
}

impl RobotFigure {
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        match &self.scene {
            Scene::Arm { target, reach } => {
                let r = reach.max(target[0].abs()).max(target[1].abs()) * 1.08;
                ((-r, r), (-r, r))
            }
            Scene::Obstacles { start, goal, discs } => {
                let mut xs = vec![start[0], goal[0]];
                let mut ys = vec![start[1], goal[1]];
                for (c, r) in discs {
                    xs.extend([c[0] - r, c[0] + r]);
                    ys.extend([c[1] - r, c[1] + r]);
                }
                for p in self.panels.iter().flat_map(|p| &p.paths) {
                    xs.extend(p.points.iter().map(|q| q[0]));
                    ys.extend(p.points.iter().map(|q| q[1]));
                }
                let lo = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let (x0, x1, y0, y1) = (lo(&xs), hi(&xs), lo(&ys), hi(&ys));
                // Equal scales on both axes: pad the narrower range.
                let w = (x1 - x0).max(y1 - y0) * 1.1;
                let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
                ((cx - 0.5 * w, cx + 0.5 * w), (cy - 0.5 * w, cy + 0.5 * w))
            }
        }
    }
}

impl Figure for RobotFigure {
    fn size(&self) -> (u32, u32) {
        (560 * self.panels.len().max(1) as u32, 620)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        pr(root.fill(&WHITE))?;
        let root = pr(root.titled(&self.title, ("sans-serif", 22)))?;
        let areas = root.split_evenly((1, self.panels.len().max(1)));
        let ((x0, x1), (y0, y1)) = self.ranges();
        for (panel, area) in self.panels.iter().zip(&areas) {
            let mut chart = pr(ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 17))
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(46)
                .build_cartesian_2d(x0..x1, y0..y1))?;
            pr(chart
                .configure_mesh()
                .label_style(("sans-serif", 14))
                .light_line_style(TRANSPARENT)
                .bold_line_style(RGBColor(230, 230, 230))
                .draw())?;
            match &self.scene {
                Scene::Arm { target, .. } => {
                    pr(chart.draw_series(std::iter::once(Circle::new(
                        (0.0, 0.0),
                        6,
                        BLACK.filled(),
                    ))))?;
                    pr(chart.draw_series(std::iter::once(Cross::new(
                        (target[0], target[1]),
                        9,
                        BLACK.stroke_width(3),
                    ))))?;
                }
                Scene::Obstacles { start, goal, discs } => {
                    for (c, r) in discs {
                        let outline: Vec<(f64, f64)> = (0..=96)
                            .map(|k| {
                                let t = std::f64::consts::TAU * k as f64 / 96.0;
                                (c[0] + r * t.cos(), c[1] + r * t.sin())
                            })
                            .collect();
                        pr(chart.draw_series(std::iter::once(Polygon::new(
                            outline,
                            RGBColor(120, 120, 120).mix(0.45).filled(),
                        ))))?;
                    }
                    pr(chart.draw_series(
                        [*start, *goal]
                            .into_iter()
                            .map(|p| Circle::new((p[0], p[1]), 6, BLACK.filled())),
                    ))?;
                }
            }
            let joints = matches!(self.scene, Scene::Arm { .. });
            for p in &panel.paths {
                let c = colour(p.class);
                let pts: Vec<(f64, f64)> = p.points.iter().map(|q| (q[0], q[1])).collect();
                pr(chart.draw_series(LineSeries::new(pts.clone(), c.mix(0.85).stroke_width(3))))?;
                if joints {
                    pr(chart
                        .draw_series(pts.iter().skip(1).map(|&q| Circle::new(q, 4, c.filled()))))?;
                }
            }
            // Legend: the classes present in this panel.
            let mut present: Vec<usize> = panel.paths.iter().map(|p| p.class).collect();
            present.sort_unstable();
            present.dedup();
            for k in present {
                let name = self
                    .class_names
                    .get(k)
                    .cloned()
                    .unwrap_or_else(|| k.to_string());
                let c = colour(k);
                pr(chart
                    .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                    .map(|s| {
                        s.label(name).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3))
                        })
                    }))?;
            }
            pr(chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::LowerRight)
                .draw())?;
        }
        Ok(())
    }
}

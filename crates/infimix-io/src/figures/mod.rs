//! Figures with plotters: PNG (or SVG, by the file's extension), written
//! atomically. Text uses the DejaVu Sans font embedded in the binary
//! (`assets/DejaVuSans.ttf`, Bitstream Vera licence, see `assets/DejaVuSans-LICENSE.txt`).

pub mod landscape;
pub mod robot;

use crate::write::write_atomic_with;
use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Registers the embedded font as "sans-serif" (once).
fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is embedded and known to be valid; a failure would only lose text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

trait PlotResult<T> {
    fn pr(self) -> Result<T>;
}
impl<T, E: std::fmt::Debug> PlotResult<T> for std::result::Result<T, E> {
    fn pr(self) -> Result<T> {
        self.map_err(|e| anyhow!("drawing failed: {e:?}"))
    }
}

/// Ten distinct colours (Tableau 10).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(127, 127, 127),
];
const MINOR: RGBColor = RGBColor(170, 170, 170);

/// The colour of cluster k (clusters numbered by decreasing weight).
pub fn colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// Something that draws itself on any plotters backend.
pub trait Figure {
    /// Size in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>;
}

/// Saves a figure to `path`: SVG when the extension is `svg`, PNG otherwise.
pub fn save(path: &Path, fig: &impl Figure) -> Result<()> {
    register_font();
    let svg = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    if svg {
        let mut s = String::new();
        {
            let root = SVGBackend::with_string(&mut s, fig.size()).into_drawing_area();
            fig.draw(&root)?;
            root.present().pr()?;
        }
        crate::write::write_bytes(path, s.as_bytes())
    } else {
        let ext_ok = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if !ext_ok {
            return Err(anyhow!(
                "{}: figures are written as .png or .svg; use one of these extensions",
                path.display()
            ));
        }
        write_atomic_with(path, |tmp| {
            let root = BitMapBackend::new(tmp, fig.size()).into_drawing_area();
            fig.draw(&root)?;
            root.present().pr()?;
            Ok(())
        })
    }
}

/// One fitted component as drawn: weight, mean and covariance of the first two
/// coordinates (row-major 2 x 2).
#[derive(Debug, Clone)]
pub struct Ellipse {
    pub weight: f64,
    pub mean: [f64; 2],
    pub cov: [f64; 4],
}

impl Ellipse {
    /// The 2-sigma ellipse {mean + 2 L u : |u| = 1}, L the Cholesky factor of cov.
    fn outline(&self, steps: usize) -> Vec<(f64, f64)> {
        let [a, b, _, c] = self.cov;
        let l11 = a.max(0.0).sqrt();
        let l21 = if l11 > 0.0 { b / l11 } else { 0.0 };
        let l22 = (c - l21 * l21).max(0.0).sqrt();
        (0..=steps)
            .map(|s| {
                let t = std::f64::consts::TAU * s as f64 / steps as f64;
                let (u, v) = (t.cos(), t.sin());
                (
                    self.mean[0] + 2.0 * l11 * u,
                    self.mean[1] + 2.0 * (l21 * u + l22 * v),
                )
            })
            .collect()
    }
}

/// Points coloured by cluster with the fitted components' 2-sigma ellipses.
/// Components below `minor_weight` are drawn in grey, as are their points.
pub struct ClusterScatter<'a> {
    pub title: String,
    /// The first two coordinates of each point.
    pub points: Vec<[f64; 2]>,
    /// Cluster of each point (index into `ellipses`).
    pub labels: &'a [usize],
    pub ellipses: Vec<Ellipse>,
    /// Extra markers (e.g. the true means), drawn as black crosses.
    pub markers: &'a [[f64; 2]],
    pub minor_weight: f64,
    pub axis_names: [String; 2],
}

impl Figure for ClusterScatter<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 760)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).pr()?;
        let mut xs: Vec<f64> = self.points.iter().map(|p| p[0]).collect();
        let mut ys: Vec<f64> = self.points.iter().map(|p| p[1]).collect();
        let outlines: Vec<Vec<(f64, f64)>> = self.ellipses.iter().map(|e| e.outline(96)).collect();
        for (o, e) in outlines.iter().zip(&self.ellipses) {
            if e.weight >= self.minor_weight {
                xs.extend(o.iter().map(|p| p.0));
                ys.extend(o.iter().map(|p| p.1));
            }
        }
        xs.extend(self.markers.iter().map(|m| m[0]));
        ys.extend(self.markers.iter().map(|m| m[1]));
        let (x0, x1) = padded_range(&xs);
        let (y0, y1) = padded_range(&ys);
        // Room on the right for the legend, so that it hides no point.
        let x1 = x1 + 0.32 * (x1 - x0);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(56)
            .build_cartesian_2d(x0..x1, y0..y1)
            .pr()?;
        chart
            .configure_mesh()
            .x_desc(self.axis_names[0].as_str())
            .y_desc(self.axis_names[1].as_str())
            .label_style(("sans-serif", 15))
            .light_line_style(TRANSPARENT)
            .bold_line_style(RGBColor(225, 225, 225))
            .draw()
            .pr()?;
        let minor = |k: usize| {
            self.ellipses
                .get(k)
                .is_none_or(|e| e.weight < self.minor_weight)
        };
        chart
            .draw_series(self.points.iter().zip(self.labels).map(|(p, &k)| {
                let c = if minor(k) { MINOR } else { colour(k) };
                Circle::new((p[0], p[1]), 3, c.filled())
            }))
            .pr()?;
        for (k, (o, e)) in outlines.iter().zip(&self.ellipses).enumerate() {
            let major = e.weight >= self.minor_weight;
            let style = if major {
                colour(k).stroke_width(2)
            } else {
                MINOR.stroke_width(1)
            };
            let series = chart
                .draw_series(LineSeries::new(o.iter().copied(), style))
                .pr()?;
            if major {
                series
                    .label(format!("cluster {k}: weight {:.3}", e.weight))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour(k).stroke_width(2))
                    });
            }
        }
        if !self.markers.is_empty() {
            chart
                .draw_series(
                    self.markers
                        .iter()
                        .map(|m| Cross::new((m[0], m[1]), 7, BLACK.stroke_width(2))),
                )
                .pr()?
                .label("true mean")
                .legend(|(x, y)| Cross::new((x + 9, y), 5, BLACK.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .pr()?;
        Ok(())
    }
}

fn padded_range(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9 * (1.0 + lo.abs().max(hi.abs())));
    (lo - pad, hi + pad)
}

/// A median line with an interquartile band, one value per sweep.
pub struct Band {
    pub label: String,
    pub colour: RGBColor,
    pub median: Vec<f64>,
    pub q1: Vec<f64>,
    pub q3: Vec<f64>,
}

/// One panel of a trace figure.
pub struct Panel {
    pub y_desc: String,
    pub bands: Vec<Band>,
    /// A dashed horizontal reference (e.g. the true number of clusters).
    pub reference: Option<(f64, String)>,
    /// Fixed y range, or `None` to fit the data.
    pub y_range: Option<(f64, f64)>,
}

/// Stacked panels of per-sweep traces (median and interquartile band over the
/// repeats), like thesis Figures 6.2 and 6.9.
pub struct TraceFigure {
    pub title: String,
    /// The x axis' name ("sweep", "iteration").
    pub x_desc: String,
    pub panels: Vec<Panel>,
}

impl Figure for TraceFigure {
    fn size(&self) -> (u32, u32) {
        (900, 360 * self.panels.len().max(1) as u32 + 40)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).pr()?;
        let root = root.titled(&self.title, ("sans-serif", 22)).pr()?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        for (panel, area) in self.panels.iter().zip(&areas) {
            let sweeps = panel
                .bands
                .iter()
                .map(|b| b.median.len())
                .max()
                .unwrap_or(1);
            let (y0, y1) = panel.y_range.unwrap_or_else(|| {
                let mut v: Vec<f64> = panel
                    .bands
                    .iter()
                    .flat_map(|b| b.q1.iter().chain(&b.q3).copied())
                    .collect();
                if let Some((r, _)) = panel.reference {
                    v.push(r);
                }
                v.push(0.0);
                padded_range(&v)
            });
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(56)
                .build_cartesian_2d(1f64..sweeps.max(2) as f64, y0..y1)
                .pr()?;
            chart
                .configure_mesh()
                .x_desc(self.x_desc.as_str())
                .x_label_formatter(&|x| format!("{x:.0}"))
                .y_desc(panel.y_desc.as_str())
                .label_style(("sans-serif", 15))
                .light_line_style(TRANSPARENT)
                .bold_line_style(RGBColor(225, 225, 225))
                .draw()
                .pr()?;
            for b in &panel.bands {
                let x = |i: usize| (i + 1) as f64;
                let mut poly: Vec<(f64, f64)> =
                    b.q3.iter().enumerate().map(|(i, &v)| (x(i), v)).collect();
                poly.extend(b.q1.iter().enumerate().rev().map(|(i, &v)| (x(i), v)));
                chart
                    .draw_series(std::iter::once(Polygon::new(poly, b.colour.mix(0.22))))
                    .pr()?;
                let c = b.colour;
                chart
                    .draw_series(LineSeries::new(
                        b.median.iter().enumerate().map(|(i, &v)| (x(i), v)),
                        c.stroke_width(2),
                    ))
                    .pr()?
                    .label(format!("{} (median, IQR band)", b.label))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
            }
            if let Some((r, label)) = &panel.reference {
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(1.0, *r), (sweeps.max(2) as f64, *r)],
                        6,
                        4,
                        BLACK.stroke_width(1),
                    ))
                    .pr()?
                    .label(label.as_str())
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::LowerRight)
                .draw()
                .pr()?;
        }
        Ok(())
    }
}

/// The extensions a figure can be written with.
pub const FIGURE_EXTENSIONS: &[&str] = &["png", "svg"];

/// The points coloured by cluster with the components' 2-sigma ellipses; for
/// d > 2 the first two coordinates (said in the title); d = 1 is drawn against
/// the point index.
pub fn cluster_scatter<'a>(
    points: &crate::csv::Points,
    labels: &'a [usize],
    mixture: &infimix::dpmm::mixture::Mixture,
    mut title: String,
    markers: &'a [[f64; 2]],
) -> ClusterScatter<'a> {
    let d = points.d;
    let names = |j: usize| {
        points
            .header
            .as_ref()
            .and_then(|h| h.get(j).cloned())
            .unwrap_or_else(|| format!("x{}", j + 1))
    };
    let (xy, ellipses, axis_names): (Vec<[f64; 2]>, Vec<Ellipse>, [String; 2]) = if d >= 2 {
        if d > 2 {
            title.push_str(&format!(" - first 2 of {d} coordinates"));
        }
        let xy = (0..points.n)
            .map(|i| [points.point(i)[0], points.point(i)[1]])
            .collect();
        let el = mixture
            .weights()
            .iter()
            .zip(mixture.means())
            .zip(mixture.covariances())
            .map(|((&w, m), c)| Ellipse {
                weight: w,
                mean: [m[0], m[1]],
                cov: [c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]],
            })
            .collect();
        (xy, el, [names(0), names(1)])
    } else {
        title.push_str(" - 1-D data against point index");
        let xy = (0..points.n).map(|i| [i as f64, points.data[i]]).collect();
        (xy, Vec::new(), ["point index".to_string(), names(0)])
    };
    ClusterScatter {
        title,
        points: xy,
        labels,
        ellipses,
        markers,
        minor_weight: 0.05,
        axis_names,
    }
}

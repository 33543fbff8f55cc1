//! The tables' figures (plotters, bitmap backend, with the DejaVu Sans font shipped in
//! `assets/fonts/`): Table II's success per task and method, simulation above the paper; Table
//! I's position and orientation errors per method, simulation beside the paper.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

use std::collections::BTreeMap;

use crate::error::{Error, Result};

static FONT: Once = Once::new();
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES);
    });
}

const COLORS: [RGBColor; 5] = [
    RGBColor(0x4c, 0x72, 0xb0),
    RGBColor(0x55, 0xa8, 0x68),
    RGBColor(0xdd, 0x84, 0x52),
    RGBColor(0xc4, 0x4e, 0x52),
    RGBColor(0x88, 0x88, 0x88),
];

fn err<E: std::fmt::Display>(e: E) -> Error {
    Error::Invalid(format!("drawing the figure: {e}"))
}

/// One bar group's data: method name, % success per task, average.
pub type Bars = (String, BTreeMap<String, f64>, f64);

/// A legend drawn in its own area, beside the plot (so it covers no bar).
fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    items: &[(String, RGBColor)],
) -> Result<()> {
    for (k, (label, color)) in items.iter().enumerate() {
        let y = 50 + 24 * k as i32;
        area.draw(&Rectangle::new([(8, y - 6), (22, y + 6)], color.filled())).map_err(err)?;
        area.draw(&Text::new(label.clone(), (30, y - 8), ("sans-serif", 14).into_font())).map_err(err)?;
    }
    Ok(())
}

/// Draws the grouped bar chart of `sim` above `paper` over `tasks` to `path` (PNG, written
/// atomically): % success on a 0–100 axis, each panel's legend to its right.
pub fn success_bars(tasks: &[String], sim: &[Bars], paper: &[Bars], path: &Path) -> Result<()> {
    register_font();
    // The bitmap backend picks the format from the extension; the temporary file keeps ".png".
    let tmp = crate::files::temp_sibling(path);
    {
        let root = BitMapBackend::new(&tmp, (1400, 800)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, bottom) = root.split_vertically(400);
        let panels: [(&str, &[Bars], _); 2] =
            [("Simulation (this harness)", sim, top), ("Paper (Johns, ICRA 2021, real robot)", paper, bottom)];
        for (title, rows, panel) in panels {
            let (area, side) = panel.split_horizontally(1060);
            let nt = tasks.len() as f64;
            let mut chart = ChartBuilder::on(&area)
                .caption(title, ("sans-serif", 22))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..nt, 0.0..100.0)
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .y_desc("% success")
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(err)?;
            for (i, t) in tasks.iter().enumerate() {
                // Task names under the axis, in backend pixels (not over the bars).
                let (px, py) = chart.backend_coord(&(i as f64 + 0.3, 0.0));
                root.draw(&Text::new(t.clone(), (px, py + 6), ("sans-serif", 15).into_font())).map_err(err)?;
            }
            let nm = rows.len().max(1) as f64;
            let w = 0.8 / nm;
            let mut items = Vec::new();
            for (k, (name, success, average)) in rows.iter().enumerate() {
                let color = COLORS[k % COLORS.len()];
                let bars = tasks.iter().enumerate().filter_map(|(i, t)| {
                    let v = *success.get(t)?;
                    if v.is_nan() {
                        return None;
                    }
                    let x0 = i as f64 + 0.1 + k as f64 * w;
                    Some(Rectangle::new([(x0, 0.0), (x0 + w * 0.9, v.clamp(0.6, 100.0))], color.filled()))
                });
                chart.draw_series(bars).map_err(err)?;
                items.push((format!("{name} (avg {average:.1} %)"), color));
            }
            legend(&side, &items)?;
        }
        root.present().map_err(err)?;
    }
    crate::files::commit(&tmp, path)
}

/// One method of the Table I figure: its name, the simulated mean with the lowest and highest
/// per-object mean, and the paper's mean (if the paper has the method).
pub type ErrorBar = (String, (f64, f64, f64), Option<f64>);

/// Draws Table I as two bar charts, position error above orientation error (`pos`, `ori`: one
/// [`ErrorBar`] per method), simulation beside the paper, to `path` (PNG, written atomically).
pub fn error_bars(pos: &[ErrorBar], ori: &[ErrorBar], path: &Path) -> Result<()> {
    register_font();
    let tmp = crate::files::temp_sibling(path);
    {
        let root = BitMapBackend::new(&tmp, (1400, 960)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, bottom) = root.split_vertically(480);
        let (sim_c, pap_c) = (COLORS[0], COLORS[4]);
        for (title, unit, rows, panel) in [("Position error", "mm", pos, top), ("Orientation error", "°", ori, bottom)]
        {
            let (area, side) = panel.split_horizontally(1120);
            let n = rows.len() as f64;
            let top_v = rows
                .iter()
                .flat_map(|(_, (m, _, hi), p)| [*m, *hi, p.unwrap_or(0.0)])
                .filter(|v| v.is_finite())
                .fold(1.0f64, f64::max)
                * 1.08;
            let mut chart = ChartBuilder::on(&area)
                .caption(format!("{title} at the end of the approach ({unit})"), ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(130)
                .y_label_area_size(65)
                .build_cartesian_2d(0.0..n, 0.0..top_v)
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .y_desc(format!("mean error, {unit}"))
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(err)?;
            for (i, (name, (m, lo, hi), paper)) in rows.iter().enumerate() {
                let x = i as f64;
                if m.is_finite() {
                    chart
                        .draw_series(std::iter::once(Rectangle::new([(x + 0.1, 0.0), (x + 0.48, *m)], sim_c.filled())))
                        .map_err(err)?;
                    let xc = x + 0.29;
                    chart
                        .draw_series([
                            PathElement::new(vec![(xc, *lo), (xc, *hi)], BLACK.stroke_width(2)),
                            PathElement::new(vec![(xc - 0.06, *lo), (xc + 0.06, *lo)], BLACK.stroke_width(2)),
                            PathElement::new(vec![(xc - 0.06, *hi), (xc + 0.06, *hi)], BLACK.stroke_width(2)),
                        ])
                        .map_err(err)?;
                }
                if let Some(p) = paper {
                    chart
                        .draw_series(std::iter::once(Rectangle::new([(x + 0.52, 0.0), (x + 0.9, *p)], pap_c.filled())))
                        .map_err(err)?;
                }
                // Method names, turned, in the label area under their bars (backend pixels).
                let (px, py) = chart.backend_coord(&(x + 0.42, 0.0));
                let style = ("sans-serif", 13).into_font().transform(FontTransform::Rotate90);
                root.draw(&Text::new(name.clone(), (px, py + 6), style)).map_err(err)?;
            }
            legend(
                &side,
                &[
                    ("simulation: mean over objects;".to_string(), sim_c),
                    ("  whisker: lowest to highest".to_string(), WHITE),
                    ("  per-object mean".to_string(), WHITE),
                    ("paper (real robot), mean".to_string(), pap_c),
                ],
            )?;
        }
        root.present().map_err(err)?;
    }
    crate::files::commit(&tmp, path)
}

/// One curve: its name and (x, mean, interval low, interval high) points.
pub type Series = (String, Vec<(f64, f64, f64, f64)>);

/// Draws curves with interval whiskers over a logarithmic x axis to `path` (PNG, written
/// atomically), the legend beside the plot.
pub fn curve(title: &str, x_desc: &str, y_desc: &str, series: &[Series], path: &Path) -> Result<()> {
    register_font();
    let tmp = crate::files::temp_sibling(path);
    {
        let root = BitMapBackend::new(&tmp, (1100, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (area, side) = root.split_horizontally(820);
        let pts = series.iter().flat_map(|(_, p)| p.iter()).filter(|p| p.0 > 0.0 && p.1.is_finite());
        let (mut x0, mut x1, mut y1) = (f64::INFINITY, 0.0f64, 1.0f64);
        for p in pts {
            x0 = x0.min(p.0);
            x1 = x1.max(p.0);
            y1 = y1.max(if p.3.is_finite() { p.3 } else { p.1 });
        }
        if !x0.is_finite() {
            (x0, x1) = (1.0, 10.0);
        }
        // Ticks at the levels themselves (log scale: 10, 25, 50, 100 …), not at 1–9 × 10^k.
        let mut ticks: Vec<f64> =
            series.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)).filter(|x| *x > 0.0 && x.is_finite()).collect();
        ticks.sort_by(f64::total_cmp);
        ticks.dedup();
        let mut chart = ChartBuilder::on(&area)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((x0 / 1.3..x1 * 1.3).log_scale().with_key_points(ticks), 0.0..y1 * 1.08)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .x_label_formatter(&|x| format!("{x}"))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        let mut items = Vec::new();
        for (k, (name, p)) in series.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            // Each series a little to the side (2 % in x, on the log axis) so that the intervals
            // of series at one level do not hide one another.
            let dodge = 1.0 + 0.02 * (k as f64 - (series.len() as f64 - 1.0) / 2.0);
            let p: Vec<(f64, f64, f64, f64)> = p
                .iter()
                .filter(|p| p.0 > 0.0 && p.1.is_finite())
                .map(|&(x, m, lo, hi)| (x * dodge, m, lo, hi))
                .collect();
            let line: Vec<(f64, f64)> = p.iter().map(|q| (q.0, q.1)).collect();
            chart.draw_series(std::iter::once(PathElement::new(line, color.stroke_width(2)))).map_err(err)?;
            chart.draw_series(p.iter().map(|q| Circle::new((q.0, q.1), 4, color.filled()))).map_err(err)?;
            chart
                .draw_series(
                    p.iter()
                        .filter(|q| q.2.is_finite() && q.3.is_finite())
                        .map(|q| PathElement::new(vec![(q.0, q.2), (q.0, q.3)], color.stroke_width(2))),
                )
                .map_err(err)?;
            items.push((name.clone(), color));
        }
        items.push(("bars: 95 % bootstrap interval".to_string(), WHITE));
        legend(&side, &items)?;
        root.present().map_err(err)?;
    }
    crate::files::commit(&tmp, path)
}

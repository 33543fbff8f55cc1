//! The Table II figure: success per task and method, simulation above, the paper below
//! (plotters, bitmap backend, with the DejaVu Sans font shipped in `assets/fonts/`).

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

/// Draws the grouped bar chart of `sim` above `paper` over `tasks` to `path` (PNG, written
/// atomically).
pub fn success_bars(tasks: &[String], sim: &[Bars], paper: &[Bars], path: &Path) -> Result<()> {
    register_font();
    // The bitmap backend picks the format from the extension; the temporary file keeps ".png".
    let tmp = crate::files::temp_sibling(path);
    {
        let root = BitMapBackend::new(&tmp, (1200, 800)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, bottom) = root.split_vertically(400);
        let panels: [(&str, &[Bars], _); 2] =
            [("Simulation (this harness)", sim, top), ("Paper (Johns, ICRA 2021, real robot)", paper, bottom)];
        for (title, rows, area) in panels {
            let nt = tasks.len() as f64;
            let mut chart = ChartBuilder::on(&area)
                .caption(title, ("sans-serif", 22))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..nt, 0.0..140.0)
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
                chart
                    .draw_series(std::iter::once(Text::new(
                        t.clone(),
                        (i as f64 + 0.3, -2.0),
                        ("sans-serif", 15).into_font(),
                    )))
                    .map_err(err)?;
            }
            let nm = rows.len().max(1) as f64;
            let w = 0.8 / nm;
            for (k, (name, success, average)) in rows.iter().enumerate() {
                let color = COLORS[k % COLORS.len()];
                let bars = tasks.iter().enumerate().filter_map(|(i, t)| {
                    let v = *success.get(t)?;
                    if v.is_nan() {
                        return None;
                    }
                    let x0 = i as f64 + 0.1 + k as f64 * w;
                    Some(Rectangle::new([(x0, 0.0), (x0 + w * 0.9, v.max(0.6))], color.filled()))
                });
                chart
                    .draw_series(bars)
                    .map_err(err)?
                    .label(format!("{name} (avg {average:.1} %)"))
                    .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    crate::files::commit(&tmp, path)
}

//! Line charts over a step axis with a left and an optional right axis (the learning
//! curve): axes with ticks and labels, a legend of the series, points that are not finite
//! left out (the line breaks there).

use plotters::prelude::*;

use super::font::FAMILY;
use super::{Canvas, RenderError, Rgb};

/// One curve.
#[derive(Clone, Debug, PartialEq)]
pub struct ChartSeries {
    /// Legend text.
    pub name: String,
    /// Colour.
    pub colour: Rgb,
    /// `(x, y)`; a non-finite y breaks the line.
    pub points: Vec<(f64, f64)>,
    /// On the right axis instead of the left.
    pub right_axis: bool,
    /// A dot at every point.
    pub markers: bool,
}

/// A chart: title, axis labels and ranges, curves.
#[derive(Clone, Debug, PartialEq)]
pub struct LineChart {
    /// Title.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Range of the x axis.
    pub x_range: [f64; 2],
    /// Label of the left axis.
    pub y_label: String,
    /// Range of the left axis.
    pub y_range: [f64; 2],
    /// Label and range of the right axis, if any series uses it.
    pub right: Option<(String, [f64; 2])>,
    /// Curves.
    pub series: Vec<ChartSeries>,
}

fn err(e: impl std::fmt::Display) -> RenderError {
    RenderError::Draw {
        message: e.to_string(),
    }
}

/// A range that plotters can draw: finite, non-empty.
fn usable(r: [f64; 2]) -> std::ops::Range<f64> {
    let (a, b) = (r[0], r[1]);
    if a.is_finite() && b.is_finite() && b > a {
        a..b
    } else if a.is_finite() {
        a - 0.5..a + 0.5
    } else {
        0.0..1.0
    }
}

/// The finite stretches of a series.
fn pieces(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() {
            out.last_mut().expect("never empty").push((x, y));
        } else if !out.last().expect("never empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|p| !p.is_empty());
    out
}

/// A tick label in the shortest of the usual forms: `10000`, `0.9`, `-0.125` (plotters'
/// default prints `10000.0`).
fn tick_text(x: &f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{}", *x as i64)
    } else {
        let s = format!("{x:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

/// Draws `chart` into a `width`×`height` RGB canvas.
pub fn line_chart_png(
    chart: &LineChart,
    width: usize,
    height: usize,
) -> Result<Canvas, RenderError> {
    if !super::font::ensure() {
        return Err(RenderError::Font);
    }
    let (w, h) = (width.clamp(64, 8192), height.clamp(64, 8192));
    let mut canvas = Canvas::new(w, h, [255, 255, 255]);
    {
        let root = BitMapBackend::with_buffer(&mut canvas.pixels, (w as u32, h as u32))
            .into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut builder = ChartBuilder::on(&root);
        builder
            .caption(&chart.title, (FAMILY, 18))
            .margin(10)
            .x_label_area_size(44)
            .y_label_area_size(60);
        if chart.right.is_some() {
            builder.right_y_label_area_size(60);
        }
        let mut c = builder
            .build_cartesian_2d(usable(chart.x_range), usable(chart.y_range))
            .map_err(err)?
            .set_secondary_coord(
                usable(chart.x_range),
                usable(chart.right.as_ref().map_or([0.0, 1.0], |r| r.1)),
            );
        c.configure_mesh()
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(215, 215, 215))
            .x_desc(chart.x_label.as_str())
            .y_desc(chart.y_label.as_str())
            .x_label_formatter(&tick_text)
            .y_label_formatter(&tick_text)
            .label_style((FAMILY, 12))
            .axis_desc_style((FAMILY, 13))
            .draw()
            .map_err(err)?;
        if let Some((label, _)) = &chart.right {
            c.configure_secondary_axes()
                .y_desc(label.as_str())
                .y_label_formatter(&tick_text)
                .label_style((FAMILY, 12))
                .axis_desc_style((FAMILY, 13))
                .draw()
                .map_err(err)?;
        }
        for s in &chart.series {
            let colour = RGBColor(s.colour[0], s.colour[1], s.colour[2]);
            let style = colour.stroke_width(2);
            let mut first = true;
            for piece in pieces(&s.points) {
                let line = PathElement::new(piece.clone(), style);
                let dots = piece
                    .iter()
                    .filter(|_| s.markers)
                    .map(|&p| Circle::new(p, 3, colour.filled()))
                    .collect::<Vec<_>>();
                let legend =
                    move |(x, y): (i32, i32)| PathElement::new(vec![(x, y), (x + 20, y)], style);
                // One legend entry per series: on its first stretch only.
                if s.right_axis {
                    let a = c
                        .draw_secondary_series(std::iter::once(line))
                        .map_err(err)?;
                    if first {
                        a.label(s.name.as_str()).legend(legend);
                    }
                    c.draw_secondary_series(dots).map_err(err)?;
                } else {
                    let a = c.draw_series(std::iter::once(line)).map_err(err)?;
                    if first {
                        a.label(s.name.as_str()).legend(legend);
                    }
                    c.draw_series(dots).map_err(err)?;
                }
                first = false;
            }
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 13))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(canvas)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_break_at_non_finite_points() {
        let p = pieces(&[(0.0, 1.0), (1.0, f64::NAN), (2.0, 2.0), (3.0, 3.0)]);
        assert_eq!(p, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
        assert_eq!(usable([1.0, 1.0]), 0.5..1.5);
        assert_eq!(usable([f64::NAN, 1.0]), 0.0..1.0);
    }
}

//! The learning curve as CSV text and as a picture (no I/O: the caller writes the bytes).

use super::CurvePoint;
use hclbf::render::{Canvas, ChartSeries, LineChart, RenderError, line_chart_png};

/// CSV header of [`curve_csv`].
pub const CURVE_HEADER: &str =
    "step,episodes,train_return,eval_success,eval_return,temperature,critic_loss";

/// The curve as CSV (NaN written as an empty field, e.g. before the first episode ends).
pub fn curve_csv(curve: &[CurvePoint]) -> String {
    let f = |x: f64| {
        if x.is_finite() {
            format!("{x}")
        } else {
            String::new()
        }
    };
    let mut s = String::from(CURVE_HEADER);
    s.push('\n');
    for p in curve {
        s += &format!(
            "{},{},{},{},{},{},{}\n",
            p.step,
            p.episodes,
            f(p.train_return),
            f(p.eval_success),
            f(p.eval_return),
            f(p.temperature),
            f(p.critic_loss)
        );
    }
    s
}

/// Colour of the evaluation success rate (left axis, 0 to 1).
pub const SUCCESS_COLOUR: [u8; 3] = [0, 140, 60];
/// Colour of the evaluation return (right axis, its own range).
pub const RETURN_COLOUR: [u8; 3] = [40, 80, 200];

/// A `width`×`height` chart over environment steps: the evaluation success rate (green
/// dots and line, left axis 0 to 1) and the mean evaluation return (blue, right axis from
/// its minimum to its maximum), with axes, ticks and a legend.
pub fn curve_picture(
    curve: &[CurvePoint],
    width: usize,
    height: usize,
) -> Result<Canvas, RenderError> {
    let xmax = curve.last().map_or(1, |p| p.step.max(1)) as f64;
    let finite = curve
        .iter()
        .map(|p| p.eval_return)
        .filter(|r| r.is_finite());
    let lo = finite.clone().fold(f64::INFINITY, f64::min);
    let hi = finite.fold(f64::NEG_INFINITY, f64::max);
    // An empty or constant return still gets a drawable axis around its value.
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else if lo.is_finite() {
        (lo - 1.0, lo + 1.0)
    } else {
        (0.0, 1.0)
    };
    let chart = LineChart {
        title: "SAC on the virtual cube: evaluation over training".to_owned(),
        x_label: "environment steps".to_owned(),
        x_range: [0.0, xmax],
        y_label: "evaluation success rate".to_owned(),
        y_range: [0.0, 1.0],
        right: Some(("mean evaluation return".to_owned(), [lo, hi])),
        series: vec![
            ChartSeries {
                name: "success rate (left axis)".to_owned(),
                colour: SUCCESS_COLOUR,
                points: curve
                    .iter()
                    .map(|p| (p.step as f64, p.eval_success))
                    .collect(),
                right_axis: false,
                markers: true,
            },
            ChartSeries {
                name: "mean return (right axis)".to_owned(),
                colour: RETURN_COLOUR,
                points: curve
                    .iter()
                    .map(|p| (p.step as f64, p.eval_return))
                    .collect(),
                right_axis: true,
                markers: false,
            },
        ],
    };
    line_chart_png(&chart, width, height)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_rows_and_picture_size() {
        let p = CurvePoint {
            step: 10,
            episodes: 1,
            train_return: f64::NAN,
            eval_success: 0.5,
            eval_return: -3.0,
            temperature: 1.0,
            critic_loss: 0.25,
        };
        let s = curve_csv(&[p, CurvePoint { step: 20, ..p }]);
        let lines: Vec<_> = s.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[1], "10,1,,0.5,-3,1,0.25");
        let pic = curve_picture(&[p, CurvePoint { step: 20, ..p }], 200, 100).unwrap();
        assert_eq!((pic.width, pic.height, pic.pixels.len()), (200, 100, 60000));
        assert!(pic.pixels.chunks(3).any(|px| px == SUCCESS_COLOUR));
    }
}

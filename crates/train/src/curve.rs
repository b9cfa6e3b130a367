//! The learning curve as CSV text and as a picture (no I/O: the caller writes the bytes).

use super::CurvePoint;
use crate::TrainError;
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

/// The curve back from the CSV text of [`curve_csv`] (an empty field is NaN), so that its
/// picture can be drawn again without training (`hclbf train-policy --redraw`).
pub fn curve_from_csv(text: &str) -> Result<Vec<CurvePoint>, TrainError> {
    let bad = |line: usize, reason: String| TrainError::CurveCsv { line, reason };
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim_end() == CURVE_HEADER => {}
        _ => {
            return Err(bad(1, format!("the header must be `{CURVE_HEADER}`")));
        }
    }
    let mut out = Vec::new();
    for (i, row) in lines {
        let line = i + 1;
        if row.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = row.trim_end().split(',').collect();
        if fields.len() != 7 {
            return Err(bad(
                line,
                format!("{} fields, the header has 7", fields.len()),
            ));
        }
        let count = |k: usize, name: &str| {
            fields[k]
                .parse::<usize>()
                .map_err(|_| bad(line, format!("`{name}` is `{}`, not a count", fields[k])))
        };
        let real = |k: usize, name: &str| {
            if fields[k].is_empty() {
                return Ok(f64::NAN);
            }
            match fields[k].parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(bad(
                    line,
                    format!(
                        "`{name}` is `{}`, not a finite number (or empty)",
                        fields[k]
                    ),
                )),
            }
        };
        out.push(CurvePoint {
            step: count(0, "step")?,
            episodes: count(1, "episodes")?,
            train_return: real(2, "train_return")?,
            eval_success: real(3, "eval_success")?,
            eval_return: real(4, "eval_return")?,
            temperature: real(5, "temperature")?,
            critic_loss: real(6, "critic_loss")?,
        });
    }
    Ok(out)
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

    #[test]
    fn the_csv_reads_back_to_the_same_curve() {
        let p = CurvePoint {
            step: 2000,
            episodes: 6,
            train_return: -154.3363456982714,
            eval_success: 0.0,
            eval_return: -129.7843477265031,
            temperature: 1.0,
            critic_loss: f64::NAN,
        };
        let q = CurvePoint {
            step: 4000,
            episodes: 13,
            critic_loss: 0.002717843744903803,
            ..p
        };
        let back = curve_from_csv(&curve_csv(&[p, q])).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(curve_csv(&back), curve_csv(&[p, q]));
        assert!(back[0].critic_loss.is_nan());
        for (text, line) in [
            ("step,x\n", 1),
            (&format!("{CURVE_HEADER}\n1,2,3\n") as &str, 2),
            (
                &format!("{CURVE_HEADER}\n1,2,3,4,5,6,7\n-1,2,3,4,5,6,7\n"),
                3,
            ),
            (&format!("{CURVE_HEADER}\n1,2,3,inf,5,6,7\n"), 2),
        ] {
            match curve_from_csv(text) {
                Err(TrainError::CurveCsv { line: l, .. }) => assert_eq!(l, line, "{text}"),
                other => panic!("{text}: {other:?}"),
            }
        }
    }
}

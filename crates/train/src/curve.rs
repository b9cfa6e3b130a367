//! The learning curve as CSV text and as a picture (no I/O: the caller writes the bytes).

use super::CurvePoint;
use hclbf::render::Canvas;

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
/// Colour of the evaluation return (scaled to its own range).
pub const RETURN_COLOUR: [u8; 3] = [40, 80, 200];

/// A `width`×`height` plot: success rate (green, 0 at the bottom, 1 at the top, grey lines
/// at quarters) and mean evaluation return (blue, scaled from its minimum to its maximum)
/// over environment steps.
pub fn curve_picture(curve: &[CurvePoint], width: usize, height: usize) -> Canvas {
    let mut c = Canvas::new(width, height, [255, 255, 255]);
    let m = 30.0;
    let (w, h) = (width as f64 - 2.0 * m, height as f64 - 2.0 * m);
    for q in 0..=4 {
        let y = m + h * (1.0 - q as f64 / 4.0);
        c.line([m, y], [m + w, y], 1.0, [210, 210, 210]);
    }
    c.line([m, m], [m, m + h], 1.0, [0, 0, 0]);
    c.line([m, m + h], [m + w, m + h], 1.0, [0, 0, 0]);
    let Some(last) = curve.last() else {
        return c;
    };
    let xmax = last.step.max(1) as f64;
    let px = |s: usize| m + w * s as f64 / xmax;
    let py = |t: f64| m + h * (1.0 - t.clamp(0.0, 1.0));
    let finite: Vec<f64> = curve
        .iter()
        .map(|p| p.eval_return)
        .filter(|r| r.is_finite())
        .collect();
    let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = if hi > lo { hi - lo } else { 1.0 };
    for pair in curve.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        if a.eval_return.is_finite() && b.eval_return.is_finite() {
            c.line(
                [px(a.step), py((a.eval_return - lo) / span)],
                [px(b.step), py((b.eval_return - lo) / span)],
                2.0,
                RETURN_COLOUR,
            );
        }
        c.line(
            [px(a.step), py(a.eval_success)],
            [px(b.step), py(b.eval_success)],
            2.0,
            SUCCESS_COLOUR,
        );
    }
    for p in curve {
        c.disc([px(p.step), py(p.eval_success)], 3.0, SUCCESS_COLOUR);
    }
    c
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
        let pic = curve_picture(&[p, CurvePoint { step: 20, ..p }], 200, 100);
        assert_eq!((pic.width, pic.height, pic.pixels.len()), (200, 100, 60000));
        assert!(pic.pixels.chunks(3).any(|px| px == SUCCESS_COLOUR));
    }
}

//! Pictures of fields and trajectories, drawn into an in-memory [`Canvas`] (no I/O; the
//! encoders in `io` write PNG or SVG).

mod canvas;

pub use canvas::{Canvas, Rgb, viridis};

use crate::field::Field;
use crate::grid::CellKind;

/// Colour of goal cells (green, as in the paper's figures).
pub const GOAL: Rgb = [40, 190, 70];
/// Colour of unsafe cells (red, as in the paper's figures).
pub const UNSAFE: Rgb = [205, 35, 35];
/// Colour of descent arrows.
pub const ARROW: Rgb = [255, 255, 255];
/// Colour of trajectories.
pub const PATH: Rgb = [255, 140, 0];
/// Colour of counterexample marks.
pub const MARK: Rgb = [255, 0, 255];

/// What the heat map shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Shade {
    /// V itself, 0 (goal) to 1 (unsafe).
    #[default]
    Value,
    /// log W = log(1 − V), scaled to its range over the free cells: shows the ordering far
    /// from the goal, where V is within rounding of 1.
    LogW,
}

/// Trajectories and marked points drawn over the field.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overlay {
    /// Polylines in world coordinates.
    pub paths: Vec<Vec<[f64; 2]>>,
    /// Points to mark with a cross (counterexamples).
    pub marks: Vec<[f64; 2]>,
    /// Start points, drawn as discs.
    pub starts: Vec<[f64; 2]>,
}

/// Drawing options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PictureOptions {
    /// Longest side of the picture in pixels (the cell size in pixels follows).
    pub size: usize,
    /// Number of descent arrows along the longer side.
    pub arrows: usize,
    /// Heat-map quantity.
    pub shade: Shade,
}

impl Default for PictureOptions {
    fn default() -> Self {
        PictureOptions {
            size: 800,
            arrows: 24,
            shade: Shade::Value,
        }
    }
}

/// Heat map of the field, goal and unsafe cells, descent arrows (−∇V) and the overlay.
pub fn draw_field(field: &Field, overlay: &Overlay, opts: &PictureOptions) -> Canvas {
    let grid = field.grid();
    let [nx, ny] = grid.shape();
    let ppc = (opts.size / nx.max(ny)).max(1);
    let (w, h) = (nx * ppc, ny * ppc);
    let mut canvas = Canvas::new(w, h, [0, 0, 0]);
    let kinds = field.kinds();
    let shade: Vec<f64> = match opts.shade {
        Shade::Value => field.values().to_vec(),
        Shade::LogW => {
            let lw = field.log_w();
            let lo = lw
                .iter()
                .zip(kinds)
                .filter(|(v, k)| **k == CellKind::Free && v.is_finite())
                .map(|(v, _)| *v)
                .fold(0.0f64, f64::min);
            lw.iter()
                .map(|&v| if lo < 0.0 { v / lo } else { 0.0 })
                .collect()
        }
    };
    for j in 0..ny {
        for i in 0..nx {
            let idx = j * nx + i;
            let c = match kinds[idx] {
                CellKind::Goal => GOAL,
                CellKind::Unsafe => UNSAFE,
                CellKind::Free => viridis(shade[idx]),
            };
            let (x0, y0) = ((i * ppc) as i64, ((ny - 1 - j) * ppc) as i64);
            canvas.fill(x0, y0, x0 + ppc as i64, y0 + ppc as i64, c);
        }
    }
    let o = grid.origin();
    let cell = grid.cell();
    let to_px = |p: [f64; 2]| -> [f64; 2] {
        [
            (p[0] - o[0]) / cell * ppc as f64,
            h as f64 - (p[1] - o[1]) / cell * ppc as f64,
        ]
    };
    let spacing = (w.max(h) as f64 / opts.arrows.max(1) as f64).max(4.0);
    let mut py = spacing / 2.0;
    while py < h as f64 {
        let mut px = spacing / 2.0;
        while px < w as f64 {
            let p = [
                o[0] + px / ppc as f64 * cell,
                o[1] + (h as f64 - py) / ppc as f64 * cell,
            ];
            if field.kind_at(p) == CellKind::Free {
                let d = field.direction(p);
                let len = 0.4 * spacing;
                let a = [px - d[0] * len, py + d[1] * len];
                let b = [px + d[0] * len, py - d[1] * len];
                if d != [0.0, 0.0] {
                    canvas.arrow(a, b, 0.35 * len, ARROW);
                }
            }
            px += spacing;
        }
        py += spacing;
    }
    for path in &overlay.paths {
        for seg in path.windows(2) {
            canvas.line(to_px(seg[0]), to_px(seg[1]), 2.0, PATH);
        }
    }
    for &s in &overlay.starts {
        canvas.disc(to_px(s), 4.0, PATH);
    }
    for &m in &overlay.marks {
        canvas.cross(to_px(m), 6.0, MARK);
    }
    canvas
}

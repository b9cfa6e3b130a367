//! An RGB raster: what the bitmap pictures are drawn into and the PNG encoder reads.

/// An RGB colour.
pub type Rgb = [u8; 3];

/// An RGB image, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Canvas {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major RGB bytes, `3 * width * height`.
    pub pixels: Vec<u8>,
}

impl Canvas {
    /// A canvas filled with `background`.
    pub fn new(width: usize, height: usize, background: Rgb) -> Canvas {
        let mut pixels = Vec::with_capacity(3 * width * height);
        for _ in 0..width * height {
            pixels.extend_from_slice(&background);
        }
        Canvas {
            width,
            height,
            pixels,
        }
    }
}

/// A perceptually ordered colour map (a compact approximation of viridis) for `t` in [0, 1].
pub fn viridis(t: f64) -> Rgb {
    const STOPS: [Rgb; 6] = [
        [68, 1, 84],
        [65, 68, 135],
        [42, 120, 142],
        [34, 168, 132],
        [122, 209, 81],
        [253, 231, 37],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    [
        mix(STOPS[k][0], STOPS[k + 1][0]),
        mix(STOPS[k][1], STOPS[k + 1][1]),
        mix(STOPS[k][2], STOPS[k + 1][2]),
    ]
}

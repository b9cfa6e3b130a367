//! A small RGB raster with the few primitives the pictures need.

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

    /// Sets one pixel; coordinates outside the canvas are ignored.
    pub fn put(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let k = 3 * (y as usize * self.width + x as usize);
            self.pixels[k..k + 3].copy_from_slice(&c);
        }
    }

    /// Fills the rectangle `[x0, x1) × [y0, y1)`.
    pub fn fill(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        for y in y0.max(0)..y1.min(self.height as i64) {
            for x in x0.max(0)..x1.min(self.width as i64) {
                self.put(x, y, c);
            }
        }
    }

    /// A line of the given width (pixels) between two points.
    pub fn line(&mut self, a: [f64; 2], b: [f64; 2], width: f64, c: Rgb) {
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let steps = (2.0 * len).ceil().max(1.0) as usize;
        let r = (width / 2.0).max(0.5);
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            self.disc(p, r, c);
        }
    }

    /// A filled disc.
    pub fn disc(&mut self, p: [f64; 2], r: f64, c: Rgb) {
        let (x0, x1) = ((p[0] - r).floor() as i64, (p[0] + r).ceil() as i64);
        let (y0, y1) = ((p[1] - r).floor() as i64, (p[1] + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f64 + 0.5 - p[0], y as f64 + 0.5 - p[1]);
                if dx * dx + dy * dy <= r * r {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// An arrow from `a` to `b` with a head of length `head`.
    pub fn arrow(&mut self, a: [f64; 2], b: [f64; 2], head: f64, c: Rgb) {
        self.line(a, b, 1.0, c);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let n = dx.hypot(dy);
        if n == 0.0 {
            return;
        }
        let (ux, uy) = (dx / n, dy / n);
        for s in [-1.0, 1.0] {
            // Head wings at ±30° from the shaft.
            let (cs, sn) = (0.866, 0.5 * s);
            let wx = -(ux * cs - uy * sn);
            let wy = -(uy * cs + ux * sn);
            self.line(b, [b[0] + head * wx, b[1] + head * wy], 1.0, c);
        }
    }

    /// A cross marking a point (counterexamples).
    pub fn cross(&mut self, p: [f64; 2], r: f64, c: Rgb) {
        self.line([p[0] - r, p[1] - r], [p[0] + r, p[1] + r], 2.0, c);
        self.line([p[0] - r, p[1] + r], [p[0] + r, p[1] - r], 2.0, c);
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

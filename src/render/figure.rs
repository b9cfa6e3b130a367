//! A figure of fields drawn with plotters on any backend: one panel per phase (axes in
//! metres, ticks at the workspace bounds), a shared colour bar and a legend of what is
//! actually drawn. The same code draws the PNG (bitmap) and the vector SVG, so the two
//! formats show the same thing.

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::contour::level_segments;
use super::font::FAMILY;
use super::{
    ARROW, Figure, GOAL, INACTIVE_REGION, LEVEL, Layout, MARK, Panel, PictureOptions, PlotArea,
    REGION_APPEARING, RegionState, RenderError, Rgb, Shade, UNSAFE, viridis,
};
use crate::field::Field;
use crate::grid::CellKind;

/// Colour steps of the heat map and the colour bar: a stepped map keeps the SVG small
/// (runs of equal colour are one rectangle) and 64 steps are finer than the eye tells.
const COLOUR_STEPS: f64 = 64.0;
/// V above which a free cell counts as flat for [`Shade::Auto`] (the top 1 % of the map).
const FLAT_V: f64 = 0.99;
/// Share of flat free cells above which [`Shade::Auto`] shows log W: a quarter of the
/// workspace in one colour already hides where the field leads.
const FLAT_SHARE: f64 = 0.25;

const TITLE_H: u32 = 40;
const PANEL_TITLE_H: u32 = 24;
const Y_LABELS: u32 = 64;
const X_LABELS: u32 = 46;
const MARGIN_TOP: u32 = 6;
const MARGIN_RIGHT: u32 = 14;
const GAP: u32 = 12;
const SIDE_W: u32 = 300;
const BAR_H: u32 = 240;
const LEGEND_ROW: u32 = 22;

/// What the colours of the free cells mean, decided once for the whole figure.
#[derive(Clone, Debug)]
pub(crate) struct Scale {
    /// `true`: log W, else V.
    log_w: bool,
    /// The quantity's range on the colour bar: `[lo, hi]`.
    lo: f64,
    hi: f64,
    /// The sentence on the picture that states the choice.
    label: String,
}

impl Scale {
    /// Colour-map position of a free cell, 0 (near the goal) to 1 (far), quantised.
    fn t(&self, v: f64, log_w: f64) -> f64 {
        let t = if self.log_w {
            // log W in [lo, 0]: 0 at the goal, lo far from it.
            if log_w.is_finite() && self.lo < 0.0 {
                log_w / self.lo
            } else {
                1.0
            }
        } else {
            v
        };
        quantise(t)
    }
}

fn quantise(t: f64) -> f64 {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        1.0
    };
    (((t * COLOUR_STEPS).floor()).min(COLOUR_STEPS - 1.0) + 0.5) / COLOUR_STEPS
}

/// The scale of a figure: the shade asked for, or for [`Shade::Auto`] log W when more than
/// a quarter of the free cells have V > 0.99 (V is flat there and would show one colour).
pub(crate) fn scale(panels: &[Panel<'_>], shade: Shade) -> Scale {
    let mut free = 0usize;
    let mut flat = 0usize;
    let mut lo = 0.0f64;
    for p in panels {
        let (kinds, v, lw) = (p.field.kinds(), p.field.values(), p.field.log_w());
        for i in 0..kinds.len() {
            if kinds[i] == CellKind::Free {
                free += 1;
                if v[i] > FLAT_V {
                    flat += 1;
                }
                if lw[i].is_finite() {
                    lo = lo.min(lw[i]);
                }
            }
        }
    }
    let pct = if free > 0 {
        100.0 * flat as f64 / free as f64
    } else {
        0.0
    };
    let log_w = match shade {
        Shade::Value => false,
        Shade::LogW => true,
        Shade::Auto => flat as f64 > FLAT_SHARE * free as f64,
    };
    let why = match shade {
        Shade::Auto => format!(" (auto: V > {FLAT_V} on {pct:.0} % of free cells)"),
        _ => String::new(),
    };
    if log_w {
        Scale {
            log_w,
            // Down to a whole number, for round ticks on the colour bar.
            lo: if lo < 0.0 { lo.floor() } else { -1.0 },
            hi: 0.0,
            label: format!("colour: log W = log(1 - V){why}"),
        }
    } else {
        Scale {
            log_w,
            lo: 0.0,
            hi: 1.0,
            label: format!("colour: V{why}"),
        }
    }
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

fn err(e: impl std::fmt::Display) -> RenderError {
    RenderError::Draw {
        message: e.to_string(),
    }
}

/// Pixel geometry of a figure, fixed before a backend is made.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Geometry {
    pub width: u32,
    pub height: u32,
    cols: u32,
    panel_w: u32,
    panel_h: u32,
    top: u32,
}

fn extent(field: &Field) -> [f64; 2] {
    let g = field.grid();
    let [nx, ny] = g.shape();
    [nx as f64 * g.cell(), ny as f64 * g.cell()]
}

/// The legend rows of a figure, in order: `(kind, text)`.
fn legend_rows(fig: &Figure<'_>) -> Vec<(LegendKey, String)> {
    let mut rows = vec![
        (LegendKey::Patch(GOAL), "goal cells (V = 0)".to_owned()),
        (LegendKey::Patch(UNSAFE), "unsafe cells (V = 1)".to_owned()),
    ];
    let any = |f: &dyn Fn(&Panel<'_>) -> bool| fig.panels.iter().any(f);
    if any(&|p| p.regions.iter().any(|r| r.state == RegionState::Appearing)) {
        rows.push((
            LegendKey::Outline(REGION_APPEARING, 3),
            "appearing region (label: its interval)".to_owned(),
        ));
    }
    if any(&|p| p.regions.iter().any(|r| r.state == RegionState::Inactive)) {
        rows.push((
            LegendKey::Outline(INACTIVE_REGION, 1),
            "region not in this phase's field".to_owned(),
        ));
    }
    if any(&|p| p.level.is_some()) {
        rows.push((
            LegendKey::Line(LEVEL, 2),
            "certified set boundary V = c".to_owned(),
        ));
    }
    rows.push((LegendKey::Arrow, "descent direction -grad V".to_owned()));
    if any(&|p| !p.starts.is_empty() || p.paths.iter().any(|q| q.start_marker)) {
        rows.push((LegendKey::Start, "start".to_owned()));
    }
    for (k, s) in fig.series.iter().enumerate() {
        if any(&|p| p.paths.iter().any(|q| q.series == k)) {
            rows.push((LegendKey::Line(s.colour, 2), s.name.clone()));
        }
    }
    if any(&|p| p.paths.iter().any(|q| q.end_marker)) {
        rows.push((LegendKey::End, "end of a run".to_owned()));
    }
    let marks: usize = fig.panels.iter().map(|p| p.marks.len()).sum();
    if marks > 0 {
        rows.push((LegendKey::Mark, format!("unsafe entry ({marks})")));
    }
    rows
}

#[derive(Clone, Copy, Debug)]
enum LegendKey {
    Patch(Rgb),
    Outline(Rgb, u32),
    Line(Rgb, u32),
    Arrow,
    Start,
    End,
    Mark,
}

/// The figure's pixel geometry: panels of the first panel's workspace aspect in up to three
/// columns, a side column for the colour bar and the legend.
pub(crate) fn geometry(fig: &Figure<'_>, opts: &PictureOptions) -> Geometry {
    let n = fig.panels.len().max(1) as u32;
    let cols = match n {
        1 => 1,
        2 | 4 => 2,
        _ => 3,
    };
    let rows = n.div_ceil(cols);
    let size = opts.size.clamp(64, 8192) as u32;
    let side = if n == 1 {
        size
    } else {
        (size * 2 / (cols + 1)).max(260)
    };
    let [ex, ey] = fig.panels.first().map_or([1.0, 1.0], |p| extent(p.field));
    let (plot_w, plot_h) = if ex >= ey {
        (side, ((side as f64 * ey / ex).round() as u32).max(16))
    } else {
        (((side as f64 * ex / ey).round() as u32).max(16), side)
    };
    let panel_w = Y_LABELS + plot_w + MARGIN_RIGHT;
    let panel_h = PANEL_TITLE_H + MARGIN_TOP + plot_h + X_LABELS;
    let top = if fig.title.is_empty() { 8 } else { TITLE_H };
    let legend_h = 30 + LEGEND_ROW * legend_rows(fig).len() as u32;
    let body_h = (rows * panel_h + (rows - 1) * GAP).max(BAR_H + 60 + legend_h);
    Geometry {
        width: cols * panel_w + (cols - 1) * GAP + SIDE_W,
        height: top + body_h + 8,
        cols,
        panel_w,
        panel_h,
        top,
    }
}

/// Draws `fig` on `root` (of the size [`geometry`] gave) and returns where each panel's
/// plot area is.
pub(crate) fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure<'_>,
    opts: &PictureOptions,
    geo: &Geometry,
) -> Result<Layout, RenderError> {
    root.fill(&WHITE).map_err(err)?;
    if !fig.title.is_empty() {
        root.draw_text(
            &fig.title,
            &(FAMILY, 22).into_font().color(&BLACK),
            (12, 10),
        )
        .map_err(err)?;
    }
    let scale = scale(&fig.panels, opts.shade);
    let mut areas = Vec::new();
    for (k, panel) in fig.panels.iter().enumerate() {
        let (col, row) = (k as u32 % geo.cols, k as u32 / geo.cols);
        let x = col * (geo.panel_w + GAP);
        let y = geo.top + row * (geo.panel_h + GAP);
        let area = root.clone().shrink((x, y), (geo.panel_w, geo.panel_h));
        areas.push(draw_panel(&area, panel, fig, &scale, opts, geo)?);
    }
    let side_x = geo.cols * geo.panel_w + (geo.cols - 1) * GAP;
    let side = root
        .clone()
        .shrink((side_x, geo.top), (SIDE_W, geo.height - geo.top));
    draw_colour_bar(&side, &scale)?;
    draw_legend(
        &side
            .clone()
            .shrink((0, BAR_H + 60), (SIDE_W, geo.height - geo.top - BAR_H - 60)),
        fig,
    )?;
    root.present().map_err(err)?;
    Ok(Layout {
        width: geo.width as usize,
        height: geo.height as usize,
        panels: areas,
    })
}

/// The pieces of a polyline inside the box `[x0, y0, x1, y1]` (Liang–Barsky per segment;
/// consecutive visible segments join into one piece).
pub(crate) fn clip_polyline(pts: &[(f64, f64)], b: [f64; 4]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open = false;
    for w in pts.windows(2) {
        let ((ax, ay), (bx, by)) = (w[0], w[1]);
        let (dx, dy) = (bx - ax, by - ay);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let mut visible = true;
        for (p, q) in [
            (-dx, ax - b[0]),
            (dx, b[2] - ax),
            (-dy, ay - b[1]),
            (dy, b[3] - ay),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    visible = false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        // A touch at one point (t0 == t1) draws nothing.
        if !visible || t0 >= t1 || !(t0.is_finite() && t1.is_finite()) {
            open = false;
            continue;
        }
        let a = (ax + t0 * dx, ay + t0 * dy);
        let e = (ax + t1 * dx, ay + t1 * dy);
        match out.last_mut() {
            Some(piece) if open && t0 == 0.0 => piece.push(e),
            _ => out.push(vec![a, e]),
        }
        // The next segment continues this piece only if this one reached its own end.
        open = t1 == 1.0;
    }
    out
}

/// A polyline cut where it turns back on itself, and without repeated points: the bitmap
/// backend strokes a wide polyline with miter joins and no miter limit, so a reversal
/// (a run bouncing off a wall: 0.75 → 0.95 → 0.75) draws a spike across the whole picture,
/// and a repeated point (a run held still) a join with no direction. Pieces meet at the
/// cut, so the drawing is the same line without the joins that turn by more than 90°.
/// `eps` is the distance under which two consecutive points are one (world units).
pub(crate) fn without_sharp_turns(piece: &[(f64, f64)], eps: f64) -> Vec<Vec<(f64, f64)>> {
    let mut pts: Vec<(f64, f64)> = Vec::with_capacity(piece.len());
    for &p in piece {
        match pts.last() {
            Some(&q) if (p.0 - q.0).hypot(p.1 - q.1) <= eps => {}
            _ => pts.push(p),
        }
    }
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (i, &p) in pts.iter().enumerate() {
        cur.push(p);
        if let (Some(&a), Some(&b)) = (i.checked_sub(1).and_then(|j| pts.get(j)), pts.get(i + 1)) {
            let (d1, d2) = ((p.0 - a.0, p.1 - a.1), (b.0 - p.0, b.1 - p.1));
            // A turn of more than 90° (the directions' dot product below zero).
            if d1.0 * d2.0 + d1.1 * d2.1 < 0.0 {
                out.push(std::mem::replace(&mut cur, vec![p]));
            }
        }
    }
    if cur.len() >= 2 {
        out.push(cur);
    }
    out
}

/// Tick positions along `[lo, hi]`: both bounds and the multiples of a 1-2-5 step
/// strictly inside, none closer than 0.4 step to a bound (their labels would collide).
pub(crate) fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return vec![lo];
    }
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(10.0 * mag);
    let mut out = vec![lo];
    let mut k = (lo / step).ceil();
    loop {
        let t = k * step;
        if t > hi - 0.4 * step {
            break;
        }
        if t >= lo + 0.4 * step {
            out.push(t);
        }
        k += 1.0;
    }
    out.push(hi);
    out
}

/// A linear axis with given ticks (plotters' own key-point wrapper has no formatter for
/// f64 axes); labels come from the caller's formatter.
#[derive(Clone)]
struct Ticked {
    inner: RangedCoordf64,
    ticks: Vec<f64>,
}

impl Ticked {
    fn new(r: std::ops::Range<f64>, ticks: Vec<f64>) -> Ticked {
        Ticked {
            inner: r.into(),
            ticks,
        }
    }
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(v, limit)
    }

    fn key_points<H: KeyPointHint>(&self, _hint: H) -> Vec<f64> {
        self.ticks.clone()
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

/// Decimals that print every tick exactly (to 1e-9), at most 6.
fn decimals(ticks: &[f64]) -> usize {
    (0..=6)
        .find(|&d| {
            let f = 10f64.powi(d as i32);
            ticks.iter().all(|t| ((t * f).round() / f - t).abs() < 1e-9)
        })
        .unwrap_or(6)
}

fn tick_label(v: f64, d: usize) -> String {
    // No "-0.00": a tick at zero prints as 0.
    let v = if v.abs() < 0.5 * 10f64.powi(-(d as i32)) {
        0.0
    } else {
        v
    };
    format!("{v:.d$}")
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel<'_>,
    fig: &Figure<'_>,
    scale: &Scale,
    opts: &PictureOptions,
    geo: &Geometry,
) -> Result<PlotArea, RenderError> {
    let field = panel.field;
    let grid = field.grid();
    let [nx, ny] = grid.shape();
    let h = grid.cell();
    let o = grid.origin();
    let (x0, y0) = (o[0], o[1]);
    let (x1, y1) = (o[0] + nx as f64 * h, o[1] + ny as f64 * h);
    area.draw_text(
        &panel.title,
        &(FAMILY, 15).into_font().color(&BLACK),
        (Y_LABELS as i32, 4),
    )
    .map_err(err)?;
    let body = area.clone().shrink(
        (0, PANEL_TITLE_H),
        (geo.panel_w, geo.panel_h - PANEL_TITLE_H),
    );
    let (xt, yt) = (ticks(x0, x1), ticks(y0, y1));
    let (dx, dy) = (decimals(&xt), decimals(&yt));
    let mut chart = ChartBuilder::on(&body)
        .margin_top(MARGIN_TOP)
        .margin_right(MARGIN_RIGHT)
        .margin_left(0)
        .margin_bottom(0)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(Ticked::new(x0..x1, xt), Ticked::new(y0..y1, yt))
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .x_label_formatter(&|v| tick_label(*v, dx))
        .y_label_formatter(&|v| tick_label(*v, dy))
        .label_style((FAMILY, 12))
        .axis_desc_style((FAMILY, 13))
        .draw()
        .map_err(err)?;

    // Heat map: one rectangle per run of equal colour along a row.
    let (kinds, v, lw) = (field.kinds(), field.values(), field.log_w());
    let colour = |i: usize| match kinds[i] {
        CellKind::Goal => GOAL,
        CellKind::Unsafe => UNSAFE,
        CellKind::Free => viridis(scale.t(v[i], lw[i])),
    };
    let mut cells = Vec::new();
    for j in 0..ny {
        let mut i = 0;
        while i < nx {
            let c = colour(j * nx + i);
            let mut k = i + 1;
            while k < nx && colour(j * nx + k) == c {
                k += 1;
            }
            let (cx0, cy0) = (x0 + i as f64 * h, y0 + j as f64 * h);
            let (cx1, cy1) = (x0 + k as f64 * h, cy0 + h);
            cells.push(Rectangle::new([(cx0, cy0), (cx1, cy1)], rgb(c).filled()));
            i = k;
        }
    }
    chart.draw_series(cells).map_err(err)?;

    // Descent arrows on a regular lattice, on free cells only.
    let spacing = (x1 - x0).max(y1 - y0) / opts.arrows.max(1) as f64;
    let arrow_style = rgb(ARROW).mix(0.6).stroke_width(1);
    let mut arrows = Vec::new();
    let mut py = y0 + spacing / 2.0;
    while py < y1 {
        let mut px = x0 + spacing / 2.0;
        while px < x1 {
            let p = [px, py];
            let d = field.direction(p.into());
            if field.kind_at(p.into()) == CellKind::Free && d != crate::vector(0.0, 0.0) {
                let len = 0.4 * spacing;
                let a = (px - d[0] * len, py - d[1] * len);
                let b = (px + d[0] * len, py + d[1] * len);
                arrows.push(PathElement::new(vec![a, b], arrow_style));
                let head = 0.35 * len;
                for s in [-0.5f64, 0.5] {
                    // Wings at ±30° from the shaft (cos 30° = 0.866, sin = ±0.5).
                    let wx = -(d[0] * 0.866 - d[1] * s);
                    let wy = -(d[1] * 0.866 + d[0] * s);
                    arrows.push(PathElement::new(
                        vec![b, (b.0 + head * wx, b.1 + head * wy)],
                        arrow_style,
                    ));
                }
            }
            px += spacing;
        }
        py += spacing;
    }
    chart.draw_series(arrows).map_err(err)?;

    // Regions of the formula that this phase shows specially, with their interval.
    let clip = |p: [f64; 2]| (p[0].clamp(x0, x1), p[1].clamp(y0, y1));
    for r in &panel.regions {
        let (lo, hi) = (clip(r.lo), clip(r.hi));
        let (c, w) = match r.state {
            RegionState::Appearing => (REGION_APPEARING, 3),
            RegionState::Inactive => (INACTIVE_REGION, 1),
        };
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![lo, (hi.0, lo.1), hi, (lo.0, hi.1), lo],
                rgb(c).stroke_width(w),
            )))
            .map_err(err)?;
        // The label just above the box (inside it, it would sit on its unsafe cells),
        // or just below when the box touches the top of the workspace.
        let (_, ph) = chart.plotting_area().dim_in_pixel();
        let per_px = (y1 - y0) / f64::from(ph.max(1));
        let above = hi.1 + 14.0 * per_px;
        let at = if above <= y1 {
            (lo.0, above)
        } else {
            (lo.0, lo.1 - 2.0 * per_px)
        };
        chart
            .draw_series(std::iter::once(Text::new(
                r.label.clone(),
                at,
                (FAMILY, 12).into_font().color(&rgb(c)),
            )))
            .map_err(err)?;
    }

    // The certified set's boundary {V = c} of the bilinear interpolant.
    if let Some(c) = panel.level {
        let segs = level_segments(field, c);
        chart
            .draw_series(
                segs.into_iter()
                    .map(|(a, b)| PathElement::new(vec![a, b], rgb(LEVEL).stroke_width(2))),
            )
            .map_err(err)?;
    }

    // Runs: one colour per series, start and end markers, unsafe entries.
    for path in &panel.paths {
        let colour = fig.series.get(path.series).map_or([0, 0, 0], |s| s.colour);
        let pts: Vec<(f64, f64)> = path.points.iter().map(|p| (p[0], p[1])).collect();
        // Clipped to the workspace: a run that leaves it is drawn up to its edge.
        let style = rgb(colour).mix(0.85).stroke_width(2);
        let eps = 1e-9 * (x1 - x0).max(y1 - y0);
        chart
            .draw_series(
                clip_polyline(&pts, [x0, y0, x1, y1])
                    .iter()
                    .flat_map(|piece| without_sharp_turns(piece, eps))
                    .map(|piece| PathElement::new(piece, style)),
            )
            .map_err(err)?;
        if let (true, Some(&e)) = (path.end_marker, pts.last()) {
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at(e)
                        + Rectangle::new([(-4, -4), (4, 4)], rgb(colour).filled())
                        + Rectangle::new([(-4, -4), (4, 4)], BLACK.stroke_width(1)),
                ))
                .map_err(err)?;
        }
    }
    let starts = panel
        .starts
        .iter()
        .copied()
        .chain(
            panel
                .paths
                .iter()
                .filter(|q| q.start_marker)
                .filter_map(|q| q.points.first().copied()),
        )
        .map(|p| {
            EmptyElement::at((p[0], p[1]))
                + Circle::new((0, 0), 5, WHITE.filled())
                + Circle::new((0, 0), 5, BLACK.stroke_width(1))
        });
    chart.draw_series(starts).map_err(err)?;
    chart
        .draw_series(panel.marks.iter().map(|p| {
            EmptyElement::at((p[0], p[1]))
                + Cross::new((0, 0), 7, WHITE.stroke_width(5))
                + Cross::new((0, 0), 7, rgb(MARK).stroke_width(3))
        }))
        .map_err(err)?;

    // In the root's pixels: every area was carved out of it.
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    Ok(PlotArea {
        pixels: [xr.start, yr.start, xr.end, yr.end],
        world: [[x0, y0], [x1, y1]],
    })
}

fn draw_colour_bar<DB: DrawingBackend>(
    side: &DrawingArea<DB, Shift>,
    scale: &Scale,
) -> Result<(), RenderError> {
    // A 36-pixel bar with its tick labels on the right.
    let bar = side.clone().shrink((0, PANEL_TITLE_H), (100, BAR_H));
    let t = ticks(scale.lo, scale.hi);
    let d = decimals(&t).min(2);
    let mut chart = ChartBuilder::on(&bar)
        .margin_top(MARGIN_TOP)
        .margin_bottom(MARGIN_TOP)
        .margin_left(0)
        .margin_right(0)
        .y_label_area_size(0)
        .right_y_label_area_size(64)
        .build_cartesian_2d(0f64..1f64, Ticked::new(scale.lo..scale.hi, t))
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_label_formatter(&|v| tick_label(*v, d))
        .label_style((FAMILY, 12))
        .draw()
        .map_err(err)?;
    let steps = COLOUR_STEPS as usize;
    let span = scale.hi - scale.lo;
    chart
        .draw_series((0..steps).map(|k| {
            let a = scale.lo + span * k as f64 / steps as f64;
            let b = scale.lo + span * (k + 1) as f64 / steps as f64;
            // The colour at the band's middle, as a free cell with that value gets it.
            let mid = 0.5 * (a + b);
            let t = if scale.log_w {
                quantise(mid / scale.lo)
            } else {
                quantise(mid)
            };
            Rectangle::new([(0.0, a), (1.0, b)], rgb(viridis(t)).filled())
        }))
        .map_err(err)?;
    // The sentence that states the choice, wrapped at the side column's width.
    let style = (FAMILY, 13).into_font().color(&BLACK);
    side.draw_text(if scale.log_w { "log W" } else { "V" }, &style, (0, 4))
        .map_err(err)?;
    for (k, line) in wrap(&scale.label, 40).iter().enumerate() {
        side.draw_text(
            line,
            &(FAMILY, 12).into_font().color(&BLACK),
            (0, (PANEL_TITLE_H + BAR_H + 8 + 16 * k as u32) as i32),
        )
        .map_err(err)?;
    }
    Ok(())
}

/// Splits `s` into lines of at most `n` characters at spaces.
fn wrap(s: &str, n: usize) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for w in s.split(' ') {
        match out.last_mut() {
            Some(l) if l.chars().count() + 1 + w.chars().count() <= n => {
                l.push(' ');
                l.push_str(w);
            }
            _ => out.push(w.to_owned()),
        }
    }
    out
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure<'_>,
) -> Result<(), RenderError> {
    let text = (FAMILY, 13).into_font().color(&BLACK);
    for (k, (key, label)) in legend_rows(fig).into_iter().enumerate() {
        let y = 6 + (k as u32 * LEGEND_ROW) as i32;
        let (cx, cy) = (12, y + 8);
        match key {
            LegendKey::Patch(c) => area
                .draw(&Rectangle::new([(2, y), (22, y + 16)], rgb(c).filled()))
                .map_err(err)?,
            LegendKey::Outline(c, w) => area
                .draw(&Rectangle::new(
                    [(2, y + 1), (22, y + 15)],
                    rgb(c).stroke_width(w),
                ))
                .map_err(err)?,
            LegendKey::Line(c, w) => area
                .draw(&PathElement::new(
                    vec![(2, cy), (22, cy)],
                    rgb(c).stroke_width(w),
                ))
                .map_err(err)?,
            LegendKey::Arrow => {
                // White arrows are drawn on the field's colours; show one on a dark patch.
                area.draw(&Rectangle::new(
                    [(2, y), (22, y + 16)],
                    rgb(viridis(0.1)).filled(),
                ))
                .map_err(err)?;
                let s = rgb(ARROW).stroke_width(1);
                area.draw(&PathElement::new(vec![(4, cy), (20, cy)], s))
                    .map_err(err)?;
                area.draw(&PathElement::new(
                    vec![(15, cy - 4), (20, cy), (15, cy + 4)],
                    s,
                ))
                .map_err(err)?;
            }
            LegendKey::Start => {
                area.draw(&Circle::new((cx, cy), 5, WHITE.filled()))
                    .map_err(err)?;
                area.draw(&Circle::new((cx, cy), 5, BLACK.stroke_width(1)))
                    .map_err(err)?;
            }
            LegendKey::End => {
                area.draw(&Rectangle::new(
                    [(cx - 4, cy - 4), (cx + 4, cy + 4)],
                    BLACK.stroke_width(1),
                ))
                .map_err(err)?;
            }
            LegendKey::Mark => {
                area.draw(&Cross::new((cx, cy), 7, rgb(MARK).stroke_width(3)))
                    .map_err(err)?;
            }
        }
        area.draw_text(&label, &text, (30, y + 1)).map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_hold_both_bounds_and_round_steps() {
        assert_eq!(ticks(-0.4, 0.4), vec![-0.4, -0.2, 0.0, 0.2, 0.4]);
        let t = ticks(0.0, 0.5);
        assert_eq!((t[0], *t.last().unwrap()), (0.0, 0.5));
        // Interior ticks keep 0.4 step away from the bounds.
        let t = ticks(-0.405, 0.41);
        assert_eq!((t[0], *t.last().unwrap()), (-0.405, 0.41));
        assert!(t.windows(2).all(|w| w[1] - w[0] > 0.07));
        assert_eq!(decimals(&t), 3);
        assert_eq!(tick_label(-1e-17, 2), "0.00");
    }

    #[test]
    fn polylines_are_clipped_to_the_box() {
        let b = [0.0, 0.0, 1.0, 1.0];
        // Inside, then out through the right edge and back in through the top.
        let p = clip_polyline(&[(0.5, 0.5), (1.5, 0.5), (0.5, 1.5), (0.5, 0.8)], b);
        assert_eq!(
            p,
            vec![vec![(0.5, 0.5), (1.0, 0.5)], vec![(0.5, 1.0), (0.5, 0.8)]]
        );
        assert!(clip_polyline(&[(2.0, 2.0), (3.0, 2.0)], b).is_empty());
        assert_eq!(
            clip_polyline(&[(0.1, 0.1), (0.2, 0.2), (0.3, 0.1)], b).len(),
            1
        );
    }

    #[test]
    fn reversals_and_repeated_points_cut_the_polyline() {
        // A run bouncing between two points (paper_thin_wall at dt = 2) and one held still.
        let bounce = [(0.75, 0.5), (0.95, 0.5), (0.75, 0.5), (0.95, 0.5)];
        assert_eq!(
            without_sharp_turns(&bounce, 1e-9),
            vec![
                vec![(0.75, 0.5), (0.95, 0.5)],
                vec![(0.95, 0.5), (0.75, 0.5)],
                vec![(0.75, 0.5), (0.95, 0.5)],
            ]
        );
        let held = [(0.1, 0.1), (0.2, 0.1), (0.2, 0.1), (0.2, 0.1), (0.3, 0.2)];
        assert_eq!(
            without_sharp_turns(&held, 1e-9),
            vec![vec![(0.1, 0.1), (0.2, 0.1), (0.3, 0.2)]]
        );
        // Gentle turns stay one piece; a point alone draws nothing.
        let arc = [(0.0, 0.0), (1.0, 0.0), (1.5, 0.5), (1.6, 1.5)];
        assert_eq!(without_sharp_turns(&arc, 1e-9), vec![arc.to_vec()]);
        assert!(without_sharp_turns(&[(0.5, 0.5), (0.5, 0.5)], 1e-9).is_empty());
    }

    #[test]
    fn quantised_colours_stay_in_the_map() {
        for t in [f64::NAN, -1.0, 0.0, 0.5, 1.0, 2.0] {
            let q = quantise(t);
            assert!(q > 0.0 && q < 1.0, "{t} -> {q}");
        }
    }
}

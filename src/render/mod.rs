//! Pictures of fields and runs, drawn with plotters into memory (no I/O; `io::picture`
//! encodes and writes them): a [`Figure`] is one panel per phase with axes in metres, a
//! colour bar that states what it shows, and a legend of what is drawn; [`figure_png`]
//! draws it into an RGB [`Canvas`], [`figure_svg`] as a vector SVG (rectangles, paths and
//! text, no raster inside). [`line_chart_png`] draws curves over a step axis (the
//! learning curve). Text uses the embedded DejaVu Sans (`assets/fonts`).

mod canvas;
mod chart;
mod contour;
mod figure;
mod font;

pub use canvas::{Canvas, Rgb, viridis};
pub use chart::{ChartSeries, LineChart, line_chart_png};

use plotters::prelude::{BitMapBackend, IntoDrawingArea, SVGBackend};

use crate::field::Field;

/// Colour of goal cells (green, as in the paper's figures).
pub const GOAL: Rgb = [40, 190, 70];
/// Colour of unsafe cells (red, as in the paper's figures).
pub const UNSAFE: Rgb = [205, 35, 35];
/// Colour of descent arrows (drawn at 60 % opacity).
pub const ARROW: Rgb = [255, 255, 255];
/// Colour of a path that belongs to no policy (an overlay: prover boxes, one run).
pub const PATH: Rgb = [255, 140, 0];
/// Colour of unsafe-entry marks (a cross with a white rim).
pub const MARK: Rgb = [255, 0, 255];
/// Outline of a region that appears (in the field before its interval opens).
pub const REGION_APPEARING: Rgb = [0, 0, 0];
/// Outline of a region that is not in the panel's field.
pub const INACTIVE_REGION: Rgb = [120, 120, 120];
/// The certified set's boundary `{V = c}`.
pub const LEVEL: Rgb = [0, 200, 255];

/// The colour of a policy's runs (names as `PolicyKind` prints them); other names get
/// black. Distinct from the cell colours and from each other on the colour map.
pub fn policy_colour(name: &str) -> Rgb {
    match name {
        "goal" => [255, 140, 0],
        "random" => [200, 200, 200],
        "adversarial" => [255, 80, 190],
        "adversarial-gradient" => [150, 110, 255],
        "learned" => [0, 230, 190],
        _ => [0, 0, 0],
    }
}

/// What the heat map of the free cells shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Shade {
    /// log W where V is flat (more than a quarter of the free cells above V = 0.99), else V;
    /// the picture states which and why.
    #[default]
    Auto,
    /// V itself, 0 (goal) to 1 (unsafe).
    Value,
    /// log W = log(1 − V): shows the ordering far from the goal, where V is within
    /// rounding of 1.
    LogW,
}

/// Drawing options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PictureOptions {
    /// Longer side of one panel's plot area in pixels for a single panel (several panels
    /// are smaller, at least 260); axes, colour bar and legend come on top.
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
            shade: Shade::Auto,
        }
    }
}

/// How a region is outlined in a panel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RegionState {
    /// A keep-out box in this phase's field that opens after t = 0 (announced by the
    /// lookahead, then forbidden).
    Appearing,
    /// A keep-out box of the formula that is not in this phase's field.
    Inactive,
}

/// A box of the formula outlined in a panel, labelled (e.g. with its interval).
#[derive(Clone, Debug, PartialEq)]
pub struct RegionOutline {
    /// Lower corner (world, m; clipped to the workspace when drawn).
    pub lo: [f64; 2],
    /// Upper corner.
    pub hi: [f64; 2],
    /// How it is drawn.
    pub state: RegionState,
    /// Text at its upper left corner.
    pub label: String,
}

/// A polyline of one series (a policy's run, or an overlay).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PanelPath {
    /// Index into [`Figure::series`]: its colour and legend entry.
    pub series: usize,
    /// Points in world coordinates.
    pub points: Vec<[f64; 2]>,
    /// A start marker at the first point.
    pub start_marker: bool,
    /// An end marker at the last point.
    pub end_marker: bool,
}

/// One panel: a field and what is drawn over it.
#[derive(Clone, Debug)]
pub struct Panel<'a> {
    /// The field (heat map, goal and unsafe cells, descent arrows).
    pub field: &'a Field,
    /// The panel's title (its phase and time interval).
    pub title: String,
    /// Level c whose line {V = c}, the certified set's boundary, is drawn.
    pub level: Option<f64>,
    /// Regions outlined.
    pub regions: Vec<RegionOutline>,
    /// Paths.
    pub paths: Vec<PanelPath>,
    /// Start points without a path (white discs).
    pub starts: Vec<[f64; 2]>,
    /// Unsafe entries (crosses).
    pub marks: Vec<[f64; 2]>,
}

impl<'a> Panel<'a> {
    /// A panel of `field` with nothing over it.
    pub fn new(field: &'a Field, title: impl Into<String>) -> Panel<'a> {
        Panel {
            field,
            title: title.into(),
            level: None,
            regions: Vec::new(),
            paths: Vec::new(),
            starts: Vec::new(),
            marks: Vec::new(),
        }
    }
}

/// A series of paths: its legend text and colour.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text (e.g. `goal policy (20 runs)`).
    pub name: String,
    /// Colour.
    pub colour: Rgb,
}

/// A picture: a title, panels that share one workspace (the phases of one scenario), the
/// series their paths belong to.
#[derive(Clone, Debug)]
pub struct Figure<'a> {
    /// Title above the panels (empty: none).
    pub title: String,
    /// Panels, left to right and top to bottom (up to three columns).
    pub panels: Vec<Panel<'a>>,
    /// Series of the paths.
    pub series: Vec<Series>,
}

/// Where a panel's plot area is in the picture, to map world points to pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlotArea {
    /// `[x0, y0, x1, y1]` in pixels, row 0 at the top: the workspace's lower left corner
    /// is at `(x0, y1)`, its upper right at `(x1, y0)`.
    pub pixels: [i32; 4],
    /// `[[x_min, y_min], [x_max, y_max]]`: the workspace in metres.
    pub world: [[f64; 2]; 2],
}

/// The picture's size and its panels' plot areas.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// One per panel, in order.
    pub panels: Vec<PlotArea>,
}

/// Why a picture could not be drawn.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// The figure has no panel.
    #[error("a picture needs at least one field to draw")]
    Empty,
    /// The embedded font did not load (a broken build, not an input error).
    #[error("the embedded font (assets/fonts/DejaVuSans.ttf) did not load; rebuild hclbf")]
    Font,
    /// plotters refused to draw (a bug, not an input error).
    #[error("the picture could not be drawn: {message}")]
    Draw {
        /// What plotters said.
        message: String,
    },
}

fn prepare(fig: &Figure<'_>) -> Result<(), RenderError> {
    if fig.panels.is_empty() {
        return Err(RenderError::Empty);
    }
    if !font::ensure() {
        return Err(RenderError::Font);
    }
    Ok(())
}

/// Draws `fig` into an RGB canvas (encode it with `io::png_bytes`).
pub fn figure_png(
    fig: &Figure<'_>,
    opts: &PictureOptions,
) -> Result<(Canvas, Layout), RenderError> {
    prepare(fig)?;
    let geo = figure::geometry(fig, opts);
    let mut canvas = Canvas::new(geo.width as usize, geo.height as usize, [255, 255, 255]);
    let layout = {
        let root = BitMapBackend::with_buffer(&mut canvas.pixels, (geo.width, geo.height))
            .into_drawing_area();
        figure::draw(&root, fig, opts, &geo)?
    };
    Ok((canvas, layout))
}

/// Draws `fig` as an SVG document: every cell, line and marker a vector element, every
/// text a `<text>` element in `sans-serif`.
pub fn figure_svg(
    fig: &Figure<'_>,
    opts: &PictureOptions,
) -> Result<(String, Layout), RenderError> {
    prepare(fig)?;
    let geo = figure::geometry(fig, opts);
    let mut svg = String::new();
    let layout = {
        let root = SVGBackend::with_string(&mut svg, (geo.width, geo.height)).into_drawing_area();
        figure::draw(&root, fig, opts, &geo)?
    };
    Ok((svg, layout))
}

/// Trajectories and marked points drawn over one field (the prover's picture).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overlay {
    /// Polylines in world coordinates.
    pub paths: Vec<Vec<[f64; 2]>>,
    /// Points to mark with a cross (counterexamples).
    pub marks: Vec<[f64; 2]>,
    /// Start points, drawn as discs.
    pub starts: Vec<[f64; 2]>,
}

/// A one-panel figure of `field` with `overlay` over it (paths in one series, `label`).
pub fn overlay_figure<'a>(
    field: &'a Field,
    overlay: &Overlay,
    title: &str,
    label: &str,
) -> Figure<'a> {
    let mut panel = Panel::new(field, "");
    panel.paths = overlay
        .paths
        .iter()
        .map(|p| PanelPath {
            series: 0,
            points: p.clone(),
            ..PanelPath::default()
        })
        .collect();
    panel.marks = overlay.marks.clone();
    panel.starts = overlay.starts.clone();
    Figure {
        title: title.to_owned(),
        panels: vec![panel],
        series: vec![Series {
            name: label.to_owned(),
            colour: PATH,
        }],
    }
}

/// The field with `overlay` drawn into an RGB canvas (one panel, axes, colour bar, legend).
pub fn draw_field(
    field: &Field,
    overlay: &Overlay,
    opts: &PictureOptions,
) -> Result<Canvas, RenderError> {
    figure_png(&overlay_figure(field, overlay, "", "overlay"), opts).map(|(c, _)| c)
}

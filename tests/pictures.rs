//! The pictures of every shipped example, checked by content, not by existence: the SVG is
//! parsed as XML (a vector picture: no embedded raster; legend entries and tick labels
//! as text; the goal colour on rectangles), and the PNG is decoded and its pixels read at
//! positions computed here from the workspace and the plot area (goal cells green, unsafe
//! cells red, a marked unsafe entry and a start where they were put).
//!
//! What is independent of the renderer: the cells' kinds come from the compiled and
//! solved scenario, the workspace bounds and the regions that appear from the scenario
//! and its formula, the colours from the documented constants; the renderer supplies only
//! where it put each panel's plot area (`Layout`).

use std::path::PathBuf;

use hclbf::io::{phase_panels, png_bytes, read_scenario};
use hclbf::render::{
    self, Figure, Layout, PanelPath, PictureOptions, PlotArea, Series, figure_png, figure_svg,
};
use hclbf::{CellKind, Problem, SolvedScenario};

fn examples() -> Vec<PathBuf> {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/examples");
    let mut v = Vec::new();
    for dir in [root.to_owned(), format!("{root}/failing")] {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().and_then(|e| e.to_str()) == Some("toml") {
                v.push(p);
            }
        }
    }
    v.sort();
    assert!(v.len() >= 8, "{} examples", v.len());
    v
}

/// A shipped example (path below `examples/`), read and solved.
fn solved_example(rel: &str) -> SolvedScenario {
    let path = format!("{}/examples/{rel}", env!("CARGO_MANIFEST_DIR"));
    let scenario = read_scenario(std::path::Path::new(&path)).unwrap();
    SolvedScenario::solve(Problem::new(scenario, &path).unwrap()).unwrap()
}

/// Every `<text>` element's content.
fn texts(svg: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(svg).expect("the SVG is well-formed XML");
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_owned())
        .collect()
}

/// The pixel (column, row) of a world point in a plot area: linear in each axis, y up.
fn pixel(a: &PlotArea, p: [f64; 2]) -> (usize, usize) {
    let [px0, py0, px1, py1] = a.pixels.map(f64::from);
    let [[x0, y0], [x1, y1]] = a.world;
    let u = px0 + (p[0] - x0) / (x1 - x0) * (px1 - px0);
    let v = py1 - (p[1] - y0) / (y1 - y0) * (py1 - py0);
    (u as usize, v as usize)
}

fn decoded(canvas: &render::Canvas) -> (Vec<u8>, usize) {
    let bytes = png_bytes(canvas);
    let dec = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (buf, info.width as usize)
}

fn at(buf: &[u8], width: usize, (u, v): (usize, usize)) -> [u8; 3] {
    let k = 3 * (v * width + u);
    [buf[k], buf[k + 1], buf[k + 2]]
}

/// The share of the cells of `kind` whose centre pixel has `colour`. Arrows from free
/// neighbours and outlines may cover a few; every other cell must show its colour.
fn share(
    solved: &SolvedScenario,
    layout: &Layout,
    buf: &[u8],
    width: usize,
    kind: CellKind,
    colour: [u8; 3],
) -> (usize, usize) {
    let field = &solved.fields()[0].field;
    let grid = field.grid();
    let area = &layout.panels[0];
    let cells: Vec<usize> = (0..grid.len())
        .filter(|&i| field.kinds()[i] == kind)
        .collect();
    let hits = cells
        .iter()
        .filter(|&&i| at(buf, width, pixel(area, <[f64; 2]>::from(grid.center(i)))) == colour)
        .count();
    (hits, cells.len())
}

#[test]
fn every_shipped_example_draws_what_it_says() {
    let opts = PictureOptions {
        size: 480,
        ..PictureOptions::default()
    };
    for path in examples() {
        let name = path.display().to_string();
        let scenario = read_scenario(&path).unwrap();
        let [x0, y0] = scenario.workspace.origin;
        let [x1, y1] = scenario.workspace.upper();
        let problem = Problem::new(scenario, &name).unwrap();
        let solved = SolvedScenario::solve(problem).unwrap();
        let sc = &solved.problem().scenario;
        // Regions that appear, from the formula: keep-out boxes opening after t = 0.
        let appears = solved
            .problem()
            .schedule
            .spec
            .constraints
            .iter()
            .any(|c| c.kind == hclbf::compile::ConstraintKind::KeepOut && c.interval[0] > 0.0);
        let mut panels = phase_panels(&solved);
        assert!(!panels.is_empty(), "{name}");
        panels[0].starts = sc.starts.clone();
        let fig = Figure {
            title: format!("{}: the field", sc.name),
            panels,
            series: Vec::new(),
        };

        let (svg, layout) = figure_svg(&fig, &opts).unwrap();
        assert!(!svg.contains("<image"), "{name}: a raster inside the SVG");
        let t = texts(&svg);
        for entry in [
            "goal cells (V = 0)",
            "unsafe cells (V = 1)",
            "start",
            "descent direction -grad V",
        ] {
            assert!(
                t.iter().any(|s| s == entry),
                "{name}: legend lacks `{entry}`: {t:?}"
            );
        }
        assert_eq!(
            t.iter().any(|s| s.starts_with("appearing region")),
            appears,
            "{name}: the legend's appearing region against the formula"
        );
        assert!(
            t.iter().any(|s| s.starts_with("colour: ")),
            "{name}: the shade is not stated"
        );
        assert!(
            t.iter().any(|s| s.starts_with(&sc.name)),
            "{name}: no title"
        );
        // Tick labels at the workspace bounds (within half a cell: the labels are rounded).
        let numbers: Vec<f64> = t.iter().filter_map(|s| s.parse().ok()).collect();
        let half = 0.5 * sc.workspace.cell;
        for (axis, b) in [("x min", x0), ("x max", x1), ("y min", y0), ("y max", y1)] {
            assert!(
                numbers.iter().any(|v| (v - b).abs() <= half),
                "{name}: no tick label at {axis} = {b}: {numbers:?}"
            );
        }
        // Goal cells are rectangles of the goal colour.
        let goal_fill = format!(
            "fill=\"#{:02X}{:02X}{:02X}\"",
            render::GOAL[0],
            render::GOAL[1],
            render::GOAL[2]
        );
        assert!(
            svg.contains(&goal_fill),
            "{name}: no rectangle in the goal colour"
        );
        assert_eq!(layout.panels.len(), fig.panels.len());

        let (canvas, layout) = figure_png(&fig, &opts).unwrap();
        let (buf, width) = decoded(&canvas);
        assert_eq!(
            (width, buf.len()),
            (layout.width, 3 * layout.width * layout.height)
        );
        for (kind, colour, min) in [
            (CellKind::Goal, render::GOAL, 0.9),
            (CellKind::Unsafe, render::UNSAFE, 0.8),
        ] {
            let (hits, n) = share(&solved, &layout, &buf, width, kind, colour);
            assert!(
                n > 0 || kind == CellKind::Unsafe,
                "{name}: no {kind:?} cell"
            );
            assert!(
                hits as f64 >= min * n as f64,
                "{name}: {hits} of {n} {kind:?} cells show their colour"
            );
        }
    }
}

#[test]
fn runs_are_drawn_by_policy_with_their_markers() {
    let solved = solved_example("tabletop.toml");
    let mut panels = phase_panels(&solved);
    panels.truncate(1);
    // A path into the middle box, its entry marked.
    let (start, entry) = ([-0.3, -0.3], [-0.02, 0.05]);
    panels[0].paths.push(PanelPath {
        series: 0,
        points: vec![start, [-0.2, 0.0], entry],
        start_marker: true,
        end_marker: true,
    });
    panels[0].marks.push(entry);
    let fig = Figure {
        title: "tabletop: one run".into(),
        panels,
        series: vec![Series {
            name: "goal policy (1 run)".into(),
            colour: render::policy_colour("goal"),
        }],
    };
    let opts = PictureOptions::default();
    let (svg, _) = figure_svg(&fig, &opts).unwrap();
    let t = texts(&svg);
    for entry in [
        "goal policy (1 run)",
        "end of a run",
        "unsafe entry (1)",
        "start",
    ] {
        assert!(
            t.iter().any(|s| s == entry),
            "legend lacks `{entry}`: {t:?}"
        );
    }
    let (canvas, layout) = figure_png(&fig, &opts).unwrap();
    let (buf, width) = decoded(&canvas);
    let area = &layout.panels[0];
    assert_eq!(
        at(&buf, width, pixel(area, entry)),
        render::MARK,
        "the entry's cross"
    );
    // The start disc is white inside its black rim.
    assert_eq!(at(&buf, width, pixel(area, start)), [255, 255, 255]);
}

/// Runs that bounce off a wall and one held still, as the paper filter draws them in
/// `examples/failing/paper_thin_wall.toml` at dt = 2 (two of its certification's runs, to
/// the digit): the bitmap backend joins wide polylines with unlimited miters, which drew
/// spikes across the whole picture. Nothing of the runs' colour may lie outside the plot
/// area but the legend's swatch (right of the area).
#[test]
fn a_bouncing_run_stays_inside_its_plot_area() {
    let solved = solved_example("failing/paper_thin_wall.toml");
    let mut panels = phase_panels(&solved);
    panels.truncate(1);
    let (a, b, c) = (
        [0.6319671158845173, 0.4099796649127341],
        [0.6680328841154828, 0.5900203350872661],
        [0.6287492970528632, 0.39391628161694137],
    );
    let held = [0.7214192000655429, 0.4434262330311046];
    for points in [
        vec![a, b, c, b, c, b, c],
        vec![
            [0.5472261399925279, 0.5814109427327765],
            [0.703999439702174, 0.4572250639133718],
            [0.5646459003558968, 0.5676121118505093],
            held,
            held,
            held,
        ],
    ] {
        panels[0].paths.push(PanelPath {
            series: 0,
            points,
            start_marker: false,
            end_marker: false,
        });
    }
    // Pure blue: no other element of the picture has a blue channel far above the others.
    let fig = Figure {
        title: "paper_thin_wall: bouncing runs".into(),
        panels,
        series: vec![Series {
            name: "bouncing (2 runs)".into(),
            colour: [0, 0, 255],
        }],
    };
    let (canvas, layout) = figure_png(&fig, &PictureOptions::default()).unwrap();
    let (buf, width) = decoded(&canvas);
    let height = buf.len() / (3 * width);
    let [px0, py0, px1, py1] = layout.panels[0].pixels.map(|p| p as usize);
    let blue = |c: [u8; 3]| c[2] > 150 && c[2] as i32 - (c[0].max(c[1]) as i32) > 100;
    let mut outside = Vec::new();
    for v in 0..height {
        for u in 0..px1.min(width) {
            let inside = (px0..=px1).contains(&u) && (py0..=py1).contains(&v);
            if !inside && blue(at(&buf, width, (u, v))) {
                outside.push((u, v));
            }
        }
    }
    assert!(
        outside.is_empty(),
        "{} pixels of the runs' colour outside the plot area, e.g. {:?}",
        outside.len(),
        &outside[..outside.len().min(5)]
    );
    // The runs themselves are drawn: the middle of the first segment.
    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    assert!(blue(at(&buf, width, pixel(&layout.panels[0], mid))));
}

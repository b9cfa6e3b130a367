//! Pictures of a solved scenario: the panels of its phases (what `render` draws for each,
//! with the regions that appear and the certified set's boundary), and the PNG encoder.

use crate::compile::ConstraintKind;
use crate::filter::{BarrierField as _, GridField, Level};
use crate::problem::{SolvedPhase, SolvedScenario};
use crate::render::{Canvas, Panel, RegionOutline, RegionState};

/// Encodes a canvas as PNG bytes.
pub fn png_bytes(canvas: &Canvas) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, canvas.width as u32, canvas.height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // The png crate's fast mode (its own deflate tuned for PNG): the default spent 12 %
        // of `hclbf certify examples/tabletop.toml` compressing two pictures; the files
        // are about a third larger, the pixels the same.
        enc.set_compression(png::Compression::Fast);
        // Writing into a Vec cannot fail for a well-formed canvas.
        let mut writer = enc.write_header().expect("PNG header into memory");
        writer
            .write_image_data(&canvas.pixels)
            .expect("PNG data into memory");
    }
    out
}

/// `0`, `2.5`, `∞`: a time as the panels print it.
fn time(t: f64) -> String {
    if t == f64::INFINITY {
        "∞".to_owned()
    } else {
        format!("{t}")
    }
}

/// A level in a few characters that still tell levels near 1 apart: `0.4213`,
/// `1 - 2.1e-5`.
pub fn level_text(c: f64) -> String {
    if c < 0.999 {
        format!("{c:.4}")
    } else {
        format!("1 - {:.1e}", 1.0 - c)
    }
}

/// The phases the pictures draw: every phase of the schedule, goal after goal in time
/// order, but those of a single instant (they last no time; a schedule of instants only
/// keeps them).
pub fn drawn_phases(solved: &SolvedScenario) -> Vec<SolvedPhase<'_>> {
    let all: Vec<_> = solved.phases().collect();
    let lasting = all.iter().any(|p| p.t1 > p.t0);
    all.into_iter()
        .filter(|p| !lasting || p.t1 > p.t0)
        .collect()
}

/// One [`phase_panel`] per phase of [`drawn_phases`].
pub fn phase_panels(solved: &SolvedScenario) -> Vec<Panel<'_>> {
    drawn_phases(solved)
        .iter()
        .map(|ph| phase_panel(solved, ph))
        .collect()
}

/// The panel of one phase: its field, its goal and time interval in the title, the line
/// `{V = c}` of the level the loop's filter uses there (the scenario's level for a filter
/// with one, else `c* − gap` as for the random starts), the keep-out boxes that appear
/// outlined with their interval, and those not in the phase's field outlined in grey.
pub fn phase_panel<'a>(solved: &'a SolvedScenario, ph: &SolvedPhase<'a>) -> Panel<'a> {
    let problem = solved.problem();
    let schedule = &problem.schedule;
    let filter = &problem.scenario.filter;
    let level = if filter.kind.uses_level() {
        filter.level
    } else {
        Level::Auto
    };
    let goals = schedule.spec.goals.len();
    let c = level.for_certified_level(GridField::new(ph.field()).certified_level());
    let goal = if goals > 1 {
        format!("goal {} of {goals}, ", ph.goal + 1)
    } else {
        String::new()
    };
    let mut panel = Panel::new(
        ph.field(),
        format!(
            "{goal}t in [{}, {}] s, c = {}",
            time(ph.t0),
            time(ph.t1),
            level_text(c)
        ),
    );
    panel.level = (c.is_finite() && c > 0.0 && c < 1.0).then_some(c);
    for (k, con) in schedule.spec.constraints.iter().enumerate() {
        if con.kind != ConstraintKind::KeepOut {
            continue;
        }
        let state = if !ph.key().active[k] {
            RegionState::Inactive
        } else if schedule.appears(k) {
            RegionState::Appearing
        } else {
            continue;
        };
        let [a, b] = con.interval;
        let r = &con.region.axes;
        panel.regions.push(RegionOutline {
            lo: [r[0].lo.value, r[1].lo.value],
            hi: [r[0].hi.value, r[1].hi.value],
            state,
            label: format!("[{}, {}] s", time(a), time(b)),
        });
    }
    panel
}

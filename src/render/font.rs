//! The one font of the pictures, compiled in: DejaVu Sans (assets/fonts, its licence
//! beside it), registered with plotters as `sans-serif`, so that text renders the same on
//! a headless machine with no system fonts.

use std::sync::OnceLock;

use plotters::style::FontStyle;

/// DejaVu Sans 2.37 (Debian's fonts-dejavu-core), unmodified.
static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family name every picture asks for (SVG viewers substitute their own sans-serif).
pub(crate) const FAMILY: &str = "sans-serif";

/// Registers the font once per process; `false` if it did not parse (it is compiled in, so
/// a failure is a broken build, reported as a render error by the callers).
pub(crate) fn ensure() -> bool {
    static DONE: OnceLock<bool> = OnceLock::new();
    *DONE.get_or_init(|| {
        // Bold and oblique fall back to the normal face (plotters' rule for a family with
        // one registered style), so one face is enough.
        plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS).is_ok()
    })
}

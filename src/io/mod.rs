//! File formats: reading traces and scenarios, writing fields and reports.
//!
//! Everything that touches the file system lives here or in the binary; the numeric
//! kernels (`stl`, `grid`, `solve`, `field`, `filter`) take and return in-memory values.

pub mod csv_trace;

pub use csv_trace::{CsvTrace, CsvTraceError, parse_csv_trace, read_csv_trace};

use std::path::Path;

use crate::scenario::{Scenario, ScenarioError};

/// Reads and validates a scenario file.
pub fn read_scenario(path: &Path) -> Result<Scenario, ScenarioError> {
    let place = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Toml {
        place: place.clone(),
        message: format!("cannot read the file: {e}"),
    })?;
    Scenario::from_toml(&text, &place)
}

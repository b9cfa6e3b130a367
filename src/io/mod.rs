//! File formats: reading traces and scenarios, writing fields, pictures and reports.
//!
//! Everything that touches the file system lives here or in the binary; the numeric
//! kernels (`stl`, `compile`, `grid`, `solve`, `field`, `filter`, `render`) take and return
//! in-memory values.

mod actor;
pub mod atomic;
pub mod csv_trace;
pub mod field_out;
pub mod limits;
pub mod picture;
pub mod records;
mod stale;
pub mod trajectory;

/// Re-exported where the file formats are: every file that names a scenario carries it.
pub use crate::scenario::text_hash;
pub use actor::{attach_actor, load_actor, load_actor_file};
pub use atomic::{check_writable_dir, check_writable_file, write_atomic, write_atomic_all};
pub use csv_trace::{CsvTrace, CsvTraceError, parse_csv_trace, read_csv_trace};
pub use field_out::{
    json_f64, npy_f64, npy_kinds, write_field_json, write_json_object, write_json_value_f64,
};
pub use limits::{
    MAX_ACTOR_BYTES, MAX_SCENARIO_BYTES, MAX_TRACE_BYTES, MAX_TRAJECTORY_BYTES, read_limited,
    read_text_limited,
};
pub use picture::{drawn_phases, level_text, phase_panel, phase_panels, png_bytes};
pub use records::{
    ActorRecord, ActorSpecRecord, FilterRecord, Float, LearnedRecord, PROVE_COUNTEREXAMPLE_KIND,
    PhaseRecord, PolicyRecord, ProveCounterexampleFile, ProveSettingsRecord,
};
pub use stale::{is_ours, remove_if_ours, remove_stale};
pub use trajectory::{
    TRAJECTORY_FORMAT, TrajectoryError, TrajectoryFile, TrajectoryStep, parse_trajectory,
    read_trajectory, read_trajectory_dir,
};

use std::path::Path;

use crate::scenario::{Scenario, ScenarioError};

/// The text of a scenario file, at most [`MAX_SCENARIO_BYTES`] (its hash names the
/// scenario in trajectory, counterexample and report files).
pub fn read_scenario_text(path: &Path) -> Result<String, ScenarioError> {
    read_text_limited(path, MAX_SCENARIO_BYTES, "scenario").map_err(|e| ScenarioError::Toml {
        place: path.display().to_string(),
        message: format!("cannot read the file: {e}"),
    })
}

/// Reads and validates a scenario file (at most [`MAX_SCENARIO_BYTES`]).
pub fn read_scenario(path: &Path) -> Result<Scenario, ScenarioError> {
    let place = path.display().to_string();
    let text = read_scenario_text(path)?;
    let mut scenario = Scenario::from_toml(&text, &place)?;
    // A learned policy's actor file is resolved relative to the scenario file.
    if scenario.policy.kind == crate::scenario::PolicyKind::Learned {
        let base = path.parent().unwrap_or(Path::new(""));
        attach_actor(&mut scenario.policy, base).map_err(|e| ScenarioError::Invalid {
            place,
            key: "policy.path".into(),
            message: format!("cannot be loaded: {e}"),
        })?;
    }
    Ok(scenario)
}

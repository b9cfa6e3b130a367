//! The error type of the filter module.

use thiserror::Error;

/// What went wrong when building or running a safety filter.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FilterError {
    /// A setting is outside its valid range; the message names the setting and its range.
    #[error(
        "filter setting `{name}` = {value} is invalid: it must be {requirement} \
         (a scenario's `[filter] {name}`, or the command's option of that name)"
    )]
    InvalidSetting {
        /// Name of the builder method / setting.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The valid range, in words.
        requirement: &'static str,
    },
    /// The barrier level `c` is not safely below the certified level `c*` of the field.
    #[error(
        "barrier level c = {level} is not below the certified level c* = {c_star} minus the \
         rounding margin {margin}: choose a level below {c_star} - {margin} (a scenario's \
         `[filter] level` or `--level`; c* is the minimum \
         of V over the unsafe cells)"
    )]
    LevelNotCertified {
        /// The configured level `c`.
        level: f64,
        /// The field's certified level `c*`.
        c_star: f64,
        /// The rounding margin that `c` must stay below `c*` by.
        margin: f64,
    },
    /// The field reports a certified level that is not a finite number.
    #[error(
        "the field's certified level c* = {0} is not finite: the field has no unsafe cells or \
         was not solved; a barrier filter needs a finite c*"
    )]
    FieldLevelNotFinite(f64),
}

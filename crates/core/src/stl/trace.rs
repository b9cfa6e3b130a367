//! Uniformly sampled, finite, multi-variable signals.

use thiserror::Error;

/// A uniformly sampled trace: sample `i` is taken at time `i * period` seconds, and every
/// variable has one finite value per sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    period: f64,
    len: usize,
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

/// Why a trace could not be built.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum TraceError {
    /// The sampling period must be a finite number greater than zero.
    #[error("sampling period {0} is invalid: it must be finite and > 0 seconds")]
    BadPeriod(f64),
    /// A trace needs at least one variable.
    #[error("the trace has no columns: give at least one named variable")]
    NoColumns,
    /// Every column needs at least one sample.
    #[error("column `{0}` is empty: every column needs at least one sample")]
    EmptyColumn(String),
    /// All columns must have the same number of samples.
    #[error(
        "column `{name}` has {len} samples but column `{first}` has {expected}: all columns must have equal length"
    )]
    LengthMismatch {
        /// The offending column.
        name: String,
        /// Its length.
        len: usize,
        /// The first column, whose length sets the trace length.
        first: String,
        /// The first column's length.
        expected: usize,
    },
    /// Two columns share one name.
    #[error("variable `{0}` appears in more than one column: names must be unique")]
    DuplicateName(String),
    /// Variable names must be non-empty.
    #[error("column {0} has an empty name: give every column a variable name")]
    EmptyName(usize),
    /// Samples must be finite numbers (NaN and ±∞ have no robustness meaning).
    #[error("column `{name}` sample {index} is {value}: samples must be finite numbers")]
    NonFinite {
        /// The offending column.
        name: String,
        /// The sample index.
        index: usize,
        /// The value found.
        value: f64,
    },
}

impl Trace {
    /// Builds a trace from a sampling period (seconds) and named columns.
    pub fn new(period: f64, columns: Vec<(String, Vec<f64>)>) -> Result<Trace, TraceError> {
        if !(period.is_finite() && period > 0.0) {
            return Err(TraceError::BadPeriod(period));
        }
        let Some((first, first_col)) = columns.first() else {
            return Err(TraceError::NoColumns);
        };
        let len = first_col.len();
        let first = first.clone();
        let mut names = Vec::with_capacity(columns.len());
        let mut data = Vec::with_capacity(columns.len());
        for (k, (name, col)) in columns.into_iter().enumerate() {
            if name.is_empty() {
                return Err(TraceError::EmptyName(k));
            }
            if col.is_empty() {
                return Err(TraceError::EmptyColumn(name));
            }
            if col.len() != len {
                return Err(TraceError::LengthMismatch {
                    name,
                    len: col.len(),
                    first,
                    expected: len,
                });
            }
            if names.contains(&name) {
                return Err(TraceError::DuplicateName(name));
            }
            if let Some((index, &value)) = col.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(TraceError::NonFinite { name, index, value });
            }
            names.push(name);
            data.push(col);
        }
        Ok(Trace {
            period,
            len,
            names,
            columns: data,
        })
    }

    /// Number of samples (at least 1).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always `false`: a trace has at least one sample. Present for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Sampling period in seconds.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// The samples of variable `name`, if the trace has it.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|k| self.columns[k].as_slice())
    }

    /// The variable names, in column order.
    pub fn names(&self) -> Vec<&str> {
        self.names.iter().map(String::as_str).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn col(name: &str, v: &[f64]) -> (String, Vec<f64>) {
        (name.to_string(), v.to_vec())
    }

    #[test]
    fn builds_and_reads() {
        let t = Trace::new(0.5, vec![col("x", &[1.0, 2.0]), col("y", &[3.0, 4.0])]).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t.period(), 0.5);
        assert_eq!(t.column("y"), Some(&[3.0, 4.0][..]));
        assert_eq!(t.column("z"), None);
        assert_eq!(t.names(), vec!["x", "y"]);
        assert!(!t.is_empty());
    }

    #[test]
    fn rejects_bad_input() {
        assert_eq!(
            Trace::new(0.0, vec![col("x", &[1.0])]),
            Err(TraceError::BadPeriod(0.0))
        );
        assert!(matches!(
            Trace::new(f64::NAN, vec![col("x", &[1.0])]),
            Err(TraceError::BadPeriod(_))
        ));
        assert_eq!(Trace::new(1.0, vec![]), Err(TraceError::NoColumns));
        assert_eq!(
            Trace::new(1.0, vec![col("x", &[])]),
            Err(TraceError::EmptyColumn("x".into()))
        );
        assert!(matches!(
            Trace::new(1.0, vec![col("x", &[1.0]), col("y", &[1.0, 2.0])]),
            Err(TraceError::LengthMismatch {
                len: 2,
                expected: 1,
                ..
            })
        ));
        assert_eq!(
            Trace::new(1.0, vec![col("x", &[1.0]), col("x", &[1.0])]),
            Err(TraceError::DuplicateName("x".into()))
        );
        let e = Trace::new(1.0, vec![col("x", &[1.0, f64::NAN])]).unwrap_err();
        assert!(matches!(e, TraceError::NonFinite { index: 1, .. }));
        assert!(e.to_string().contains("column `x` sample 1 is NaN"));
        assert!(matches!(
            Trace::new(1.0, vec![col("x", &[f64::INFINITY])]),
            Err(TraceError::NonFinite { index: 0, .. })
        ));
    }
}

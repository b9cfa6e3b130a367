//! Signal traces as CSV: a header row, an optional `time` column, one column per variable.

use std::path::Path;

/// Relative tolerance on the spacing of the `time` column. Times written with a few decimals
/// (`0.1, 0.2, 0.30000000000000004, ...`) must pass, a dropped or duplicated sample must not.
const SPACING_TOLERANCE: f64 = 1e-6;

/// A trace read from CSV: the sample period (from the `time` column or given) and the columns.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvTrace {
    /// The sample period in seconds.
    pub period: f64,
    /// Variable columns in file order, the `time` column excluded.
    pub columns: Vec<(String, Vec<f64>)>,
}

/// Why a CSV trace could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CsvTraceError {
    /// The file could not be opened or read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The CSV itself is malformed (ragged rows, bad quoting, invalid UTF-8).
    #[error("{place}: malformed CSV: {message}")]
    Malformed {
        /// File and line.
        place: String,
        /// What the CSV reader said.
        message: String,
    },
    /// The header is missing, empty, or repeats a column name.
    #[error("{place}: {message}")]
    Header {
        /// File and line.
        place: String,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// A cell is not a finite number.
    #[error("{place}, column `{column}`: `{text}` is not a finite number")]
    NotANumber {
        /// File and line.
        place: String,
        /// The column name.
        column: String,
        /// The offending text.
        text: String,
    },
    /// The file has a header but no data rows.
    #[error("{place}: the trace has no samples; add at least one data row")]
    Empty {
        /// The file.
        place: String,
    },
    /// No variable columns besides `time`.
    #[error("{place}: the trace has no variable columns; add one column per signal after `time`")]
    NoVariables {
        /// The file.
        place: String,
    },
    /// Neither a `time` column nor a period was given.
    #[error(
        "{place}: no `time` column and no period; add a `time` column or pass --period SECONDS"
    )]
    NoPeriod {
        /// The file.
        place: String,
    },
    /// A `time` column with a single sample, which gives no period.
    #[error(
        "{place}: the `time` column has a single sample, which gives no period; add samples or pass --period SECONDS"
    )]
    OneSample {
        /// The file.
        place: String,
    },
    /// The `time` column does not increase from one sample to the next.
    #[error(
        "{place}: the `time` column does not increase ({previous} then {time}); sort the samples and drop repeated ones"
    )]
    NotIncreasing {
        /// File and line of the offending sample.
        place: String,
        /// The time of the sample before.
        previous: f64,
        /// Its time.
        time: f64,
    },
    /// The period given is not a positive finite number.
    #[error("the period {period} is not a positive finite number of seconds")]
    BadPeriod {
        /// The period given.
        period: f64,
    },
    /// The `time` column is not uniformly sampled.
    #[error(
        "{place}: the `time` column is not uniformly sampled: step {step} differs from the first step {first}; resample the trace to a fixed period"
    )]
    NonUniform {
        /// File and line of the offending sample.
        place: String,
        /// The offending step.
        step: f64,
        /// The first step, taken as the period.
        first: f64,
    },
    /// Both a `time` column and a different `--period` were given.
    #[error(
        "{place}: the `time` column has period {from_time} but --period {given} was given; drop one"
    )]
    PeriodMismatch {
        /// The file.
        place: String,
        /// Period read from the `time` column.
        from_time: f64,
        /// Period given explicitly.
        given: f64,
    },
}

/// Reads a CSV trace from a file. `period` overrides the need for a `time` column; when both
/// are present they must agree. At most [`super::MAX_TRACE_BYTES`] are read.
pub fn read_csv_trace(path: &Path, period: Option<f64>) -> Result<CsvTrace, CsvTraceError> {
    let text =
        super::read_text_limited(path, super::MAX_TRACE_BYTES, "CSV trace").map_err(|source| {
            CsvTraceError::Io {
                path: path.display().to_string(),
                source,
            }
        })?;
    parse_csv_trace(&text, &path.display().to_string(), period)
}

/// Parses CSV text; `name` is used in error messages (`name:line`).
pub fn parse_csv_trace(
    text: &str,
    name: &str,
    period: Option<f64>,
) -> Result<CsvTrace, CsvTraceError> {
    if let Some(p) = period
        && !(p.is_finite() && p > 0.0)
    {
        return Err(CsvTraceError::BadPeriod { period: p });
    }
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let malformed = |e: csv::Error| {
        let line = e.position().map(|p| p.line()).unwrap_or(1);
        CsvTraceError::Malformed {
            place: format!("{name}:{line}"),
            message: e.to_string(),
        }
    };
    let header: Vec<String> = reader
        .headers()
        .map_err(malformed)?
        .iter()
        .map(str::to_owned)
        .collect();
    let header_place = format!("{name}:1");
    if header.is_empty() || header.iter().all(String::is_empty) {
        return Err(CsvTraceError::Header {
            place: header_place,
            message: "missing header row; the first line must name the columns, e.g. `time,x,y`"
                .into(),
        });
    }
    for (k, h) in header.iter().enumerate() {
        if h.is_empty() {
            return Err(CsvTraceError::Header {
                place: header_place,
                message: format!("column {} has an empty name", k + 1),
            });
        }
        if header[..k].contains(h) {
            return Err(CsvTraceError::Header {
                place: header_place,
                message: format!("column `{h}` appears twice"),
            });
        }
    }
    let time_col = header.iter().position(|h| h == "time");
    let mut data: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
    let mut lines: Vec<u64> = Vec::new();
    for record in reader.records() {
        let record = record.map_err(malformed)?;
        let line = record.position().map(|p| p.line()).unwrap_or(0);
        for (k, cell) in record.iter().enumerate() {
            let value: f64 = cell
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| CsvTraceError::NotANumber {
                    place: format!("{name}:{line}"),
                    column: header[k].clone(),
                    text: cell.to_owned(),
                })?;
            data[k].push(value);
        }
        lines.push(line);
    }
    if lines.is_empty() {
        return Err(CsvTraceError::Empty { place: name.into() });
    }
    let period = match (time_col, period) {
        (None, None) => return Err(CsvTraceError::NoPeriod { place: name.into() }),
        (None, Some(p)) => p,
        (Some(t), given) => {
            let from_time = uniform_period(&data[t], &lines, name)?;
            match (from_time, given) {
                (Some(ft), Some(g)) if !close(ft, g) => {
                    return Err(CsvTraceError::PeriodMismatch {
                        place: name.into(),
                        from_time: ft,
                        given: g,
                    });
                }
                (_, Some(g)) => g,
                (Some(ft), None) => ft,
                (None, None) => {
                    return Err(CsvTraceError::OneSample { place: name.into() });
                }
            }
        }
    };
    let columns: Vec<(String, Vec<f64>)> = header
        .into_iter()
        .zip(data)
        .enumerate()
        .filter(|(k, _)| Some(*k) != time_col)
        .map(|(_, c)| c)
        .collect();
    if columns.is_empty() {
        return Err(CsvTraceError::NoVariables { place: name.into() });
    }
    Ok(CsvTrace { period, columns })
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= SPACING_TOLERANCE * a.abs().max(b.abs())
}

/// The common step of a time column, `None` for a single sample (no step to read).
fn uniform_period(times: &[f64], lines: &[u64], name: &str) -> Result<Option<f64>, CsvTraceError> {
    if times.len() < 2 {
        return Ok(None);
    }
    // Every step must agree with the first; the period is the mean step, which is less
    // sensitive to decimal rounding of the written times than any single step.
    let first = times[1] - times[0];
    let mean = (times[times.len() - 1] - times[0]) / (times.len() - 1) as f64;
    for (k, w) in times.windows(2).enumerate() {
        let step = w[1] - w[0];
        if step.is_nan() || step <= 0.0 {
            return Err(CsvTraceError::NotIncreasing {
                place: format!("{name}:{}", lines[k + 1]),
                previous: w[0],
                time: w[1],
            });
        }
        if !close(step, first) {
            return Err(CsvTraceError::NonUniform {
                place: format!("{name}:{}", lines[k + 1]),
                step,
                first,
            });
        }
    }
    Ok(Some(mean))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_time_and_columns() {
        let t = parse_csv_trace("time,x,y\n0,1,2\n0.5,3,4\n1.0,5,6\n", "t.csv", None).unwrap();
        assert_eq!(t.period, 0.5);
        assert_eq!(
            t.columns,
            vec![
                ("x".to_string(), vec![1.0, 3.0, 5.0]),
                ("y".to_string(), vec![2.0, 4.0, 6.0])
            ]
        );
    }

    #[test]
    fn decimal_times_pass_and_gaps_fail() {
        let ok = "time,x\n0.1,0\n0.2,0\n0.30000000000000004,0\n0.4,0\n";
        assert!((parse_csv_trace(ok, "t", None).unwrap().period - 0.1).abs() < 1e-12);
        let gap = "time,x\n0,0\n1,0\n3,0\n";
        let e = parse_csv_trace(gap, "t.csv", None).unwrap_err();
        assert!(matches!(e, CsvTraceError::NonUniform { .. }), "{e}");
        assert!(e.to_string().contains("t.csv:4"), "{e}");
        // Repeated or decreasing times, and a single sample, are named as such.
        for bad in ["time,x\n0,0\n0,0\n0,0\n", "time,x\n0,0\n1,0\n0.5,0\n"] {
            let e = parse_csv_trace(bad, "t.csv", None).unwrap_err();
            assert!(matches!(e, CsvTraceError::NotIncreasing { .. }), "{e}");
        }
        let e = parse_csv_trace("time,x\n0,1\n", "t.csv", None).unwrap_err();
        assert!(matches!(e, CsvTraceError::OneSample { .. }), "{e}");
        assert_eq!(
            parse_csv_trace("time,x\n0,1\n", "t", Some(0.5))
                .unwrap()
                .period,
            0.5
        );
    }

    #[test]
    fn period_without_time_column() {
        let t = parse_csv_trace("x\n1\n2\n", "t", Some(0.25)).unwrap();
        assert_eq!(t.period, 0.25);
        let e = parse_csv_trace("x\n1\n2\n", "t", None).unwrap_err();
        assert!(matches!(e, CsvTraceError::NoPeriod { .. }));
        let e = parse_csv_trace("time,x\n0,1\n1,2\n", "t", Some(0.5)).unwrap_err();
        assert!(matches!(e, CsvTraceError::PeriodMismatch { .. }));
        assert!(matches!(
            parse_csv_trace("x\n1\n", "t", Some(-1.0)),
            Err(CsvTraceError::BadPeriod { .. })
        ));
    }

    #[test]
    fn bad_cells_name_line_and_column() {
        let e = parse_csv_trace("time,x\n0,1\n1,abc\n", "t.csv", None).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("t.csv:3") && msg.contains("`x`") && msg.contains("abc"),
            "{msg}"
        );
        let e = parse_csv_trace("time,x\n0,NaN\n", "t.csv", None).unwrap_err();
        assert!(matches!(e, CsvTraceError::NotANumber { .. }));
        let e = parse_csv_trace("time,x\n0,1\n1\n", "t.csv", None).unwrap_err();
        assert!(matches!(e, CsvTraceError::Malformed { .. }), "{e}");
    }

    #[test]
    fn header_problems() {
        assert!(matches!(
            parse_csv_trace("time,x,x\n0,1,2\n", "t", None),
            Err(CsvTraceError::Header { .. })
        ));
        assert!(matches!(
            parse_csv_trace("time,x\n", "t", None),
            Err(CsvTraceError::Empty { .. })
        ));
        assert!(matches!(
            parse_csv_trace("time\n0\n1\n", "t", None),
            Err(CsvTraceError::NoVariables { .. })
        ));
        assert!(matches!(
            parse_csv_trace("", "t", None),
            Err(CsvTraceError::Header { .. })
        ));
    }
}

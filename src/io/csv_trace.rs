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
    #[error(
        "{place}: --period {period} is not a positive finite number of seconds; give the trace's sample period, e.g. --period 0.1"
    )]
    BadPeriod {
        /// The file the period was given for.
        place: String,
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
///
/// The dialect is that of the `csv` crate as this reader used it before (and as its tests
/// still use it, as the reference): `,` separates fields; a record ends at `\n`, `\r\n` or
/// a lone `\r`; empty lines are skipped; a line whose first byte is `#` is a comment up to
/// the next `\n`; a field that starts with `"` is quoted (`""` inside is one `"`, and
/// anything after the closing quote up to the next separator is kept as written); every
/// field is trimmed of whitespace (`str::trim`); the first record is the header and every
/// record must have as many fields as the header. Numbers are read by `str::parse::<f64>`
/// (correctly rounded) and must be finite.
///
/// Errors name the line on which the offending record starts, counting `\n`, `\r\n` and a
/// lone `\r` as one line break each (the `csv` crate named the line after the previous
/// record, which differs after empty or comment lines and in `\r\n` or `\r` files).
///
/// Speed: one pass over the bytes, no allocation per row (fields are slices of `text`;
/// only a quoted field is copied, into one buffer reused for every record).
pub fn parse_csv_trace(
    text: &str,
    name: &str,
    period: Option<f64>,
) -> Result<CsvTrace, CsvTraceError> {
    if let Some(p) = period
        && !(p.is_finite() && p > 0.0)
    {
        return Err(CsvTraceError::BadPeriod {
            place: name.to_owned(),
            period: p,
        });
    }
    let mut records = Records::new(text);
    let mut fields = Fields::default();
    let header: Vec<String> = match records.next_into(&mut fields) {
        Some(_) => (0..fields.len())
            .map(|k| fields.get(text, k).trim().to_owned())
            .collect(),
        None => Vec::new(),
    };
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
    let width = header.len();
    let time_col = header.iter().position(|h| h == "time");
    let mut data: Vec<Vec<f64>> = vec![Vec::new(); width];
    while let Some(at) = records.next_into(&mut fields) {
        if fields.len() != width {
            return Err(CsvTraceError::Malformed {
                place: format!("{name}:{}", at.line),
                message: format!(
                    "CSV error: record {} (line: {}, byte: {}): found record with {} fields, but the previous record has {width} fields",
                    at.record,
                    at.line,
                    at.byte,
                    fields.len()
                ),
            });
        }
        if at.record == 1 {
            // Room for the rows to come, estimated from the first one (the columns then
            // grow at most once or twice).
            let row = (records.pos - at.byte).max(1);
            let rows = (text.len() - at.byte) / row;
            for column in &mut data {
                column.reserve(rows + rows / 8 + 1);
            }
        }
        for (k, column) in data.iter_mut().enumerate() {
            let cell = trim(fields.get(text, k));
            match number(cell) {
                Some(v) => column.push(v),
                None => {
                    return Err(CsvTraceError::NotANumber {
                        place: format!("{name}:{}", at.line),
                        column: header[k].clone(),
                        text: cell.to_owned(),
                    });
                }
            }
        }
    }
    if data[0].is_empty() {
        return Err(CsvTraceError::Empty { place: name.into() });
    }
    let period = match (time_col, period) {
        (None, None) => return Err(CsvTraceError::NoPeriod { place: name.into() }),
        (None, Some(p)) => p,
        (Some(t), given) => {
            let from_time = uniform_period(&data[t], |row| line_of_row(text, row), name)?;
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

/// `s` without leading and trailing whitespace (`str::trim`), decided on the two end bytes
/// where they are printable ASCII (a cell as numbers are written).
fn trim(s: &str) -> &str {
    match s.as_bytes() {
        [first, .., last] if first.is_ascii_graphic() && last.is_ascii_graphic() => s,
        [only] if only.is_ascii_graphic() => s,
        _ => s.trim(),
    }
}

/// A cell's number: the grammar of `str::parse::<f64>` (sign, digits, point, exponent;
/// `inf` and `nan`, refused here as not finite), correctly rounded like it, by fast-float2
/// (the property `same_samples_and_errors_as_the_csv_crate` checks both bit for bit).
fn number(cell: &str) -> Option<f64> {
    fast_float2::parse::<f64, _>(cell)
        .ok()
        .filter(|v| v.is_finite())
}

/// Bytes that end an unquoted field: `,`, `\r`, `\n`.
const ENDS_FIELD: [bool; 256] = {
    let mut t = [false; 256];
    t[b',' as usize] = true;
    t[b'\r' as usize] = true;
    t[b'\n' as usize] = true;
    t
};

/// Where a record starts: its line (1-based), byte offset and index (the header is 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct RecordStart {
    line: u64,
    byte: usize,
    record: u64,
}

/// Where one field's text is: a slice of the input, or (a quoted field, unescaped) of the
/// shared buffer.
#[derive(Clone, Copy, Debug)]
enum Span {
    Text(usize, usize),
    Buffer(usize, usize),
}

/// The fields of the current record, reused from record to record.
#[derive(Default)]
struct Fields {
    spans: Vec<Span>,
    buffer: String,
}

impl Fields {
    fn len(&self) -> usize {
        self.spans.len()
    }

    /// Field `k`, untrimmed.
    fn get<'a>(&'a self, text: &'a str, k: usize) -> &'a str {
        match self.spans[k] {
            Span::Text(a, b) => &text[a..b],
            Span::Buffer(a, b) => &self.buffer[a..b],
        }
    }

    fn clear(&mut self) {
        self.spans.clear();
        self.buffer.clear();
    }
}

/// The records of a CSV text, one at a time (see [`parse_csv_trace`] for the dialect).
struct Records<'a> {
    text: &'a str,
    pos: usize,
    /// The line `pos` is on.
    line: u64,
    /// Records read so far.
    record: u64,
}

impl<'a> Records<'a> {
    fn new(text: &'a str) -> Self {
        Records {
            text,
            pos: 0,
            line: 1,
            record: 0,
        }
    }

    /// Counts the line breaks in `bytes[a..b]`: each `\n`, and each `\r` not followed by
    /// `\n` (the `\n` of a `\r\n` is the one counted, wherever it falls).
    fn count_breaks(&mut self, a: usize, b: usize) {
        let bytes = self.text.as_bytes();
        for i in a..b {
            match bytes[i] {
                b'\n' => self.line += 1,
                b'\r' if bytes.get(i + 1) != Some(&b'\n') => self.line += 1,
                _ => {}
            }
        }
    }

    /// The index of the first of `,`, `\r`, `\n` at or after `from` (the text's length if
    /// none): the end of an unquoted field.
    fn field_end(&self, from: usize) -> usize {
        let bytes = self.text.as_bytes();
        bytes[from..]
            .iter()
            .position(|&b| ENDS_FIELD[b as usize])
            .map_or(bytes.len(), |k| from + k)
    }

    /// Reads the next record into `fields`; `None` at the end of the text.
    fn next_into(&mut self, fields: &mut Fields) -> Option<RecordStart> {
        let bytes = self.text.as_bytes();
        // Empty lines and comment lines before the record.
        loop {
            match bytes.get(self.pos) {
                None => return None,
                Some(b'\n' | b'\r') => {
                    self.count_breaks(self.pos, self.pos + 1);
                    self.pos += 1;
                }
                Some(b'#') => {
                    // A comment ends only at `\n` (as in the csv crate), `\r` or not.
                    let end = bytes[self.pos..]
                        .iter()
                        .position(|&b| b == b'\n')
                        .map_or(bytes.len(), |k| self.pos + k + 1);
                    self.count_breaks(self.pos, end);
                    self.pos = end;
                }
                Some(_) => break,
            }
        }
        let start = RecordStart {
            line: self.line,
            byte: self.pos,
            record: self.record,
        };
        self.record += 1;
        fields.clear();
        loop {
            if bytes.get(self.pos) == Some(&b'"') {
                self.quoted_field(fields);
            } else {
                let end = self.field_end(self.pos);
                fields.spans.push(Span::Text(self.pos, end));
                self.pos = end;
            }
            match bytes.get(self.pos) {
                Some(b',') => self.pos += 1,
                Some(b'\r' | b'\n') => {
                    // The record's terminator: one byte (a `\n` after a `\r` is skipped as
                    // an empty line by the next call).
                    self.count_breaks(self.pos, self.pos + 1);
                    self.pos += 1;
                    return Some(start);
                }
                _ => return Some(start),
            }
        }
    }

    /// A field starting with `"` at `pos`: up to the closing quote (`""` is one `"`; line
    /// breaks and separators inside are kept), then, as the csv crate does, whatever follows
    /// up to the next separator or line break, verbatim. An unclosed quote runs to the end
    /// of the text.
    fn quoted_field(&mut self, fields: &mut Fields) {
        let bytes = self.text.as_bytes();
        let from = fields.buffer.len();
        self.pos += 1;
        loop {
            match bytes[self.pos..].iter().position(|&b| b == b'"') {
                None => {
                    fields.buffer.push_str(&self.text[self.pos..]);
                    self.count_breaks(self.pos, bytes.len());
                    self.pos = bytes.len();
                    break;
                }
                Some(k) => {
                    let quote = self.pos + k;
                    fields.buffer.push_str(&self.text[self.pos..quote]);
                    self.count_breaks(self.pos, quote);
                    self.pos = quote + 1;
                    if bytes.get(self.pos) == Some(&b'"') {
                        fields.buffer.push('"');
                        self.pos += 1;
                    } else {
                        let end = self.field_end(self.pos);
                        fields.buffer.push_str(&self.text[self.pos..end]);
                        self.pos = end;
                        break;
                    }
                }
            }
        }
        fields.spans.push(Span::Buffer(from, fields.buffer.len()));
    }
}

/// The line data row `row` (0 = the first after the header) starts on; for error messages
/// only, so it reads the text again rather than keeping a line per row.
fn line_of_row(text: &str, row: usize) -> u64 {
    let mut records = Records::new(text);
    let mut fields = Fields::default();
    let mut line = 0;
    for _ in 0..=row + 1 {
        match records.next_into(&mut fields) {
            Some(at) => line = at.line,
            None => break,
        }
    }
    line
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= SPACING_TOLERANCE * a.abs().max(b.abs())
}

/// The common step of a time column, `None` for a single sample (no step to read).
fn uniform_period(
    times: &[f64],
    line_of_row: impl Fn(usize) -> u64,
    name: &str,
) -> Result<Option<f64>, CsvTraceError> {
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
                place: format!("{name}:{}", line_of_row(k + 1)),
                previous: w[0],
                time: w[1],
            });
        }
        if !close(step, first) {
            return Err(CsvTraceError::NonUniform {
                place: format!("{name}:{}", line_of_row(k + 1)),
                step,
                first,
            });
        }
    }
    Ok(Some(mean))
}

/// The reader as it was before it was rewritten for speed, on the `csv` crate: the
/// reference of the property `same_samples_and_errors_as_the_csv_crate`. Besides the
/// result, the index of the record an error is about (the header is 0), so that the test
/// can check the line the new reader names.
#[cfg(test)]
mod reference {
    use super::{CsvTrace, CsvTraceError, close};

    pub fn parse(
        text: &str,
        name: &str,
        period: Option<f64>,
    ) -> Result<CsvTrace, (CsvTraceError, Option<u64>)> {
        if let Some(p) = period
            && !(p.is_finite() && p > 0.0)
        {
            return Err((
                CsvTraceError::BadPeriod {
                    place: name.to_owned(),
                    period: p,
                },
                None,
            ));
        }
        // One departure from the old reader: csv-core's DFA makes a comment that the text
        // ends in without a line break an empty record (its NFA does not); a final `\n`
        // changes nothing else (it ends the last record, or is trimmed from an unclosed
        // quoted field).
        let text = if text.ends_with('\n') {
            text.to_owned()
        } else {
            format!("{text}\n")
        };
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let malformed = |e: csv::Error| {
            let line = e.position().map(|p| p.line()).unwrap_or(1);
            let record = e.position().map(|p| p.record());
            (
                CsvTraceError::Malformed {
                    place: format!("{name}:{line}"),
                    message: e.to_string(),
                },
                record,
            )
        };
        let header: Vec<String> = reader
            .headers()
            .map_err(malformed)?
            .iter()
            .map(str::to_owned)
            .collect();
        let header_place = format!("{name}:1");
        let header_error = |message: String| {
            Err((
                CsvTraceError::Header {
                    place: header_place.clone(),
                    message,
                },
                Some(0),
            ))
        };
        if header.is_empty() || header.iter().all(String::is_empty) {
            return header_error(
                "missing header row; the first line must name the columns, e.g. `time,x,y`".into(),
            );
        }
        for (k, h) in header.iter().enumerate() {
            if h.is_empty() {
                return header_error(format!("column {} has an empty name", k + 1));
            }
            if header[..k].contains(h) {
                return header_error(format!("column `{h}` appears twice"));
            }
        }
        let time_col = header.iter().position(|h| h == "time");
        let mut data: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
        let mut lines: Vec<(u64, u64)> = Vec::new();
        for record in reader.records() {
            let record = record.map_err(malformed)?;
            let pos = record.position().expect("a record read has a position");
            let (line, index) = (pos.line(), pos.record());
            for (k, cell) in record.iter().enumerate() {
                let value: f64 = cell
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite())
                    .ok_or_else(|| {
                        (
                            CsvTraceError::NotANumber {
                                place: format!("{name}:{line}"),
                                column: header[k].clone(),
                                text: cell.to_owned(),
                            },
                            Some(index),
                        )
                    })?;
                data[k].push(value);
            }
            lines.push((line, index));
        }
        let plain = |e: CsvTraceError| (e, None);
        if lines.is_empty() {
            return Err(plain(CsvTraceError::Empty { place: name.into() }));
        }
        let period = match (time_col, period) {
            (None, None) => return Err(plain(CsvTraceError::NoPeriod { place: name.into() })),
            (None, Some(p)) => p,
            (Some(t), given) => {
                let from_time = uniform_period(&data[t], &lines, name)?;
                match (from_time, given) {
                    (Some(ft), Some(g)) if !close(ft, g) => {
                        return Err(plain(CsvTraceError::PeriodMismatch {
                            place: name.into(),
                            from_time: ft,
                            given: g,
                        }));
                    }
                    (_, Some(g)) => g,
                    (Some(ft), None) => ft,
                    (None, None) => {
                        return Err(plain(CsvTraceError::OneSample { place: name.into() }));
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
            return Err(plain(CsvTraceError::NoVariables { place: name.into() }));
        }
        Ok(CsvTrace { period, columns })
    }

    fn uniform_period(
        times: &[f64],
        lines: &[(u64, u64)],
        name: &str,
    ) -> Result<Option<f64>, (CsvTraceError, Option<u64>)> {
        if times.len() < 2 {
            return Ok(None);
        }
        let first = times[1] - times[0];
        let mean = (times[times.len() - 1] - times[0]) / (times.len() - 1) as f64;
        for (k, w) in times.windows(2).enumerate() {
            let step = w[1] - w[0];
            let (line, index) = lines[k + 1];
            if step.is_nan() || step <= 0.0 {
                return Err((
                    CsvTraceError::NotIncreasing {
                        place: format!("{name}:{line}"),
                        previous: w[0],
                        time: w[1],
                    },
                    Some(index),
                ));
            }
            if !close(step, first) {
                return Err((
                    CsvTraceError::NonUniform {
                        place: format!("{name}:{line}"),
                        step,
                        first,
                    },
                    Some(index),
                ));
            }
        }
        Ok(Some(mean))
    }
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

    /// The line named is the one the offending record starts on, after empty and comment
    /// lines, in `\r\n` and `\r` files and after a quoted line break (the csv crate named
    /// lines 3, 2, 1 and 3 here).
    #[test]
    fn errors_name_the_line_of_the_record() {
        for (text, line) in [
            ("time,x\n0,1\n\n1,abc\n", 4),
            ("time,x\r\n0,1\r\n1,abc\r\n", 3),
            ("time,x\r0,1\r1,abc\r", 3),
            ("time,x\n# c\n0,\"1\n\"\n1,abc\n", 5),
        ] {
            let e = parse_csv_trace(text, "t.csv", None).unwrap_err();
            assert!(matches!(e, CsvTraceError::NotANumber { .. }), "{e}");
            assert!(
                e.to_string().starts_with(&format!("t.csv:{line},")),
                "{text:?}: {e}"
            );
        }
        let e = parse_csv_trace("time,x\r\n0,1\r\n1,1\r\n\r\n3,1\r\n", "t.csv", None).unwrap_err();
        assert!(matches!(e, CsvTraceError::NonUniform { .. }), "{e}");
        assert!(e.to_string().starts_with("t.csv:5:"), "{e}");
    }

    /// A comment on the last line without a line break is a comment (csv-core's DFA made it
    /// an empty record), quoted cells are numbers, and `""` is a quote.
    #[test]
    fn comments_and_quotes() {
        let t = parse_csv_trace("x\n1\n# end", "t", Some(1.0)).unwrap();
        assert_eq!(t.columns[0].1, vec![1.0]);
        let t = parse_csv_trace("\"x\",y\n\" 1.5 \",2\n", "t", Some(1.0)).unwrap();
        assert_eq!(
            t.columns,
            vec![("x".into(), vec![1.5]), ("y".into(), vec![2.0])]
        );
        let e = parse_csv_trace("x\n\"1\"\"\"\n", "t", Some(1.0)).unwrap_err();
        assert!(
            e.to_string().contains("`1\"` is not a finite number"),
            "{e}"
        );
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

    /// Bit-identical samples and period, the same kind of error and, where the csv crate
    /// named the right line, the same message.
    fn agree(text: &str, period: Option<f64>, messages_too: bool) -> Result<(), TestCaseError> {
        let ours = parse_csv_trace(text, "t.csv", period);
        let theirs = reference::parse(text, "t.csv", period);
        match (&ours, &theirs) {
            (Ok(a), Ok(b)) => {
                prop_assert_eq!(a.period.to_bits(), b.period.to_bits());
                prop_assert_eq!(a.columns.len(), b.columns.len());
                for ((na, va), (nb, vb)) in a.columns.iter().zip(&b.columns) {
                    prop_assert_eq!(na, nb);
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    prop_assert_eq!(bits(va), bits(vb));
                }
            }
            (Err(a), Err((b, _))) => {
                prop_assert_eq!(
                    std::mem::discriminant(a),
                    std::mem::discriminant(b),
                    "ours: {}\nreference: {}",
                    a,
                    b
                );
                if messages_too {
                    prop_assert_eq!(a.to_string(), b.to_string());
                }
            }
            _ => prop_assert!(
                false,
                "ours {:?}, reference {:?}",
                ours.as_ref().map(|_| ()),
                theirs.as_ref().map(|_| ()).map_err(|(e, _)| e.to_string())
            ),
        }
        Ok(())
    }

    /// The place an error names, as a line number.
    fn line_named(e: &CsvTraceError) -> Option<u64> {
        let place = match e {
            CsvTraceError::Malformed { place, .. }
            | CsvTraceError::NotANumber { place, .. }
            | CsvTraceError::NotIncreasing { place, .. }
            | CsvTraceError::NonUniform { place, .. } => place,
            _ => return None,
        };
        place.rsplit(':').next()?.parse().ok()
    }

    /// A generated CSV text, with the byte offset at which each record starts.
    #[derive(Clone, Debug)]
    struct Generated {
        text: String,
        starts: Vec<usize>,
        /// No `\r`, no empty or comment line, no line break inside a quoted field: the
        /// csv crate's line numbers are right on such a text.
        clean: bool,
    }

    fn number_text() -> impl Strategy<Value = String> {
        prop_oneof![
            any::<f64>().prop_map(|v| format!("{v}")),
            any::<f64>().prop_map(|v| format!("{v:e}")),
            (-1.0e6..1.0e6f64).prop_map(|v| format!("{v:E}")),
            (-1000i64..1000).prop_map(|v| v.to_string()),
            (-100i64..100, 0u32..1000).prop_map(|(a, b)| format!("{a}.{b:03}")),
            prop::sample::select(vec![
                ".5",
                "1.",
                "+2",
                "-0",
                "-0.0",
                "1e5",
                "1E-3",
                "+.5e+2",
                "00012",
                "4.9e-324",
                "1.7976931348623157e308",
                "2.2250738585072011e-308",
                "1.7976931348623159e308",
                "0e999999999999999999",
                "1e-999999999999999999",
                "123456789012345678901234567890",
                "0.000000000000000000000000000001e30",
                "9007199254740993",
                "2.5E-0",
                "1e+0308",
                "-.0e-0",
                "+1.e1",
                "1e-325",
                "0.1000000000000000055511151231257827021181583404541015625",
                "1.00000000000000011102230246251565404236316680908203125",
                "2.47032822920623272088e-324",
                "1E",
                "1e-",
                ".e1",
                "+-1",
                "0.e",
                "1.5e3.2",
            ])
            .prop_map(str::to_owned),
        ]
    }

    fn bad_text() -> impl Strategy<Value = String> {
        prop::sample::select(vec![
            "abc",
            "",
            "nan",
            "NaN",
            "inf",
            "-inf",
            "infinity",
            "1e400",
            "-1e999",
            ".",
            "-",
            "+",
            "e5",
            "1e",
            "1e+",
            "0x10",
            "1_000",
            "1.2.3",
            "--1",
            "\u{a0}1",
            "1\u{3000}",
            "\u{feff}1",
            "\u{85}2",
            "1 2",
            "#1",
            "\"",
        ])
        .prop_map(str::to_owned)
    }

    /// A cell as written: plain, padded, quoted (with a `""`, a separator or a line break
    /// inside, or text after the closing quote).
    fn cell_text(core: impl Strategy<Value = String>) -> impl Strategy<Value = String> {
        (core, 0..9u8).prop_map(|(c, how)| match how {
            0..=3 => c,
            4 => format!("  {c}\t"),
            5 => format!("\"{c}\""),
            6 => format!("\" {c} \""),
            7 => format!("\"{c}\n\""),
            _ => format!("\"{}\"", c.replace('"', "\"\"")),
        })
    }

    fn cell() -> impl Strategy<Value = String> {
        prop_oneof![12 => cell_text(number_text()), 1 => cell_text(bad_text()), 1 => Just("\"1\"x".to_owned()), 1 => Just("\"1,5\"".to_owned())]
    }

    /// Header names: `time` and signals, sometimes padded, empty or repeated.
    fn header() -> impl Strategy<Value = Vec<String>> {
        prop::collection::vec(
            prop::sample::select(vec!["time", "x", "y", " x", "y ", "time", "\"x\"", ""]),
            1..4,
        )
        .prop_map(|v| v.into_iter().map(str::to_owned).collect())
    }

    prop_compose! {
        fn generated()(
            header in header(),
            rows in prop::collection::vec(
                (prop::collection::vec(cell(), 4), 0..20u8, 0..12u8, 0..10u8, prop::sample::select(vec!["\n", "\n", "\n", "\r\n", "\r"])),
                0..7,
            ),
            dt in prop::sample::select(vec![1.0, 0.5, 0.1, 0.001, 3.0]),
            lead in 0..6u8,
            header_end in prop::sample::select(vec!["\n", "\r\n", "\r"]),
            last_end in any::<bool>(),
        ) -> Generated {
            let mut text = String::new();
            let mut starts = Vec::new();
            let mut clean = true;
            let mut cut = None;
            let line = |text: &mut String, starts: &mut Vec<usize>, body: String, end: &str, clean: &mut bool| {
                // A record, unless the line is empty or a comment (skipped by both readers).
                if !body.is_empty() && !body.starts_with('#') {
                    starts.push(text.len());
                } else {
                    *clean = false;
                }
                if end != "\n" || body.contains('\r') {
                    *clean = false;
                }
                text.push_str(&body);
                text.push_str(end);
            };
            if lead == 0 {
                line(&mut text, &mut starts, "# a comment".into(), "\n", &mut clean);
            } else if lead == 1 {
                line(&mut text, &mut starts, String::new(), "\n", &mut clean);
            }
            line(&mut text, &mut starts, header.join(","), header_end, &mut clean);
            let n = rows.len();
            for (r, (cells, time_how, ragged, extra, end)) in rows.into_iter().enumerate() {
                let mut body: Vec<String> = header
                    .iter()
                    .zip(cells.iter().cycle())
                    .enumerate()
                    .map(|(k, (h, c))| {
                        if h.trim() == "time" && time_how < 17 {
                            // A time cell: uniform, or (rarely) a gap or a repeat.
                            let t = match time_how {
                                15 => (r + 1) as f64 * dt,
                                16 => r.saturating_sub(1) as f64 * dt,
                                _ => r as f64 * dt,
                            };
                            if k % 2 == 0 { format!("{t}") } else { format!(" {t} ") }
                        } else {
                            c.clone()
                        }
                    })
                    .collect();
                match ragged {
                    0 => { body.pop(); }
                    1 => body.push("1".into()),
                    _ => {}
                }
                let body = body.join(",");
                if body.contains('\n') {
                    clean = false;
                }
                // An unclosed quote (an odd count, among the cells generated) runs over the
                // lines after it: the record starts are known only before it.
                // So does a comment (a row whose first cell starts with `#`) past its first
                // `\n`, or past a `\r` line end.
                let long_comment = body.starts_with('#') && (body.contains('\n') || !end.contains('\n'));
                if (long_comment || body.matches('"').count() % 2 == 1) && cut.is_none() {
                    cut = Some(starts.len());
                }
                let end = if r + 1 == n && !last_end { "" } else { end };
                line(&mut text, &mut starts, body, end, &mut clean);
                match extra {
                    0 => line(&mut text, &mut starts, String::new(), "\n", &mut clean),
                    1 => line(&mut text, &mut starts, "#,,".into(), "\r\n", &mut clean),
                    _ => {}
                }
            }
            starts.truncate(cut.unwrap_or(usize::MAX));
            Generated { text, starts, clean }
        }
    }

    /// Line breaks as the error messages count them, by an independent rule: `\r\n`, then
    /// `\r`, then `\n`.
    fn line_of_byte(text: &str, byte: usize) -> u64 {
        1 + text[..byte]
            .replace("\r\n", "\n")
            .replace('\r', "\n")
            .matches('\n')
            .count() as u64
    }

    fn config() -> ProptestConfig {
        ProptestConfig {
            cases: std::env::var("PROPTEST_CASES")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(512),
            failure_persistence: Some(Box::new(
                proptest::test_runner::FileFailurePersistence::Direct(concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/counterexamples/proptest/csv_trace.txt"
                )),
            )),
            ..ProptestConfig::default()
        }
    }

    use proptest::prelude::*;

    proptest! {
        #![proptest_config(config())]

        /// The reader against the csv crate on traces as people write them (and get them
        /// wrong): the same samples to the bit, the same kind of error, the same message
        /// where the csv crate named the right line, and the line named is the one the
        /// offending record starts on.
        #[test]
        fn same_samples_and_errors_as_the_csv_crate(
            g in generated(),
            period in prop::sample::select(vec![None, None, Some(1.0), Some(0.5), Some(-1.0)]),
        ) {
            agree(&g.text, period, g.clean)?;
            if let (Err(e), Err((_, Some(record)))) =
                (parse_csv_trace(&g.text, "t.csv", period), reference::parse(&g.text, "t.csv", period))
                && let Some(line) = line_named(&e)
                && let Some(&start) = g.starts.get(record as usize)
            {
                prop_assert_eq!(line, line_of_byte(&g.text, start), "{}", e);
            }
        }

        /// On any text over the bytes that matter to the dialect: the same samples and the
        /// same kind of error as the csv crate.
        #[test]
        fn same_as_the_csv_crate_on_any_text(
            text in prop::collection::vec(
                prop::sample::select(vec!["1", "2.5", "e", "-", ".", ",", ",", "\"", "\n", "\n", "\r", "#", " ", "x", "time", "\u{a0}"]),
                0..40,
            ).prop_map(|v| v.concat()),
            period in prop::sample::select(vec![None, Some(1.0)]),
        ) {
            let clean = !text.contains(['\r', '"', '#']) && !text.starts_with('\n') && !text.contains("\n\n");
            agree(&text, period, clean)?;
        }
    }
}

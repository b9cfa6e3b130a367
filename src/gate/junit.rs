//! JUnit XML of a gate run, as CI systems read it (GitLab, Jenkins, GitHub test
//! reporters): one `testsuite` per scenario, one `testcase` per check; a check that is not
//! `certified` is a `failure` carrying the verdict, the figures, the report and the
//! commands that replay its counterexamples; a scenario that could not be certified is one
//! `error` testcase. The elements and attributes the common JUnit schema (the Ant/Jenkins
//! `JUnit.xsd`) requires are all written: `testsuite` with `name`, `package`, `id`,
//! `timestamp`, `hostname`, `tests`, `failures`, `errors`, `time`, its `properties`,
//! `system-out` and `system-err`; `testcase` with `name`, `classname`, `time`; `failure` and
//! `error` with `message` and `type`; and no attribute that schema does not declare (so
//! `testsuites` carries none: the totals are the sum of its suites).

use std::fmt::Write as _;

use super::{GateReport, Outcome, ScenarioResult};
use crate::certify::{Verdict, verdict_word};

/// Where and when the run happened (the schema requires both on every testsuite).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JunitMeta {
    /// `YYYY-MM-DDTHH:MM:SS`, UTC, no zone (the schema's pattern).
    pub timestamp: String,
    /// The machine's name.
    pub hostname: String,
}

impl JunitMeta {
    /// The current time (UTC) and the machine's name (`HOSTNAME`, `/etc/hostname`, else
    /// `localhost`).
    pub fn now() -> JunitMeta {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let hostname = std::env::var("HOSTNAME")
            .ok()
            .or_else(|| std::fs::read_to_string("/etc/hostname").ok())
            .map(|h| h.trim().to_owned())
            .filter(|h| !h.is_empty() && !h.contains(char::is_whitespace))
            .unwrap_or_else(|| "localhost".to_owned());
        JunitMeta {
            timestamp: utc_timestamp(secs),
            hostname,
        }
    }
}

/// `YYYY-MM-DDTHH:MM:SS` of `secs` seconds after the Unix epoch (UTC; the proleptic
/// Gregorian calendar, by the days-from-civil inverse).
pub fn utc_timestamp(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// Text for an XML attribute or element: the five special characters escaped, and the
/// characters XML 1.0 does not allow (controls other than tab, newline, return) replaced
/// by `?`.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(c),
            c if (c as u32) < 0x20 || c == '\u{fffe}' || c == '\u{ffff}' => out.push('?'),
            c => out.push(c),
        }
    }
    out
}

/// The testcases of one scenario: `(name, failure or error)`, the second as
/// `(element, type, message, body)`.
type Case = (String, Option<(&'static str, String, String, String)>);

fn cases(r: &ScenarioResult) -> Vec<Case> {
    match &r.outcome {
        Outcome::Error { message } => vec![(
            "scenario".to_owned(),
            Some((
                "error",
                "input-error".to_owned(),
                message.lines().next().unwrap_or("").to_owned(),
                format!("{message}\n\nfile: {}", r.path.display()),
            )),
        )],
        Outcome::Checked { certification, .. } => certification
            .checks
            .iter()
            .map(|c| {
                let failure = (c.verdict != Verdict::Certified).then(|| {
                    let mut body = format!(
                        "{}: {} ({})\n",
                        c.name,
                        verdict_word(c.verdict),
                        r.path.display()
                    );
                    for f in &c.figures {
                        body += &format!("- {f}\n");
                    }
                    body += "\n";
                    for s in r.next_steps() {
                        body += &format!("{s}\n");
                    }
                    (
                        "failure",
                        verdict_word(c.verdict).to_owned(),
                        format!(
                            "{}: {}: {}",
                            c.name,
                            verdict_word(c.verdict),
                            c.figures.join("; ")
                        ),
                        body,
                    )
                });
                (c.name.to_owned(), failure)
            })
            .collect(),
    }
}

/// The JUnit XML document of a gate run.
pub fn junit_xml(report: &GateReport, meta: &JunitMeta) -> String {
    let all: Vec<Vec<Case>> = report.results.iter().map(cases).collect();
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites>\n");
    for (id, (r, cases)) in report.results.iter().zip(&all).enumerate() {
        let n = |kind: &str| {
            cases
                .iter()
                .filter(|(_, f)| f.as_ref().is_some_and(|f| f.0 == kind))
                .count()
        };
        let _ = writeln!(
            x,
            "  <testsuite name=\"{}\" package=\"hclbf.gate\" id=\"{id}\" timestamp=\"{}\" hostname=\"{}\" tests=\"{}\" failures=\"{}\" errors=\"{}\" time=\"{:.3}\">",
            esc(&r.name),
            esc(&meta.timestamp),
            esc(&meta.hostname),
            cases.len(),
            n("failure"),
            n("error"),
            r.seconds
        );
        let _ = writeln!(x, "    <properties>");
        let _ = writeln!(
            x,
            "      <property name=\"file\" value=\"{}\"/>",
            esc(&r.path.display().to_string())
        );
        let _ = writeln!(
            x,
            "      <property name=\"verdict\" value=\"{}\"/>",
            r.word()
        );
        if let Outcome::Checked { report, .. } = &r.outcome {
            let _ = writeln!(
                x,
                "      <property name=\"report\" value=\"{}\"/>",
                esc(&report.dir.join("report.md").display().to_string())
            );
        }
        let _ = writeln!(x, "    </properties>");
        for (name, failure) in cases {
            let head = format!(
                "    <testcase name=\"{}\" classname=\"hclbf.gate.{}\" time=\"0\"",
                esc(name),
                esc(&r.name)
            );
            match failure {
                None => {
                    let _ = writeln!(x, "{head}/>");
                }
                Some((elem, kind, message, body)) => {
                    let _ = writeln!(
                        x,
                        "{head}>\n      <{elem} message=\"{}\" type=\"{}\">{}</{elem}>\n    </testcase>",
                        esc(message),
                        esc(kind),
                        esc(body)
                    );
                }
            }
        }
        let _ = writeln!(x, "    <system-out/>\n    <system-err/>\n  </testsuite>");
    }
    x.push_str("</testsuites>\n");
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_are_utc_calendar_dates() {
        assert_eq!(utc_timestamp(0), "1970-01-01T00:00:00");
        // 2000-02-29 (a leap day of a century leap year), 12:34:56.
        assert_eq!(utc_timestamp(951_827_696), "2000-02-29T12:34:56");
        assert_eq!(utc_timestamp(1_735_689_599), "2024-12-31T23:59:59");
    }

    #[test]
    fn escaping_leaves_no_markup_and_no_forbidden_character() {
        assert_eq!(
            esc("a<b & \"c\" 'd'>\u{1}\n"),
            "a&lt;b &amp; &quot;c&quot; &apos;d&apos;&gt;?\n"
        );
    }
}

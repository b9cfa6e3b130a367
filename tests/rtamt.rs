//! Differential test against RTAMT 0.4.10's offline discrete-time robustness.
//!
//! The fixtures under `tests/fixtures/rtamt/` were produced by `scripts/rtamt_fixtures.py`
//! (seeded; `--check` verifies they are current). Each case holds a formula in our syntax,
//! the same formula in RTAMT's syntax, a trace (period + columns) and RTAMT's robustness at
//! every sample, `"inf"`/`"-inf"` standing for the infinities. No Python is needed here.
//! The formulas are fully parenthesised, except in `precedence.json`, whose probes are
//! unparenthesised on purpose and also carry RTAMT's robustness of both groupings.
//! Background, RTAMT's conventions and every known divergence: `docs/RTAMT.md`.
//!
//! Tolerance: 1e-9 absolute on finite values. Both sides only ever compute `x - c`,
//! `c - x`, `|x - c|`, negation, `min` and `max` on values of magnitude <= ~3, so any
//! correct implementation agrees to the last bit; 1e-9 merely leaves room for an
//! implementation that evaluates `c - x` as `-(x - c)` or similar rearrangements.
//! Infinities must match exactly (same sign).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use hclbf::stl::{self, CmpOp, Formula, TimeInterval, Trace};
use serde::Deserialize;

/// The fewest cases the fixtures may hold: guards against an empty or truncated fixture
/// directory turning this test into a vacuous pass.
const MIN_CASES: usize = 300;

/// Absolute tolerance on finite robustness values (see the module doc).
const TOL: f64 = 1e-9;

/// Cases where we read text differently from RTAMT on purpose. None at present: our
/// grammar follows RTAMT's precedence (docs/STL.md), including `until` binding tighter than
/// `and`/`or`/`implies`. An entry here must name an existing case where we really differ.
const KNOWN_DIVERGENCES: [(&str, &str); 0] = [];

/// Cases where we deliberately differ from RTAMT, with the reason. Each entry must name an
/// existing case, and we must really differ there (otherwise the entry is stale and the
/// test fails), so the list can neither hide agreement nor rot. A precedence probe listed
/// here must moreover match RTAMT's robustness of the *other* grouping exactly, so the
/// difference is proven to be the parse alone. Keep in sync with `docs/RTAMT.md`.
fn known_divergence(id: &str) -> Option<&'static str> {
    KNOWN_DIVERGENCES
        .iter()
        .find(|(case, _)| *case == id)
        .map(|(_, why)| *why)
}

#[derive(Deserialize)]
struct FixtureFile {
    rtamt: String,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    id: String,
    formula: String,
    rtamt_formula: String,
    period: f64,
    signals: BTreeMap<String, Vec<f64>>,
    robustness: Vec<Value>,
    /// Precedence probes only: the two fully parenthesised readings of `formula`.
    groupings: Option<Groupings>,
    /// Precedence probes only: RTAMT's robustness of each reading.
    grouping_robustness: Option<GroupingRobustness>,
    /// Precedence probes only: `"left"`/`"right"`, or null if both readings are equivalent.
    rtamt_reads_as: Option<String>,
}

#[derive(Deserialize)]
struct Groupings {
    left: String,
    right: String,
}

#[derive(Deserialize)]
struct GroupingRobustness {
    left: Vec<Value>,
    right: Vec<Value>,
}

/// A robustness value as stored: a JSON number, or `"inf"` / `"-inf"`.
#[derive(Deserialize)]
#[serde(untagged)]
enum Value {
    Num(f64),
    Str(String),
}

impl Value {
    fn to_f64(&self, id: &str) -> f64 {
        match self {
            Value::Num(v) => *v,
            Value::Str(s) if s == "inf" => f64::INFINITY,
            Value::Str(s) if s == "-inf" => f64::NEG_INFINITY,
            Value::Str(s) => {
                panic!("case {id}: robustness entry {s:?} is neither a number nor ±inf")
            }
        }
    }
}

struct Loaded {
    file: String,
    case: Case,
    expected: Vec<f64>,
}

fn fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/rtamt")
}

fn load() -> Vec<Loaded> {
    let dir = fixture_dir();
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| {
            panic!(
                "cannot read {}: {e}; regenerate with `python3 scripts/rtamt_fixtures.py`",
                dir.display()
            )
        })
        .map(|entry| entry.expect("readable directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    let mut out = Vec::new();
    for path in paths {
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let parsed: FixtureFile = serde_json::from_str(&text)
            .unwrap_or_else(|e| panic!("{} is not a fixture file: {e}", path.display()));
        assert_eq!(
            parsed.rtamt,
            "0.4.10",
            "{}: unexpected RTAMT version",
            path.display()
        );
        let file = path.file_name().unwrap().to_string_lossy().into_owned();
        for case in parsed.cases {
            let expected: Vec<f64> = case.robustness.iter().map(|v| v.to_f64(&case.id)).collect();
            out.push(Loaded {
                file: file.clone(),
                case,
                expected,
            });
        }
    }
    assert!(
        out.len() >= MIN_CASES,
        "only {} RTAMT cases found in {} (need >= {MIN_CASES}); regenerate with \
         `python3 scripts/rtamt_fixtures.py`",
        out.len(),
        dir.display()
    );
    out
}

fn trace_of(case: &Case) -> Trace {
    let columns = case
        .signals
        .iter()
        .map(|(name, values)| (name.clone(), values.clone()))
        .collect();
    Trace::new(case.period, columns)
        .unwrap_or_else(|e| panic!("case {}: the fixture trace is rejected: {e}", case.id))
}

fn agree(ours: f64, rtamt: f64) -> bool {
    if ours.is_infinite() || rtamt.is_infinite() {
        ours == rtamt
    } else {
        (ours - rtamt).abs() <= TOL
    }
}

/// Evaluates one case against RTAMT's values; `Err` describes every disagreement.
fn check(l: &Loaded) -> Result<(), String> {
    check_against(l, &l.expected, "RTAMT")
}

/// Evaluates one case against `expected`; `Err` describes every disagreement (or the
/// failure to evaluate).
fn check_against(l: &Loaded, expected: &[f64], whose: &str) -> Result<(), String> {
    let c = &l.case;
    let where_ = format!(
        "case {} ({}): formula `{}` (RTAMT: `{}`), period {}",
        c.id, l.file, c.formula, c.rtamt_formula, c.period
    );
    let f = stl::parse(&c.formula).map_err(|e| format!("{where_}: our parser rejects it: {e}"))?;
    let rob = stl::robustness(&f, &trace_of(c))
        .map_err(|e| format!("{where_}: evaluation fails: {e}"))?;
    if rob.len() != expected.len() {
        return Err(format!(
            "{where_}: we return {} values, {whose} {}",
            rob.len(),
            expected.len()
        ));
    }
    let bad: Vec<String> = rob
        .iter()
        .zip(expected)
        .enumerate()
        .filter(|(_, (o, r))| !agree(**o, **r))
        .map(|(i, (o, r))| format!("index {i}: ours {o}, {whose} {r}"))
        .collect();
    if bad.is_empty() {
        Ok(())
    } else {
        Err(format!("{where_}: {}", bad.join("; ")))
    }
}

#[test]
fn robustness_agrees_with_rtamt_at_every_index() {
    let cases = load();
    let mut failures = Vec::new();
    let mut diverged_as_documented = 0;
    for l in &cases {
        match (check(l), known_divergence(&l.case.id)) {
            (Ok(()), None) => {}
            (Err(msg), None) => failures.push(msg),
            (Err(_), Some(why)) => {
                diverged_as_documented += 1;
                if let Err(msg) = matches_the_other_grouping(l) {
                    failures.push(format!("{msg} (listed as a known divergence: {why})"));
                }
            }
            (Ok(()), Some(why)) => failures.push(format!(
                "case {} is listed as a known divergence ({why}) but now agrees with RTAMT: \
                 remove the entry",
                l.case.id
            )),
        }
    }
    for (id, _) in KNOWN_DIVERGENCES {
        assert!(
            cases.iter().any(|l| l.case.id == id),
            "the known divergences name case {id}, which no fixture holds"
        );
    }
    assert!(
        failures.is_empty(),
        "{} of {} RTAMT cases disagree:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    assert_eq!(diverged_as_documented, KNOWN_DIVERGENCES.len());
}

/// RTAMT's robustness of the grouping RTAMT does *not* read a precedence probe as.
fn other_grouping(l: &Loaded) -> Result<(&str, Vec<f64>), String> {
    let c = &l.case;
    let (Some(g), Some(r), Some(reads)) = (&c.groupings, &c.grouping_robustness, &c.rtamt_reads_as)
    else {
        return Err(format!(
            "case {}: not a precedence probe with two distinct readings",
            c.id
        ));
    };
    let (text, values) = match reads.as_str() {
        "left" => (&g.right, &r.right),
        "right" => (&g.left, &r.left),
        other => return Err(format!("case {}: rtamt_reads_as is {other:?}", c.id)),
    };
    Ok((text, values.iter().map(|v| v.to_f64(&c.id)).collect()))
}

fn matches_the_other_grouping(l: &Loaded) -> Result<(), String> {
    let (text, values) = other_grouping(l)?;
    check_against(l, &values, &format!("RTAMT on `{text}`"))
}

/// Precedence probes: unparenthesised text must parse to RTAMT's reading (checked as trees,
/// against our parse of RTAMT's fully parenthesised grouping), except for the documented
/// `until` precedence difference, where it must parse to the other grouping.
#[test]
fn unparenthesised_text_groups_like_rtamt() {
    let mut probes = 0;
    for l in load() {
        let c = &l.case;
        let (Some(g), Some(reads)) = (&c.groupings, &c.rtamt_reads_as) else {
            continue;
        };
        probes += 1;
        let ours = stl::parse(&c.formula).unwrap_or_else(|e| panic!("case {}: {e}", c.id));
        let (theirs, other) = match reads.as_str() {
            "left" => (&g.left, &g.right),
            "right" => (&g.right, &g.left),
            x => panic!("case {}: rtamt_reads_as is {x:?}", c.id),
        };
        let want = if known_divergence(&c.id).is_some() {
            other
        } else {
            theirs
        };
        let want_tree = stl::parse(&want.replace("!==", "!="))
            .unwrap_or_else(|e| panic!("case {} `{want}`: {e}", c.id));
        assert_eq!(
            ours, want_tree,
            "case {}: we read `{}` as `{ours}`, expected `{want}` (RTAMT reads `{theirs}`)",
            c.id, c.formula
        );
    }
    assert!(
        probes >= 30,
        "only {probes} precedence probes with distinct readings"
    );
}

/// Where RTAMT's robustness is nonzero its sign decides satisfaction (the soundness of
/// quantitative semantics), so our Boolean verdict must match it there. At robustness 0
/// the verdict depends on strictness (`>` vs `>=`), which robustness cannot express.
#[test]
fn satisfaction_matches_the_sign_of_rtamt_robustness() {
    let mut failures = Vec::new();
    let mut checked = 0usize;
    for l in load() {
        if known_divergence(&l.case.id).is_some() {
            continue;
        }
        let c = &l.case;
        let f = stl::parse(&c.formula).unwrap_or_else(|e| panic!("case {}: {e}", c.id));
        let sat = stl::satisfied(&f, &trace_of(c)).unwrap_or_else(|e| panic!("case {}: {e}", c.id));
        assert_eq!(
            sat.len(),
            l.expected.len(),
            "case {}: satisfied() length",
            c.id
        );
        for (i, (&s, &r)) in sat.iter().zip(&l.expected).enumerate() {
            if r != 0.0 {
                checked += 1;
                if s != (r > 0.0) {
                    failures.push(format!(
                        "case {} `{}` index {i}: satisfied = {s} but RTAMT robustness is {r}",
                        c.id, c.formula
                    ));
                }
            }
        }
    }
    assert!(
        checked > 1000,
        "only {checked} nonzero-robustness samples checked"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Our spelling variants (`G`/`always`, `&`/`and`, `[a:b]`/`[a,b]`, `c <= x`/`x >= c`, ...)
/// must denote the same tree as RTAMT's canonical spelling of the same case; RTAMT's only
/// different token is `!==` for our `!=`.
#[test]
fn our_spelling_and_rtamts_parse_to_the_same_tree() {
    for l in load() {
        let c = &l.case;
        let ours = stl::parse(&c.formula).unwrap_or_else(|e| panic!("case {}: {e}", c.id));
        let canonical = c.rtamt_formula.replace("!==", "!=");
        let theirs =
            stl::parse(&canonical).unwrap_or_else(|e| panic!("case {} `{canonical}`: {e}", c.id));
        assert_eq!(
            ours, theirs,
            "case {}: `{}` vs `{canonical}`",
            c.id, c.formula
        );
    }
}

/// The fixtures must exercise every operator of the fragment RTAMT can express (all but
/// `true`/`false`, which RTAMT's grammar lacks), bounded and unbounded, so that a
/// generator change cannot silently drop one.
#[test]
fn fixtures_cover_every_operator() {
    type Counts = BTreeMap<String, usize>;
    fn bump(count: &mut Counts, key: &str) {
        *count.entry(key.to_string()).or_default() += 1;
    }
    fn window(count: &mut Counts, name: &str, iv: &TimeInterval, n: usize, period: f64) {
        match iv.hi {
            None => bump(count, &format!("{name} unbounded")),
            Some(hi) => {
                bump(count, &format!("{name} bounded"));
                if hi / period >= n as f64 {
                    bump(count, "window past the trace end");
                }
            }
        }
    }
    fn walk(f: &Formula, n: usize, period: f64, count: &mut Counts) {
        match f {
            Formula::True | Formula::False => bump(count, "constant"),
            Formula::Pred { op, .. } => bump(count, &format!("pred {}", op.symbol())),
            Formula::Not(a) => {
                bump(count, "not");
                walk(a, n, period, count);
            }
            Formula::And(a, b) | Formula::Or(a, b) | Formula::Implies(a, b) => {
                let name = match f {
                    Formula::And(..) => "and",
                    Formula::Or(..) => "or",
                    _ => "implies",
                };
                bump(count, name);
                walk(a, n, period, count);
                walk(b, n, period, count);
            }
            Formula::Always(iv, a) | Formula::Eventually(iv, a) => {
                let name = if matches!(f, Formula::Always(..)) {
                    "always"
                } else {
                    "eventually"
                };
                window(count, name, iv, n, period);
                walk(a, n, period, count);
            }
            Formula::Until(iv, a, b) => {
                window(count, "until", iv, n, period);
                walk(a, n, period, count);
                walk(b, n, period, count);
            }
        }
    }
    let mut count = Counts::new();
    let mut lengths = BTreeMap::<usize, usize>::new();
    for l in load() {
        let c = &l.case;
        let f = stl::parse(&c.formula).unwrap_or_else(|e| panic!("case {}: {e}", c.id));
        walk(&f, l.expected.len(), c.period, &mut count);
        *lengths.entry(l.expected.len()).or_default() += 1;
    }
    let ops = [
        CmpOp::Ge,
        CmpOp::Gt,
        CmpOp::Le,
        CmpOp::Lt,
        CmpOp::Eq,
        CmpOp::Ne,
    ];
    let mut need: Vec<String> = ops
        .iter()
        .map(|op| format!("pred {}", op.symbol()))
        .collect();
    need.extend(["not", "and", "or", "implies", "window past the trace end"].map(String::from));
    for name in ["always", "eventually", "until"] {
        need.push(format!("{name} bounded"));
        need.push(format!("{name} unbounded"));
    }
    for key in need {
        let got = count.get(&key).copied().unwrap_or(0);
        assert!(
            got >= 15,
            "fixtures exercise `{key}` only {got} times: {count:?}"
        );
    }
    assert!(
        lengths.get(&1).copied().unwrap_or(0) >= 10,
        "too few one-sample traces: {lengths:?}"
    );
}

/// `automaton.json` holds the shapes the phase automaton compiles (sequences, untils,
/// patrols, responses, disjunctive keep-outs, each beside a goal) on traces that visit their
/// boxes: our robustness of each agrees with RTAMT's (the test above), and each is inside
/// the compiled fragments, so the semantics claim 3 of docs/COMPILE.md judges by is RTAMT's
/// on exactly these constructs.
#[test]
fn automaton_shapes_are_compiled_and_agree_with_rtamt() {
    let cases: Vec<Loaded> = load()
        .into_iter()
        .filter(|l| l.file == "automaton.json")
        .collect();
    assert!(cases.len() >= 60, "{} automaton cases", cases.len());
    let mut shapes = std::collections::BTreeSet::new();
    let mut satisfied = 0;
    for l in &cases {
        let f = stl::parse(&l.case.formula).unwrap();
        let a = stl::audit(&f, None);
        assert_ne!(
            a.class,
            stl::FragmentClass::Outside,
            "{}: {} is outside: {:?}",
            l.case.id,
            l.case.formula,
            a.diagnostics
        );
        hclbf::compile_formula(&f).unwrap_or_else(|e| panic!("{}: {e}", l.case.id));
        shapes.insert(l.case.id.split('-').nth(1).unwrap().to_owned());
        satisfied += usize::from(l.expected[0] >= 0.0);
    }
    assert_eq!(shapes.len(), 5, "{shapes:?}");
    // Both outcomes occur, so agreement is not only on violations.
    assert!(
        satisfied >= 5 && satisfied <= cases.len() - 5,
        "{satisfied} of {}",
        cases.len()
    );
}

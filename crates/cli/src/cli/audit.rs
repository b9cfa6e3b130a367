//! `hclbf audit`: fragment classification of a formula, and for a scenario the compiled
//! regions and the field checks of every phase.

use std::path::PathBuf;

use hclbf::check::{Severity, audit_fields};
use hclbf::io::{json_f64, read_scenario};
use hclbf::stl::{Audit, Diagnostic, FragmentClass, audit, parse_with_spans};
use hclbf::{Problem, SolvedScenario, compile_formula};
use serde_json::json;

use super::Outcome;

#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["scenario", "formula", "self_check"])))]
pub struct Args {
    /// A scenario file: audits its formula, compiles it, and checks the field of every phase.
    scenario: Option<PathBuf>,
    /// A formula to classify on its own.
    #[arg(long)]
    formula: Option<String>,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
    /// Run the compiler's soundness property (docs/COMPILE.md) over random formulas of every
    /// construct the audit accepts: they compile, points violating an active `G` lie in
    /// unsafe cells, goal cells satisfy their `F` box. Exit 1 with the shrunk
    /// counterexample on a failure.
    #[arg(long, conflicts_with_all = ["scenario", "formula"])]
    self_check: bool,
    /// Cases per property for --self-check [default: 256, the property suite's count].
    #[arg(long, value_parser = super::parse_u32_positive, allow_negative_numbers = true)]
    cases: Option<u32>,
    /// Seed of --self-check's case generator; the same seed draws the same cases
    /// [default: 0].
    #[arg(long, value_parser = super::parse_seed, allow_negative_numbers = true)]
    seed: Option<u64>,
}

fn self_check(args: &Args) -> anyhow::Result<Outcome> {
    let defaults = hclbf::check::SelfCheckSettings::default();
    let settings = hclbf::check::SelfCheckSettings {
        cases: args.cases.unwrap_or(defaults.cases),
        seed: args.seed.unwrap_or(defaults.seed),
    };
    if settings.cases == 0 {
        anyhow::bail!("--cases 0: give at least one case per property");
    }
    let report = hclbf::check::self_check(&settings);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "self-check: compilation soundness, {} cases per property, seed {}",
            report.cases, report.seed
        );
        for p in &report.properties {
            match &p.failure {
                None => println!("  ok      {:<32} {} ({} cases)", p.name, p.claim, p.passed),
                Some(f) => println!(
                    "  FAILED  {:<32} {}\n          shrunk counterexample: {f}",
                    p.name, p.claim
                ),
            }
        }
        println!(
            "verdict:   {}",
            if report.passed() {
                "sound on every case"
            } else {
                "UNSOUND: see the counterexample above (commit it as a regression case)"
            }
        );
    }
    Ok(if report.passed() {
        Outcome::Ok
    } else {
        Outcome::Problem
    })
}

use hclbf::certify::report::phase_cells;

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    if !args.self_check && (args.cases.is_some() || args.seed.is_some()) {
        anyhow::bail!("--cases and --seed belong to --self-check");
    }
    if args.self_check {
        return self_check(&args);
    }
    let (src, place) = match (&args.formula, &args.scenario) {
        (Some(f), _) => (f.clone(), "--formula".to_string()),
        (None, Some(path)) => (
            read_scenario(path)?.spec.formula,
            format!("{}: spec.formula", path.display()),
        ),
        (None, None) => anyhow::bail!("give a scenario, --formula or --self-check"),
    };
    let (formula, spans) = parse_with_spans(&src).map_err(|e| anyhow::anyhow!("{place}: {e}"))?;
    let report = audit(&formula, Some(&spans));
    let mut out = json!({
        "formula": formula.to_string(),
        "fragment": report.class,
        "diagnostics": report.diagnostics,
    });
    if let Some(r) = &report.rewritten {
        out["rewritten"] = json!(r.to_string());
    }
    let mut text = format_audit(&src, &formula.to_string(), &report);
    let mut problem_found = report.class == FragmentClass::Outside;
    if let (Some(path), false) = (&args.scenario, problem_found) {
        let scenario = read_scenario(path)?;
        let compiled = compile_formula(&formula);
        if let Ok(spec) = &compiled {
            out["regions"] = json!(spec);
        }
        let solved = SolvedScenario::solve(Problem::new(scenario, &path.display().to_string())?)?;
        let fields = audit_fields(&solved);
        let problem = solved.problem();
        problem_found |= fields.has_errors();
        let spec = &problem.schedule.spec;
        text += &format!(
            "\nregions:  {} constraint(s), {} goal(s) (visited by deadline)\n",
            spec.constraints.len(),
            spec.goals.len()
        );
        for c in &spec.constraints {
            let kind = match c.kind {
                hclbf::compile::ConstraintKind::KeepOut => "keep out of",
                hclbf::compile::ConstraintKind::KeepIn => "keep inside",
            };
            let until = c
                .released_by
                .map(|g| format!(", until goal {g} is reached"))
                .unwrap_or_default();
            text += &format!(
                "  {kind} {} during [{}, {}]{until} (in the field from {})\n",
                c.region,
                c.interval[0],
                c.interval[1],
                (c.interval[0] - problem.schedule.lookahead).max(0.0)
            );
        }
        for (k, g) in spec.goals.iter().enumerate() {
            let boxes: Vec<String> = g.regions.iter().map(|r| r.to_string()).collect();
            let after = if let Some(r) = &g.response {
                format!(
                    " s after every sample in {} during [{}, {}] (a response)",
                    r.trigger, r.window[0], r.window[1]
                )
            } else if let Some(p) = g.patrol {
                format!(
                    " (a patrol: the first visit; then every {} s at most, until one at t >= {})",
                    p.every, p.until
                )
            } else if g.relative && k > 0 {
                format!(" s after goal {} is reached", k - 1)
            } else {
                String::new()
            };
            text += &format!(
                "  goal {k}: {} within [{}, {}]{after}\n",
                boxes.join(" or "),
                g.interval[0],
                g.interval[1]
            );
        }
        text += "unsafe overrules goal wherever both apply.\nphases:\n";
        for p in &fields.phases {
            text += &format!(
                "  goal {} {}; {} stall, {} unreachable\n",
                p.goal,
                phase_cells(p),
                p.stall_cells.len(),
                p.unreachable_free_cells
            );
        }
        if fields.findings.is_empty() {
            text += "findings: none\n";
        } else {
            text += "findings:\n";
            for f in &fields.findings {
                let sev = match f.severity {
                    Severity::Error => "error",
                    Severity::Warning => "warning",
                    Severity::Info => "info",
                };
                text += &format!("  {sev}: [{}] {}\n", f.check, f.message);
            }
        }
        let phases: Vec<_> = fields
            .phases
            .iter()
            .map(|p| {
                let mut v = json!(p);
                v["t1"] = json_f64(p.t1);
                v["stall_cells"] = json!(p.stall_cells.len());
                v["stall_cell_indices"] = json!(p.stall_cells);
                v
            })
            .collect();
        out["phases"] = json!(phases);
        out["stall_cells"] = json!(fields.stall_cells);
        out["unreachable_free_cells"] = json!(fields.unreachable_free_cells);
        out["findings"] = json!(fields.findings);
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print!("{text}");
    }
    Ok(if problem_found {
        Outcome::Problem
    } else {
        Outcome::Ok
    })
}

fn format_audit(src: &str, printed: &str, report: &Audit) -> String {
    let class = match report.class {
        FragmentClass::Paper => "paper (the paper's fragment)",
        FragmentClass::Extended => "extended (our audited extensions)",
        FragmentClass::Automaton => {
            "automaton (goals and constraints that switch on the trajectory: sequences, until)"
        }
        FragmentClass::Outside => "outside (cannot be compiled to a field)",
    };
    let mut text = format!("formula:  {printed}\nfragment: {class}\n");
    if let Some(r) = &report.rewritten {
        text += &format!("compiled as the equivalent formula:\n          {r}\n");
    }
    for d in &report.diagnostics {
        text += &render_diagnostic(src, d);
    }
    text
}

/// A diagnostic as text, with the offending source range underlined when it is known.
fn render_diagnostic(src: &str, d: &Diagnostic) -> String {
    let mut out = format!("\n- `{}`: {}\n", d.subformula, d.reason);
    if let Some(span) = d.span.filter(|s| s.start <= s.end && s.end <= src.len()) {
        let line_start = src[..span.start].rfind('\n').map_or(0, |k| k + 1);
        let line_end = src[span.start..]
            .find('\n')
            .map_or(src.len(), |k| span.start + k);
        let line_no = src[..span.start].matches('\n').count() + 1;
        let col = src[line_start..span.start].chars().count() + 1;
        let width = src[span.start..span.end.min(line_end)]
            .chars()
            .count()
            .max(1);
        out += &format!(
            "  at line {line_no}, column {col}:\n    {}\n    {}{}\n",
            &src[line_start..line_end],
            " ".repeat(col - 1),
            "^".repeat(width)
        );
    }
    if let Some(s) = &d.suggestion {
        out += &format!(
            "  nearest formula inside the fragments (stronger, not equivalent: a run that \
             satisfies it satisfies this conjunct): {s}\n"
        );
    }
    out
}

//! Output in the user's words: no Rust `Debug` syntax (`Some(`, `None`, a struct literal
//! `Name {`) in what the commands print on the shipped examples, including runs that fail
//! (an unfiltered adversarial run enters obstacles; the failing examples refute).

use super::{ROOT, hclbf, text};

fn debug_syntax(s: &str) -> Option<String> {
    for l in s.lines() {
        if l.contains("Some(") || l.contains("None") {
            return Some(l.to_owned());
        }
        // `Name {` or `Name { field: …`: an upper-case identifier before ` {`.
        let b = l.as_bytes();
        for i in 0..b.len().saturating_sub(1) {
            if b[i] == b' ' && b[i + 1] == b'{' {
                let word: String = l[..i]
                    .chars()
                    .rev()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if word.chars().last().is_some_and(char::is_uppercase) {
                    return Some(l.to_owned());
                }
            }
        }
    }
    None
}

#[test]
fn the_pattern_catches_debug_output() {
    for bad in ["cell Some(1285)", "cell None", "Proved { examined: 40000 }"] {
        assert!(debug_syntax(bad).is_some(), "{bad}");
    }
    assert!(debug_syntax("cell [0.1, 0.2] x [0, 1] m; {V <= c}").is_none());
}

#[test]
fn no_command_prints_rust_debug_syntax_on_the_examples() {
    let tmp = tempfile::tempdir().unwrap();
    let out = |n: &str| tmp.path().join(n).display().to_string();
    let mut scenarios: Vec<String> = ["examples", "examples/failing"]
        .iter()
        .flat_map(|d| std::fs::read_dir(format!("{ROOT}/{d}")).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.display().to_string())
        .collect();
    scenarios.sort();
    for s in &scenarios {
        let runs: Vec<Vec<String>> = vec![
            vec!["audit".into(), s.clone()],
            vec!["solve".into(), s.clone()],
            vec!["plot".into(), s.clone(), "--out".into(), out("f.png")],
            vec![
                "simulate".into(),
                s.clone(),
                "--filter".into(),
                "none".into(),
                "--policy".into(),
                "adversarial".into(),
            ],
            vec!["simulate".into(), s.clone()],
            vec!["prove".into(), s.clone()],
            vec!["prove".into(), s.clone(), "--filter".into(), "none".into()],
            vec![
                "certify".into(),
                s.clone(),
                "--cases".into(),
                "0".into(),
                "--out".into(),
                out("r"),
                "--counterexamples".into(),
                out("cx"),
            ],
        ];
        for args in runs {
            let argv: Vec<&str> = args.iter().map(String::as_str).collect();
            let o = hclbf(&argv);
            let t = text(&o);
            if let Some(line) = debug_syntax(&t) {
                panic!(
                    "hclbf {}: Rust Debug syntax in the output:\n{line}",
                    argv.join(" ")
                );
            }
        }
    }
}

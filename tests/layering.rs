//! The layering of docs/ARCHITECTURE.md, checked: which crate may depend on which, and which
//! module of a library crate may use which. A forbidden edge fails here with the file and
//! line that makes it. (`.ci/run` also checks the transitive dependencies of the gate crate
//! with `cargo tree`: no candle, tract or clap.)
//!
//! Modules are ranked; a module may use only modules of a lower rank (never one of its own
//! rank, so there are no cycles). Test code is exempt (a `tests.rs` file, or anything after
//! `#[cfg(test)]` in a file): tests may build fixtures from anything below the crate root.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The module ranks of `hclbf-core` (crates/core/src) and `hclbf` (src/). Core modules
/// rank below every module of `hclbf`, which sees them through re-exports at its root.
const RANKS: &[(&str, &[(&str, u32)])] = &[
    (
        "crates/core/src",
        &[
            ("stl", 0),
            ("geometry", 0),
            ("grid", 0),
            ("compile", 1),
            ("field", 1),
            ("solve", 2),
            ("filter", 2),
        ],
    ),
    (
        "src",
        &[
            ("stl", 0),
            ("geometry", 0),
            ("grid", 0),
            ("compile", 1),
            ("field", 1),
            ("solve", 2),
            ("filter", 2),
            // The judge reads the formula alone: below `compile`'s rank it cannot use it.
            ("judge", 1),
            ("policy", 10),
            ("scenario", 11),
            ("problem", 12),
            ("render", 12),
            ("io", 13),
            ("sim", 14),
            ("check", 15),
            ("prove", 15),
            ("certify", 16),
            ("gate", 17),
        ],
    ),
];

/// Core modules re-exported by `hclbf`; they are not files of `src/`.
const REEXPORTED: &[&str] = &[
    "stl", "geometry", "grid", "compile", "field", "solve", "filter",
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The `crate::NAME` paths of one line of code (comments removed).
fn crate_paths(line: &str) -> Vec<String> {
    let code = line.split("//").next().unwrap_or("");
    let mut found = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        let before = rest[..i].chars().last();
        rest = &rest[i + "crate::".len()..];
        // `hclbf_core::` or `$crate::` are not this crate's paths.
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$') {
            continue;
        }
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        found.push(name);
    }
    found
}

/// Every forbidden `use` of one library crate, as `file:line: a -> b`.
fn module_violations(src: &str, ranks: &[(&str, u32)]) -> Vec<String> {
    let rank: BTreeMap<&str, u32> = ranks.iter().copied().collect();
    let dir = root().join(src);
    let mut files = Vec::new();
    rust_files(&dir, &mut files);
    files.sort();
    let mut bad = Vec::new();
    for f in files {
        let rel = f.strip_prefix(&dir).unwrap();
        if rel.file_name().is_some_and(|n| n == "tests.rs") {
            continue;
        }
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let module = first.trim_end_matches(".rs").to_string();
        if module == "lib" || module == "main" {
            continue;
        }
        let Some(&own) = rank.get(module.as_str()) else {
            bad.push(format!(
                "{src}/{}: module `{module}` has no rank in tests/layering.rs (add it, and to docs/ARCHITECTURE.md)",
                rel.display()
            ));
            continue;
        };
        let text = std::fs::read_to_string(&f).unwrap();
        for (n, line) in text.lines().enumerate() {
            if line.trim_start().starts_with("#[cfg(test)]") {
                break;
            }
            for used in crate_paths(line) {
                if used == module {
                    continue;
                }
                match rank.get(used.as_str()) {
                    Some(&r) if r < own => {}
                    Some(&r) => bad.push(format!(
                        "{src}/{}:{}: `{module}` (rank {own}) uses `{used}` (rank {r}); a module may use only lower ranks",
                        rel.display(),
                        n + 1
                    )),
                    // Items of the crate root (re-exports) are fine.
                    None => {}
                }
            }
        }
    }
    bad
}

#[test]
fn modules_use_only_lower_layers() {
    let mut bad = Vec::new();
    for (src, ranks) in RANKS {
        bad.extend(module_violations(src, ranks));
    }
    assert!(
        bad.is_empty(),
        "forbidden module edges:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_checker_sees_a_forbidden_edge() {
    // The parser itself: a path after a comment marker, another crate's path and a
    // macro's `$crate` are not edges; a plain one is.
    assert_eq!(crate_paths("use crate::sim::X; // crate::certify"), ["sim"]);
    assert!(crate_paths("use hclbf_core::grid;").is_empty());
    assert!(crate_paths("$crate::filter::X").is_empty());
    // A rank table that puts `filter` below `field` flags core's real `filter -> field`.
    let swapped: Vec<(&str, u32)> = RANKS[0]
        .1
        .iter()
        .map(|&(m, r)| if m == "field" { (m, 5) } else { (m, r) })
        .collect();
    let bad = module_violations("crates/core/src", &swapped);
    assert!(
        bad.iter()
            .any(|b| b.contains("`filter` (rank 2) uses `field` (rank 5)")),
        "{bad:?}"
    );
    for m in REEXPORTED {
        assert!(!root().join("src").join(m).exists(), "src/{m} is core's");
    }
}

/// The `[dependencies]` (normal, not optional) of a manifest.
fn dependencies(manifest: &str) -> Vec<(String, bool)> {
    let text = std::fs::read_to_string(root().join(manifest)).unwrap();
    let doc: toml::Table = text.parse().unwrap();
    let Some(deps) = doc.get("dependencies").and_then(|d| d.as_table()) else {
        return Vec::new();
    };
    deps.iter()
        .map(|(name, v)| {
            let optional = v
                .as_table()
                .and_then(|t| t.get("optional"))
                .and_then(|o| o.as_bool())
                .unwrap_or(false);
            (name.clone(), optional)
        })
        .collect()
}

#[test]
fn crates_depend_downward_and_the_gate_crate_is_light() {
    // (manifest, workspace crates it may use, dependencies it must not have unless optional)
    let heavy = [
        "candle-core",
        "candle-nn",
        "tract-onnx",
        "clap",
        "anyhow",
        "indicatif",
    ];
    let rules: [(&str, &[&str], &[&str]); 4] = [
        ("crates/core/Cargo.toml", &[], &heavy),
        ("Cargo.toml", &["hclbf-core"], &heavy),
        (
            "crates/train/Cargo.toml",
            &["hclbf"],
            &["tract-onnx", "clap", "anyhow", "indicatif"],
        ),
        (
            "python/Cargo.toml",
            &["hclbf"],
            &["candle-core", "candle-nn", "clap", "anyhow"],
        ),
    ];
    let ours = [
        "hclbf",
        "hclbf-core",
        "hclbf-train",
        "hclbf-cli",
        "hclbf-python",
    ];
    let mut bad = Vec::new();
    for (manifest, may, never) in rules {
        for (dep, optional) in dependencies(manifest) {
            if ours.contains(&dep.as_str()) && !may.contains(&dep.as_str()) {
                bad.push(format!("{manifest}: depends on `{dep}`"));
            }
            if never.contains(&dep.as_str()) && !(optional && dep == "tract-onnx") {
                bad.push(format!("{manifest}: depends on `{dep}`"));
            }
        }
    }
    assert!(bad.is_empty(), "forbidden crate edges:\n{}", bad.join("\n"));
}

//! The layering of `ARCHITECTURE.md` holds in the code, where the compiler
//! does not hold it already (it keeps `gearbounce-core` from using the
//! recording crate, which it does not depend on): within each crate, every
//! `crate::` path in a library module names that module or one listed
//! before it, every module of each library is listed, and the files within
//! each module use each other without a cycle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

mod common;

/// A layer list of ARCHITECTURE.md, lowest first: the line that starts
/// with `heading`.
fn stated_layers(heading: &str) -> Vec<String> {
    let text = std::fs::read_to_string(common::root().join("ARCHITECTURE.md")).expect("page");
    let line = text
        .lines()
        .find(|l| l.starts_with(heading))
        .unwrap_or_else(|| panic!("ARCHITECTURE.md states the layers: {heading}"));
    line.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("dir") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The code of a file without its comments (doc links may point anywhere).
fn code_lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .expect("source")
        .lines()
        .map(|l| l.split("//").next().unwrap_or("").to_string())
        .collect()
}

/// The identifiers that follow `prefix` in `line` (`crate::sweep::x` gives
/// `sweep` for `crate::`).
fn after<'a>(line: &'a str, prefix: &str) -> Vec<&'a str> {
    line.match_indices(prefix)
        .filter(|(i, _)| {
            // Not part of a longer name (`_crate::`).
            line[..*i]
                .chars()
                .last()
                .is_none_or(|c| !c.is_alphanumeric() && c != '_')
        })
        .filter_map(|(i, _)| {
            let rest = &line[i + prefix.len()..];
            let end = rest
                .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .unwrap_or(rest.len());
            (end > 0).then(|| &rest[..end])
        })
        .collect()
}

/// The top-level module of a file under `src/` and, when it is in a
/// folder, its second-level module (`src/record/mcap.rs` is `record`,
/// `mcap`; `src/sweep/mod.rs` is `sweep`, `mod`).
fn module_of(src: &Path, file: &Path) -> (String, String) {
    let rel = file.strip_prefix(src).expect("under src");
    let parts: Vec<String> = rel
        .components()
        .map(|c| {
            c.as_os_str()
                .to_string_lossy()
                .trim_end_matches(".rs")
                .to_string()
        })
        .collect();
    match parts.as_slice() {
        [top] => (top.clone(), "mod".to_string()),
        [top, sub, ..] => (top.clone(), sub.clone()),
        [] => (String::new(), String::new()),
    }
}

/// One crate: its source folder, the layers its modules are ranked by
/// (lowest first), and those that are its own modules.
struct Crate {
    src: PathBuf,
    ranked: Vec<String>,
    own: Vec<String>,
}

/// The two crates: the core with its own layers, and the recording crate,
/// whose layers sit above every core module (it re-exports them under the
/// same names).
fn crates() -> Vec<Crate> {
    let core = stated_layers("Core layers, lowest first:");
    let recording = stated_layers("Recording layers, lowest first:");
    let mut ranked = core.clone();
    ranked.extend(recording.iter().cloned());
    vec![
        Crate {
            src: common::root().join("crates/gearbounce-core/src"),
            ranked: core.clone(),
            own: core,
        },
        Crate {
            src: common::root().join("src"),
            ranked,
            own: recording,
        },
    ]
}

#[test]
fn no_module_uses_one_above_it() {
    for c in crates() {
        check_layers(&c);
    }
}

fn check_layers(c: &Crate) {
    let (src, layers) = (&c.src, &c.ranked);
    let rank: BTreeMap<&str, usize> = layers
        .iter()
        .enumerate()
        .map(|(i, m)| (m.as_str(), i))
        .collect();
    let src = src.to_path_buf();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut modules = BTreeSet::new();
    let mut violations = Vec::new();
    for file in &files {
        let (top, _) = module_of(&src, file);
        if top == "main" || top == "cli" || top == "lib" {
            continue; // the binary and the crate root sit above every layer
        }
        modules.insert(top.clone());
        let Some(&own) = rank.get(top.as_str()) else {
            if top == "mod" {
                continue;
            }
            violations.push(format!(
                "{}: module `{top}` is not in ARCHITECTURE.md",
                file.display()
            ));
            continue;
        };
        for (n, line) in code_lines(file).iter().enumerate() {
            for target in after(line, "crate::") {
                match rank.get(target) {
                    Some(&r) if r <= own => {}
                    Some(_) => violations.push(format!(
                        "{}:{}: `{top}` uses `{target}`, which is above it",
                        file.display(),
                        n + 1
                    )),
                    None if target == "VERSION" => {}
                    None => violations.push(format!(
                        "{}:{}: `crate::{target}` is not a stated layer",
                        file.display(),
                        n + 1
                    )),
                }
            }
        }
    }
    // Every library module is a stated layer and every stated layer exists
    // (a layer may be planned ahead of its code only if the page says so).
    let lib = std::fs::read_to_string(src.join("lib.rs")).expect("lib.rs");
    for line in lib.lines() {
        if let Some(name) = line
            .trim()
            .strip_prefix("pub mod ")
            .and_then(|r| r.strip_suffix(';'))
        {
            assert!(
                rank.contains_key(name),
                "lib.rs declares `{name}`, not in ARCHITECTURE.md"
            );
        }
    }
    for layer in &c.own {
        assert!(
            modules.contains(layer),
            "ARCHITECTURE.md states `{layer}`, which {} does not have",
            src.display()
        );
    }
    assert!(violations.is_empty(), "{}", violations.join("\n"));
}

#[test]
fn files_within_a_module_use_each_other_without_a_cycle() {
    for c in crates() {
        check_cycles(&c.src);
    }
}

fn check_cycles(src: &Path) {
    let src = src.to_path_buf();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    // Edges between second-level modules of the same top-level module.
    let mut edges: BTreeMap<(String, String), BTreeSet<String>> = BTreeMap::new();
    for file in &files {
        let (top, sub) = module_of(&src, file);
        if top == "main" || top == "cli" || sub == "mod" && !file.ends_with("mod.rs") {
            continue;
        }
        let entry = edges.entry((top.clone(), sub.clone())).or_default();
        for line in code_lines(file) {
            let mut targets: Vec<String> = after(&line, &format!("crate::{top}::"))
                .into_iter()
                .map(str::to_string)
                .collect();
            if sub != "mod" {
                targets.extend(after(&line, "super::").into_iter().map(str::to_string));
            }
            for t in targets {
                let is_file = src.join(&top).join(format!("{t}.rs")).exists()
                    || src.join(&top).join(&t).is_dir();
                if is_file && t != sub {
                    entry.insert(t);
                }
            }
        }
    }
    // Depth-first search for a cycle in each module's graph.
    fn visit(
        node: &(String, String),
        edges: &BTreeMap<(String, String), BTreeSet<String>>,
        path: &mut Vec<(String, String)>,
        done: &mut BTreeSet<(String, String)>,
    ) -> Option<Vec<(String, String)>> {
        if let Some(i) = path.iter().position(|n| n == node) {
            return Some(path[i..].to_vec());
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.clone());
        for next in edges.get(node).into_iter().flatten() {
            let n = (node.0.clone(), next.clone());
            if let Some(cycle) = visit(&n, edges, path, done) {
                return Some(cycle);
            }
        }
        path.pop();
        done.insert(node.clone());
        None
    }
    let mut done = BTreeSet::new();
    for node in edges.keys() {
        if let Some(cycle) = visit(node, &edges, &mut Vec::new(), &mut done) {
            let names: Vec<String> = cycle.iter().map(|(t, s)| format!("{t}::{s}")).collect();
            panic!("a cycle: {}", names.join(" → "));
        }
    }
}

//! The module graph has no upward edge (docs/architecture.md §7): every top-level module of
//! `src/` refers (by a `crate::` path outside comments) only to modules of lower layers, so
//! the core math knows nothing of the sessions, the sessions nothing of the front ends, and
//! `plant` nothing of `ident`. A new top-level module must be given a layer here.
#![allow(clippy::unwrap_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, bottom first; a module may use the modules of the layers below its own (and,
/// for the front ends' layer, not each other).
const LAYERS: &[&[&str]] = &[
    &["poly", "fsio"],
    &["plant"],
    &["experiment"],
    &["ident"],
    &["control"],
    &["sim"],
    &["external"],
    &["session"],
    &["report"],
    &["app"],
    &["tui", "gui"],
    &["cli"],
];

fn layer_of(m: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&m))
}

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

/// The text of a Rust file without its comments (line comments, doc comments included).
fn code_of(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            // A `//` inside a string literal ("http://…") would cut the line short; such a
            // line names no module path after it, so the cut loses nothing here.
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Top-level modules `text` refers to by `crate::NAME` (also inside `crate::{a, b::c}`).
fn referenced(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let code = code_of(text);
    let mut rest = code.as_str();
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                let name: String = item
                    .trim()
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                out.insert(name);
            }
        } else {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            out.insert(name);
        }
    }
    out
}

/// module → the modules it refers to.
fn module_graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut modules = BTreeMap::new();
    for e in std::fs::read_dir(&src).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_stem().unwrap().to_string_lossy().into_owned();
        if name == "lib" || name == "main" {
            continue;
        }
        let mut files = Vec::new();
        if p.is_dir() {
            rust_files(&p, &mut files);
        } else if p.extension().is_some_and(|x| x == "rs") {
            files.push(p.clone());
        } else {
            continue;
        }
        let mut deps = BTreeSet::new();
        for f in files {
            deps.extend(referenced(&std::fs::read_to_string(&f).unwrap()));
        }
        deps.remove(&name);
        modules.insert(name, deps);
    }
    // Only module names count (not `crate::Error`-like items at the root).
    let names: BTreeSet<String> = modules.keys().cloned().collect();
    for deps in modules.values_mut() {
        deps.retain(|d| names.contains(d));
    }
    modules
}

#[test]
fn every_module_uses_only_modules_of_lower_layers() {
    let graph = module_graph();
    let mut upward = Vec::new();
    for (m, deps) in &graph {
        let Some(lm) = layer_of(m) else {
            panic!(
                "src/{m} has no layer: give it one in tests/architecture_layers.rs (and docs/architecture.md §7)"
            );
        };
        for d in deps {
            let ld = layer_of(d).unwrap_or(usize::MAX);
            if ld >= lm {
                upward.push(format!("{m} → {d}"));
            }
        }
    }
    assert!(
        upward.is_empty(),
        "edges that do not go down the layers: {}",
        upward.join(", ")
    );
}

#[test]
fn the_graph_reader_finds_paths_in_groups_and_skips_comments() {
    let text = "use crate::{app::App, sim};\n// crate::gui is mentioned here only\nlet x = crate::control::Tf::one();\n/// [`crate::tui`]\n";
    let found = referenced(text);
    assert_eq!(
        found,
        ["app", "control", "sim"]
            .into_iter()
            .map(String::from)
            .collect()
    );
}

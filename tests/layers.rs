//! The layer rule, checked on the sources: the folders of `src/` follow
//! `model < geometry < plan < control < sim < scenario < run < report < cli`, and every
//! `crate::X` path in a file under folder `Y` (code, test modules and doc links alike)
//! names an `X` at or before `Y`. `crate::rng` sits below them all and may be used
//! everywhere; `src/rng.rs` itself uses no layer.

use std::fs;
use std::path::{Path, PathBuf};

/// The layers, lowest first.
const LAYERS: [&str; 9] = [
    "model", "geometry", "plan", "control", "sim", "scenario", "run", "report", "cli",
];

/// The shared bottom: usable from every layer, using none.
const BOTTOM: &str = "rng";

/// The rank of a top-level module: `Some(0)` for the bottom, `1..` for the layers in
/// order, `None` for anything else (the crate root, `prelude`, ...).
fn rank(module: &str) -> Option<usize> {
    if module == BOTTOM {
        return Some(0);
    }
    LAYERS.iter().position(|l| *l == module).map(|i| i + 1)
}

/// Every top-level module a `crate::` path in `text` names, with its line (1-based);
/// `crate::{a::x, b}` counts `a` and `b`.
fn crate_paths(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut rest = line;
        while let Some(at) = rest.find("crate::") {
            let before = rest[..at].chars().next_back();
            rest = &rest[at + "crate::".len()..];
            // `foo_crate::x` is not a crate path.
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            if let Some(group) = rest.strip_prefix('{') {
                let end = group.find('}').unwrap_or(group.len());
                for item in group[..end].split(',') {
                    out.push((n + 1, ident(item.trim_start()).to_string()));
                }
            } else {
                out.push((n + 1, ident(rest).to_string()));
            }
        }
    }
    out
}

/// The identifier at the start of `s`.
fn ident(s: &str) -> &str {
    let end = s
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..end]
}

/// The module a file of `src/` belongs to: its folder, or its name for a top-level file.
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).expect("under src");
    let first = rel.components().next().expect("a component");
    let name = first.as_os_str().to_string_lossy();
    name.trim_end_matches(".rs").to_string()
}

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).expect("readable source folder") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The violations of the rule in `text`, a file of module `module`.
fn violations(module: &str, text: &str) -> Vec<String> {
    let Some(own) = rank(module) else {
        return Vec::new();
    };
    crate_paths(text)
        .into_iter()
        .filter(|(_, used)| rank(used).is_some_and(|r| r > own))
        .map(|(line, used)| format!("{module} (line {line}) uses crate::{used}"))
        .collect()
}

#[test]
fn every_layer_uses_only_the_layers_before_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut checked = 0;
    let mut bad = Vec::new();
    for file in &files {
        let module = module_of(&src, file);
        if rank(&module).is_none() {
            continue;
        }
        checked += 1;
        let text = fs::read_to_string(file).expect("readable source file");
        let rel = file.strip_prefix(&src).expect("under src").display();
        bad.extend(
            violations(&module, &text)
                .into_iter()
                .map(|v| format!("src/{rel}: {v}")),
        );
    }
    assert!(checked > 20, "only {checked} files checked");
    assert!(bad.is_empty(), "upward paths:\n{}", bad.join("\n"));
}

#[test]
fn the_checker_sees_upward_paths_in_code_groups_and_doc_links() {
    let text = "use crate::model::arm::Robot;\n\
                /// See [`crate::run::Episode`].\n\
                use crate::{geometry::x, scenario::Scenario};\n\
                let g = crate::rng::SplitMix64::new(1);\n\
                let not_a_path = my_crate::report::x;";
    assert_eq!(
        violations("plan", text),
        [
            "plan (line 2) uses crate::run",
            "plan (line 3) uses crate::scenario"
        ]
    );
    assert_eq!(violations("rng", "use crate::model::x;").len(), 1);
    assert!(violations("cli", text).is_empty());
}

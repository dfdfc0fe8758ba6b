//! The README is a front door and `docs/` holds the guide: the README stays within
//! 300 lines, links every page of `docs/`, and every relative link in the README and
//! in `docs/` points to a file that exists (and, with a `#fragment`, to a heading of
//! that file). Reads files only; no build of the binary, no run.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

const README_MAX_LINES: usize = 300;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The Markdown pages of `docs/`, sorted.
fn doc_pages() -> Vec<PathBuf> {
    let mut pages: Vec<PathBuf> = fs::read_dir(root().join("docs"))
        .expect("a docs/ folder")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    pages.sort();
    pages
}

/// The text with fenced code blocks and inline code spans blanked, so that
/// `[a](b)` written as code is not taken for a link.
fn prose(text: &str) -> String {
    let mut out = String::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            out.push('\n');
            continue;
        }
        if !fenced {
            let mut in_code = false;
            for c in line.chars() {
                if c == '`' {
                    in_code = !in_code;
                }
                out.push(if in_code || c == '`' { ' ' } else { c });
            }
        }
        out.push('\n');
    }
    out
}

/// Every link target of the Markdown text: `[text](target)` and `![alt](target)`,
/// the target up to the first space (a title may follow) or the closing parenthesis.
fn link_targets(text: &str) -> Vec<String> {
    let text = prose(text);
    let mut targets = Vec::new();
    let mut rest = text.as_str();
    while let Some(at) = rest.find("](") {
        let after = &rest[at + 2..];
        let end = after.find([')', ' ', '\n']).unwrap_or(after.len());
        targets.push(after[..end].to_string());
        rest = &after[end..];
    }
    targets
}

fn is_relative(target: &str) -> bool {
    !(target.contains("://") || target.starts_with("mailto:") || target.is_empty())
}

/// GitHub's anchor of a heading: lower case, letters, digits, `-` and `_` kept,
/// spaces made `-`, everything else dropped.
fn anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

/// The anchors of the headings of a Markdown file (outside code blocks).
fn anchors(text: &str) -> BTreeSet<String> {
    let mut fenced = false;
    let mut out = BTreeSet::new();
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced && line.starts_with('#') {
            out.insert(anchor(line.trim_start_matches('#')));
        }
    }
    out
}

/// The problems with the relative links of one Markdown file.
fn broken_links(file: &Path) -> Vec<String> {
    let text = read(file);
    let dir = file.parent().unwrap();
    let shown = file.strip_prefix(root()).unwrap_or(file).display();
    let mut broken = Vec::new();
    for target in link_targets(&text).into_iter().filter(|t| is_relative(t)) {
        let (path, fragment) = match target.split_once('#') {
            Some((p, f)) => (p, Some(f)),
            None => (target.as_str(), None),
        };
        let linked = if path.is_empty() {
            file.to_path_buf()
        } else {
            dir.join(path)
        };
        if !linked.exists() {
            broken.push(format!("{shown}: `{target}`: no such file"));
            continue;
        }
        let markdown = linked.extension().is_some_and(|x| x == "md");
        if let (Some(fragment), true) = (fragment, markdown) {
            if !anchors(&read(&linked)).contains(fragment) {
                broken.push(format!("{shown}: `{target}`: no such heading"));
            }
        }
    }
    broken
}

#[test]
fn the_readme_fits_in_300_lines() {
    let lines = read(&root().join("README.md")).lines().count();
    assert!(
        lines <= README_MAX_LINES,
        "README.md has {lines} lines (at most {README_MAX_LINES}); move detail to docs/"
    );
}

#[test]
fn the_readme_links_every_page_of_docs() {
    let readme = read(&root().join("README.md"));
    let linked: BTreeSet<String> = link_targets(&readme)
        .into_iter()
        .map(|t| {
            t.split('#')
                .next()
                .unwrap()
                .trim_start_matches("./")
                .to_string()
        })
        .collect();
    let pages = doc_pages();
    assert!(!pages.is_empty(), "docs/ has no pages");
    for page in pages {
        let name = format!("docs/{}", page.file_name().unwrap().to_string_lossy());
        assert!(linked.contains(&name), "README.md does not link {name}");
    }
}

#[test]
fn every_relative_link_points_to_a_file_that_exists() {
    let mut files = vec![root().join("README.md")];
    files.extend(doc_pages());
    let broken: Vec<String> = files.iter().flat_map(|f| broken_links(f)).collect();
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_link_reader_finds_links_and_skips_code() {
    let text =
        "see [a](docs/a.md#x) and ![p](img.png \"t\")\n`[no](code.md)`\n```\n[no](f.md)\n```\n";
    assert_eq!(link_targets(text), ["docs/a.md#x", "img.png"]);
    assert_eq!(
        anchor(" Scenes nobody wrote: `trajred fuzz`"),
        "scenes-nobody-wrote-trajred-fuzz"
    );
    assert!(!is_relative("https://rapier.rs"));
}

#[test]
fn every_test_file_has_a_row_in_the_testing_page() {
    let page = read(&root().join("docs/testing.md"));
    let mut missing = Vec::new();
    for entry in fs::read_dir(root().join("tests")).expect("tests/") {
        let name = entry
            .expect("entry")
            .file_name()
            .into_string()
            .expect("utf-8");
        if name.ends_with(".rs") && !page.contains(&format!("| `{name}` |")) {
            missing.push(name);
        }
    }
    assert!(
        missing.is_empty(),
        "docs/testing.md has no row for {missing:?}"
    );
}

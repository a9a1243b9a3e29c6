//! The source tree's shape: one job per file, so no file of `src/` or `shaders/` runs past 600
//! lines; and types in their owners' files, so no two sibling files of a module import each other,
//! directly or round a longer loop (a module's root, `mod.rs` or `NAME.rs` beside `NAME/`, may
//! re-export its children, which may use it: that is not a cycle between siblings).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_LINES: usize = 600;

fn files(dir: &Path, exts: &[&str], out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, exts, out);
        } else if p.extension().is_some_and(|x| exts.iter().any(|e| x == *e)) {
            out.push(p);
        }
    }
}

#[test]
fn no_source_file_is_longer_than_600_lines() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut all = Vec::new();
    files(&root.join("src"), &["rs"], &mut all);
    files(&root.join("shaders"), &["comp", "glsl"], &mut all);
    assert!(all.len() > 50, "only {} source files found", all.len());
    let long: Vec<String> = all
        .iter()
        .filter_map(|p| {
            let n = std::fs::read_to_string(p).unwrap().lines().count();
            (n > MAX_LINES).then(|| format!("{} ({n} lines)", p.strip_prefix(root).unwrap().display()))
        })
        .collect();
    assert!(long.is_empty(), "files over {MAX_LINES} lines: {long:?}");
}

/// The sibling modules that `text` names through `super::NAME` in its `use` lines.
fn siblings_used(text: &str, siblings: &BTreeSet<String>) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut in_use = false;
    for line in text.lines() {
        let l = line.trim_start();
        if l.starts_with("use ") || l.starts_with("pub use ") || l.starts_with("pub(crate) use ") {
            in_use = true;
        }
        if in_use {
            for part in l.split("super::").skip(1) {
                let name: String = part.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                if siblings.contains(&name) {
                    out.insert(name);
                }
            }
            if l.contains(';') {
                in_use = false;
            }
        }
    }
    out
}

#[test]
fn no_two_sibling_files_import_each_other() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut dirs = vec![root.clone()];
    let mut checked = 0;
    let mut cycles = Vec::new();
    while let Some(dir) = dirs.pop() {
        // Sibling modules of this directory: NAME.rs files, and NAME/ folders (with mod.rs).
        let mut siblings = BTreeMap::new();
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p.clone());
                if p.join("mod.rs").is_file() {
                    siblings.insert(p.file_name().unwrap().to_string_lossy().into_owned(), p.join("mod.rs"));
                }
            } else if p.extension().is_some_and(|x| x == "rs") {
                let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
                if !["mod", "lib", "main"].contains(&stem.as_str()) {
                    siblings.insert(stem, p);
                }
            }
        }
        let names: BTreeSet<String> = siblings.keys().cloned().collect();
        let graph: BTreeMap<String, BTreeSet<String>> = siblings
            .iter()
            .map(|(n, p)| (n.clone(), siblings_used(&std::fs::read_to_string(p).unwrap(), &names)))
            .collect();
        checked += graph.values().map(BTreeSet::len).sum::<usize>();
        // A cycle: a path from a module back to itself.
        for start in graph.keys() {
            let mut stack: Vec<Vec<String>> = vec![vec![start.clone()]];
            while let Some(path) = stack.pop() {
                for next in &graph[path.last().unwrap()] {
                    if next == start {
                        cycles.push(format!(
                            "{}: {} -> {start}",
                            dir.strip_prefix(&root).unwrap().display(),
                            path.join(" -> ")
                        ));
                    } else if !path.contains(next) && path.len() < 8 {
                        let mut p = path.clone();
                        p.push(next.clone());
                        stack.push(p);
                    }
                }
            }
        }
    }
    assert!(checked > 50, "only {checked} sibling imports found: the scan reads nothing");
    cycles.sort();
    cycles.dedup();
    assert!(cycles.is_empty(), "sibling files that import each other:\n{}", cycles.join("\n"));
}

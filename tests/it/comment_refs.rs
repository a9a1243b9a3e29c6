//! Every path that a comment names exists, so that a moved or renamed file leaves no comment
//! pointing at nothing. A path is a word that starts with one of the repository's top-level
//! folders (`src/trace.rs`, `shaders/include/path.glsl`, `docs/exact.md`, `src/occluders/`); a
//! comment is what follows `//` on a line of a `.rs`, `.glsl` or `.comp` file. Patterns are not
//! paths and are skipped: a `*` or `{` in the word, or a name in capitals that is not there
//! (`shaders/*.comp`, `scenes/{name}.toml`, `scenes/NAME.toml`).
//!
//! Every folder is scanned, `shaders/` included.

use std::path::{Path, PathBuf};

/// Top-level folders whose files are not scanned (none: every comment is checked).
const NOT_SCANNED: &[&str] = &[];

/// The repository's root.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Whether `name` is a folder that holds no sources of the repository: build outputs and hidden
/// folders (`.git`).
fn ignored(name: &str) -> bool {
    name == "target" || name.starts_with('.')
}

/// The `.rs`, `.glsl` and `.comp` files under `dir`, recursively.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()));
    for entry in entries {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            if !ignored(&name) {
                sources(&path, out);
            }
        } else if name.ends_with(".rs") || name.ends_with(".glsl") || name.ends_with(".comp") {
            out.push(path);
        }
    }
}

/// Characters a path in a comment is made of.
fn path_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || "_./-*{}".contains(c)
}

/// The paths that the comment text `comment` names: words that start with `folder/` for one of
/// `folders`, not inside a longer path (a URL's `…/src/…`), trailing full stops dropped.
fn paths_in(comment: &str, folders: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    for (i, _) in comment.char_indices() {
        if comment[..i].chars().next_back().is_some_and(path_char) {
            continue;
        }
        let rest = &comment[i..];
        if !folders.iter().any(|f| rest.starts_with(f.as_str()) && rest[f.len()..].starts_with('/')) {
            continue;
        }
        let end = rest.find(|c: char| !path_char(c)).unwrap_or(rest.len());
        out.push(rest[..end].trim_end_matches('.').to_owned());
    }
    out
}

/// Whether `path` is a pattern standing for paths rather than a path (see the module's doc).
fn is_pattern(path: &str, exists: bool) -> bool {
    let capitals = |seg: &str| {
        let stem = seg.split('.').next().unwrap_or("");
        stem.chars().any(|c| c.is_ascii_uppercase())
            && stem.chars().all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
    };
    path.contains(['*', '{', '}']) || (!exists && path.split('/').any(capitals))
}

#[test]
fn every_path_a_comment_names_exists() {
    let root = root();
    let mut folders = Vec::new();
    for entry in std::fs::read_dir(&root).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() && !ignored(&name) {
            folders.push(name);
        }
    }
    assert!(folders.iter().any(|f| f == "src"), "no src/ in {}", root.display());
    let mut files = Vec::new();
    for f in folders.iter().filter(|f| !NOT_SCANNED.contains(&f.as_str())) {
        sources(&root.join(f), &mut files);
    }
    // The top level's own sources (build.rs).
    for entry in std::fs::read_dir(&root).unwrap() {
        let path = entry.unwrap().path();
        if path.is_file() && path.extension().is_some_and(|e| e == "rs") {
            files.push(path);
        }
    }
    files.sort();
    let (mut checked, mut missing) = (0, Vec::new());
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            let Some(k) = line.find("//") else { continue };
            for path in paths_in(&line[k + 2..], &folders) {
                let exists = root.join(&path).exists();
                if is_pattern(&path, exists) {
                    continue;
                }
                checked += 1;
                if !exists {
                    let shown = file.strip_prefix(&root).unwrap_or(file).display().to_string();
                    missing.push(format!("{shown}:{}: {path}", n + 1));
                }
            }
        }
    }
    assert!(checked > 20, "only {checked} paths found in the comments of {} files", files.len());
    assert!(missing.is_empty(), "comments name paths that do not exist:\n{}", missing.join("\n"));
}

/// The scan finds what it should and skips what it should.
#[test]
fn the_scan_reads_paths_and_skips_patterns_and_urls() {
    let folders = vec!["src".to_owned(), "shaders".to_owned(), "scenes".to_owned()];
    let found = paths_in(
        " twin of src/trace.rs (see `shaders/include/path.glsl`), https://x.org/src/a.rs, src/gpu/.",
        &folders,
    );
    assert_eq!(found, ["src/trace.rs", "shaders/include/path.glsl", "src/gpu/"]);
    assert!(is_pattern("shaders/*.comp", false));
    assert!(is_pattern("scenes/{name}.toml", false));
    assert!(is_pattern("scenes/NAME.toml", false));
    assert!(!is_pattern("src/occluders.rs", false));
    assert!(!is_pattern("fuzz/README.md", true));
}

//! Every item that a comment names exists where the comment says. Two forms are checked:
//! - a Rust path of the crate, `render::image::to_srgb8` or `crate::trace::LEAVE_TOLERANCE`: its
//!   modules are files under src/, and its item (and a method or variant after it) is declared
//!   or re-exported in the last one;
//! - "`NAME` in FILE" (`leave_t_min` in trace.glsl, `intersect_face` in src/trace.rs): the file
//!   exists (found by name under src/ and shaders/ when no folder is given) and has NAME in it.
//!
//! So a renamed function, a moved constant or a "twin of X" whose X went away fails here, not
//! in a reader's head. Comments are what follows `//` on a line of a `.rs`, `.glsl` or `.comp`
//! file; paths with `super::` or `self::`, and paths of other crates, are not checked.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The repository's root.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `.rs`, `.glsl` and `.comp` files under `dir`, recursively.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            if name != "target" && !name.starts_with('.') {
                sources(&path, out);
            }
        } else if name.ends_with(".rs") || name.ends_with(".glsl") || name.ends_with(".comp") {
            out.push(path);
        }
    }
}

fn ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Whether `word` occurs in `text` as a whole identifier.
fn has_word(text: &str, word: &str) -> bool {
    text.match_indices(word).any(|(i, _)| {
        !text[..i].chars().next_back().is_some_and(ident_char)
            && !text[i + word.len()..].chars().next().is_some_and(ident_char)
    })
}

/// Whether the Rust source `text` declares or re-exports `name` (an item, a field, a variant or
/// a method: each is a word after a keyword, a `use` or at the start of a declaration line).
fn declares(text: &str, name: &str) -> bool {
    text.lines().any(|line| {
        let code = line.split("//").next().unwrap_or("").trim_start();
        let code =
            code.strip_prefix("pub(crate) ").or_else(|| code.strip_prefix("pub(super) ")).unwrap_or(code);
        let code = code.strip_prefix("pub ").unwrap_or(code);
        let keyword = [
            "fn ",
            "struct ",
            "enum ",
            "const ",
            "static ",
            "type ",
            "trait ",
            "mod ",
            "union ",
            "macro_rules! ",
        ]
        .iter()
        .any(|k| {
            code.strip_prefix(k)
                .is_some_and(|r| r.starts_with(name) && !r[name.len()..].starts_with(ident_char))
        });
        let const_fn = code.strip_prefix("const fn ").is_some_and(|r| r.starts_with(name));
        let used = code.starts_with("use ") && has_word(code, name);
        // A field (`name: T`) or a variant (`Name,` `Name {` `Name(`).
        let member = code.starts_with(name)
            && code[name.len()..].trim_start().starts_with([':', ',', '{', '(', '='])
            && !code[name.len()..].starts_with("::");
        keyword || const_fn || used || member
    })
}

/// The Rust paths of this crate in a comment: `a::b::c` whose first segment is a module of
/// src/ (after `crate::` or `beamseg::`).
fn rust_paths(comment: &str, modules: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let chars: Vec<(usize, char)> = comment.char_indices().collect();
    let mut k = 0;
    while k < chars.len() {
        let (i, c) = chars[k];
        let starts = (ident_char(c) && !c.is_ascii_digit())
            && !comment[..i]
                .chars()
                .next_back()
                .is_some_and(|p| ident_char(p) || p == ':' || p == '.' || p == '/');
        if !starts {
            k += 1;
            continue;
        }
        let end = comment[i..].find(|c: char| !(ident_char(c) || c == ':')).map_or(comment.len(), |e| i + e);
        let word = comment[i..end].trim_end_matches(':');
        k = chars.iter().position(|&(j, _)| j >= end).unwrap_or(chars.len());
        if !word.contains("::") || comment[end..].starts_with(['<', '/']) {
            continue;
        }
        let mut segs: Vec<String> = word.split("::").map(str::to_owned).collect();
        if segs.iter().any(|s| s.is_empty()) {
            continue;
        }
        if segs[0] == "crate" || segs[0] == "beamseg" {
            segs.remove(0);
        }
        if !segs.is_empty() && modules.contains(&segs[0]) {
            out.push(segs);
        }
    }
    out
}

/// Why the crate path `segs` does not resolve, or `None` when it does.
fn unresolved(src: &Path, segs: &[String], texts: &mut HashMap<PathBuf, String>) -> Option<String> {
    let mut dir = src.to_path_buf();
    let mut file = None;
    let mut k = 0;
    while k < segs.len() {
        let (flat, nested) = (dir.join(format!("{}.rs", segs[k])), dir.join(&segs[k]).join("mod.rs"));
        let next = if flat.is_file() {
            Some(flat)
        } else if nested.is_file() {
            Some(nested)
        } else {
            None
        };
        match next {
            Some(f) => {
                dir = dir.join(&segs[k]);
                file = Some(f);
                k += 1;
            }
            None => break,
        }
    }
    let file = file?;
    let text = texts.entry(file.clone()).or_insert_with(|| std::fs::read_to_string(&file).unwrap());
    let shown = file.strip_prefix(src.parent().unwrap()).unwrap().display().to_string();
    match &segs[k..] {
        [] => None,
        [item, rest @ ..] => {
            if !declares(text, item) {
                return Some(format!("{shown} declares no `{item}`"));
            }
            // A method or variant after a type: in the file that declares the type (this one,
            // or for a re-export one under the module's folder), where its impls sit.
            let m = rest.first()?;
            if declares(text, m) {
                return None;
            }
            let mut under = Vec::new();
            if dir.is_dir() {
                sources(&dir, &mut under);
            }
            let declares_type =
                |t: &str| ["struct", "enum", "trait"].iter().any(|k| has_word(t, &format!("{k} {item}")));
            let type_file = under.iter().find(|f| declares_type(&std::fs::read_to_string(f).unwrap()));
            match type_file {
                Some(f) if declares(&std::fs::read_to_string(f).unwrap(), m) => None,
                _ => Some(format!("{shown} declares no `{m}` (of `{item}`)")),
            }
        }
    }
}

/// "`NAME` in FILE" pairs of a comment.
fn named_in_file(comment: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let parts: Vec<&str> = comment.split('`').collect();
    // Odd parts are inside backticks.
    for k in (1..parts.len()).step_by(2) {
        let name = parts[k].trim_end_matches("()");
        if name.is_empty() || !name.chars().all(ident_char) {
            continue;
        }
        let after = parts.get(k + 1).copied().unwrap_or("");
        let Some(rest) = after.strip_prefix(" in ") else { continue };
        let file = if rest.is_empty() { parts.get(k + 2).copied().unwrap_or("") } else { rest };
        let file: String = file.chars().take_while(|&c| ident_char(c) || c == '.' || c == '/').collect();
        let file = file.trim_end_matches('.').to_owned();
        if [".rs", ".glsl", ".comp"].iter().any(|e| file.ends_with(e)) {
            out.push((name.to_owned(), file));
        }
    }
    out
}

#[test]
fn every_item_a_comment_names_exists() {
    let root = root();
    let src = root.join("src");
    let mut modules: Vec<String> = std::fs::read_dir(&src)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter_map(|p| {
            let name = p.file_stem()?.to_string_lossy().into_owned();
            (p.is_dir() || p.extension().is_some_and(|e| e == "rs")).then_some(name)
        })
        .filter(|m| m != "lib" && m != "main")
        .collect();
    modules.sort();
    let mut files = Vec::new();
    for dir in ["src", "shaders", "tests", "benches", "examples"] {
        sources(&root.join(dir), &mut files);
    }
    files.sort();
    let by_name = |name: &str| -> Vec<PathBuf> {
        let mut all = Vec::new();
        sources(&root.join("src"), &mut all);
        sources(&root.join("shaders"), &mut all);
        all.into_iter().filter(|p| p.file_name().is_some_and(|n| n == name)).collect()
    };
    let mut texts = HashMap::new();
    let (mut checked, mut wrong) = (0, Vec::new());
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        let shown = file.strip_prefix(&root).unwrap().display().to_string();
        for (n, line) in text.lines().enumerate() {
            let Some(at) = line.find("//") else { continue };
            let comment = &line[at + 2..];
            for segs in rust_paths(comment, &modules) {
                checked += 1;
                if let Some(why) = unresolved(&src, &segs, &mut texts) {
                    wrong.push(format!("{shown}:{}: {}: {why}", n + 1, segs.join("::")));
                }
            }
            for (name, target) in named_in_file(comment) {
                let found = if target.contains('/') { vec![root.join(&target)] } else { by_name(&target) };
                let Some(path) = found.iter().find(|p| p.is_file()) else {
                    wrong.push(format!("{shown}:{}: `{name}` in {target}: no such file", n + 1));
                    continue;
                };
                checked += 1;
                let body = std::fs::read_to_string(path).unwrap();
                if !has_word(&body, &name) {
                    wrong.push(format!("{shown}:{}: `{name}` is not in {target}", n + 1));
                }
            }
        }
    }
    assert!(checked > 40, "only {checked} named items found in the comments of {} files", files.len());
    assert!(wrong.is_empty(), "comments name items that do not exist:\n{}", wrong.join("\n"));
}

/// The scan reads both forms and leaves other crates' paths alone.
#[test]
fn the_scan_reads_crate_paths_and_names_in_files() {
    let modules = vec!["render".to_owned(), "path".to_owned()];
    let found = rust_paths(
        " twin of render::image::to_srgb8, crate::path::TRACED; std::mem::take, a/render::x",
        &modules,
    );
    assert_eq!(found, [vec!["render", "image", "to_srgb8"], vec!["path", "TRACED"]]);
    let pairs = named_in_file(" see `leave_t_min` in trace.glsl; `CF_MAX_LEVELS` in `shade_spans.comp`.");
    assert_eq!(
        pairs,
        [
            ("leave_t_min".to_owned(), "trace.glsl".to_owned()),
            ("CF_MAX_LEVELS".to_owned(), "shade_spans.comp".to_owned())
        ]
    );
    assert!(declares("pub(crate) fn to_srgb8(x: f32) {}", "to_srgb8"));
    assert!(declares("pub use crate::glsl_constants::TRACED;", "TRACED"));
    assert!(!declares("let to_srgb8 = 1;", "to_srgb8"));
}

//! Constants from one source: the values the shaders share with the Rust side live in
//! `src/glsl_constants.rs`, and `build.rs` writes the shaders' copy, `constants.glsl`, from it.
//! Claims: the header the shaders were compiled with is the one the Rust constants give; no
//! shader declares one of its names itself, or spells out one of its distinctive values; and
//! every name in it is used by some shader, so the table holds no dead entry.

use beamseg::glsl_constants::{glsl_header, GlslValue, GLSL};
use std::path::{Path, PathBuf};

/// The header `build.rs` generated for this build.
const GENERATED: &str = include_str!(concat!(env!("OUT_DIR"), "/glsl/constants.glsl"));

/// Every `.comp` and `.glsl` file under shaders/, with its text.
fn shaders() -> Vec<(PathBuf, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut files: Vec<_> = std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().path()).collect();
    files.extend(std::fs::read_dir(root.join("include")).unwrap().map(|e| e.unwrap().path()));
    files.sort();
    files
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "comp" || e == "glsl"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect()
}

/// The code of a GLSL line, without its `//` comment.
fn code(line: &str) -> &str {
    line.split_once("//").map_or(line, |(c, _)| c)
}

/// The name a line declares, for `const TYPE NAME = …` and `#define NAME …`.
fn declared(line: &str) -> Option<&str> {
    let line = code(line).trim_start();
    let rest = if let Some(r) = line.strip_prefix("const ") {
        r.split_once('=')?.0.split_whitespace().last()?
    } else {
        line.strip_prefix("#define ")?.split(|c: char| !(c.is_alphanumeric() || c == '_')).next()?
    };
    Some(rest)
}

#[test]
fn the_shaders_were_compiled_with_the_header_the_rust_constants_give() {
    assert_eq!(GENERATED, glsl_header(), "build.rs wrote a header other than glsl_header()");
    for (name, _) in GLSL {
        assert_eq!(
            GENERATED.matches(&format!(" {name} = ")).count(),
            1,
            "{name} is declared once in the header"
        );
    }
}

#[test]
fn no_shader_declares_a_shared_constant_itself() {
    let mut wrong = Vec::new();
    for (path, text) in shaders() {
        for (n, line) in text.lines().enumerate() {
            if let Some(name) = declared(line).filter(|d| GLSL.iter().any(|(g, _)| g == d)) {
                wrong.push(format!(
                    "{}:{}: declares {name}, which comes from constants.glsl",
                    path.display(),
                    n + 1
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// Whether `code` (lower case) holds `lit` as a whole literal, with or without a `u` suffix: not
/// inside a longer number or name (0x8000000 is not in 0x80000000).
fn contains_literal(code: &str, lit: &str) -> bool {
    let word = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '.';
    code.match_indices(lit).any(|(at, _)| {
        let before = code[..at].chars().next_back();
        let rest = &code[at + lit.len()..];
        let after = rest.strip_prefix('u').unwrap_or(rest).chars().next();
        !before.is_some_and(word) && !after.is_some_and(word)
    })
}

#[test]
fn no_shader_spells_out_a_distinctive_shared_value() {
    // Values too common to be telling (0xffffffff is also "no face", 0x80000000 a leaf bit) are
    // left out; the FNV constants and the span window are not.
    let mut literals = Vec::new();
    for (name, value) in GLSL {
        match *value {
            GlslValue::Uint(v) if v >= 0x1_0000 && ![u32::MAX, u32::MAX - 1, 0x8000_0000].contains(&v) => {
                literals.push((*name, v.to_string()));
                literals.push((*name, format!("0x{v:x}")));
            }
            GlslValue::Float(v) if v.fract() != 0.0 => literals.push((*name, format!("{v:?}"))),
            _ => {}
        }
    }
    assert!(literals.len() >= 5, "only {} distinctive values to look for", literals.len());
    let mut wrong = Vec::new();
    for (path, text) in shaders() {
        for (n, line) in text.lines().enumerate() {
            let code = code(line).to_ascii_lowercase();
            for (name, lit) in &literals {
                if contains_literal(&code, lit) {
                    wrong.push(format!(
                        "{}:{}: spells out {lit}, the value of {name}",
                        path.display(),
                        n + 1
                    ));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn every_shared_constant_is_used_by_a_shader() {
    let all: String = shaders().into_iter().map(|(_, t)| t).collect();
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    let unused: Vec<&str> = GLSL
        .iter()
        .map(|(name, _)| *name)
        .filter(|name| {
            !all.match_indices(name).any(|(i, _)| {
                let before = all[..i].chars().next_back().is_some_and(is_word);
                let after = all[i + name.len()..].chars().next().is_some_and(is_word);
                !before && !after
            })
        })
        .collect();
    assert!(unused.is_empty(), "glsl_constants::GLSL names constants no shader uses: {unused:?}");
}

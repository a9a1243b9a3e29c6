//! Constants from one source: a shader constant that copies a Rust one says so in a comment
//! (`const uint TRACED = 0xfffffffeu;  // path::TRACED`). Claim: every such copy in shaders/ has the
//! value of the Rust item it names, every item named is one this test knows, and there are such
//! copies to check. So a Rust constant changed without its shader copies, or a copy edited on its
//! own, fails here.

use std::path::Path;

/// The Rust constants that shaders copy, by the path their comments name.
fn rust_value(item: &str) -> Option<f64> {
    Some(match item {
        "path::TRACED" => f64::from(beamseg::path::TRACED),
        "closed_form::MAX_LEVELS" => beamseg::closed_form::MAX_LEVELS as f64,
        "closed_form::MAX_LIGHTS" => beamseg::closed_form::MAX_LIGHTS as f64,
        "closed_form::ENDS_IN_BACKGROUND" => f64::from(beamseg::closed_form::ENDS_IN_BACKGROUND),
        "occluders::WALK_BVH" => f64::from(beamseg::occluders::WALK_BVH),
        "occluders::SHADOWED" => f64::from(beamseg::occluders::SHADOWED),
        "occluders::GRID" => f64::from(beamseg::occluders::GRID),
        "render::walk::WALK_CHUNK" => f64::from(beamseg::render::walk::WALK_CHUNK),
        _ => return None,
    })
}

/// A GLSL literal as a number: decimal or hex, with an optional `u` suffix, or a float.
fn glsl_value(text: &str) -> Option<f64> {
    let t = text.trim().trim_end_matches('u');
    match t.strip_prefix("0x") {
        Some(hex) => u64::from_str_radix(hex, 16).ok().map(|v| v as f64),
        None => t.parse().ok(),
    }
}

#[test]
fn shader_copies_of_rust_constants_have_their_values() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut files: Vec<_> = std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().path()).collect();
    files.extend(std::fs::read_dir(root.join("include")).unwrap().map(|e| e.unwrap().path()));
    let (mut checked, mut wrong) = (0, Vec::new());
    for file in files.iter().filter(|p| p.extension().is_some_and(|e| e == "comp" || e == "glsl")) {
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            // `const TYPE NAME = VALUE;  // a::b::ITEM...`
            let Some(rest) = line.trim_start().strip_prefix("const ") else { continue };
            let Some((decl, comment)) = rest.split_once("//") else { continue };
            let item: String = comment
                .trim_start()
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            let item = item.trim_end_matches(':').to_owned();
            if !item.contains("::") {
                continue;
            }
            let value = decl.split_once('=').and_then(|(_, v)| glsl_value(v.trim().trim_end_matches(';')));
            let at = format!("{}:{}", file.strip_prefix(&root).unwrap().display(), n + 1);
            match (rust_value(&item), value) {
                (Some(r), Some(v)) if r == v => checked += 1,
                (Some(r), v) => wrong.push(format!("{at}: {item} is {r}, the shader says {v:?}")),
                (None, _) => wrong.push(format!("{at}: names {item}, which this test does not know: add it")),
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    assert!(checked >= 10, "only {checked} shader copies of Rust constants found");
}

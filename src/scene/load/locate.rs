//! Finding the scene element behind a byte offset, using the spanned syntax tree of the document.
//! serde's errors only carry a span; this turns it into `object "cube"` or `camera.up`.

use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// One step of a path into the document.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Seg {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// Whether `offset` falls into `span` (an empty span matches its own start).
fn covers(span: &std::ops::Range<usize>, offset: usize) -> bool {
    (span.start <= offset && offset < span.end) || (span.is_empty() && span.start == offset)
}

/// The deepest path whose key or value span covers `offset`.
pub(super) fn path_at(doc: &Spanned<DeTable<'_>>, offset: usize) -> Vec<Seg> {
    let mut best = Vec::new();
    let mut cur = Vec::new();
    search_table(doc.get_ref(), offset, &mut cur, &mut best);
    best
}

/// Depth-first search of a table: array-of-tables spans only cover the header, so children are
/// searched even when their parent's span does not cover the offset.
fn search_table(t: &DeTable<'_>, offset: usize, cur: &mut Vec<Seg>, best: &mut Vec<Seg>) {
    for (k, v) in t.iter() {
        cur.push(Seg::Key(k.get_ref().to_string()));
        if (covers(&k.span(), offset) || covers(&v.span(), offset)) && cur.len() > best.len() {
            *best = cur.clone();
        }
        search_value(v.get_ref(), offset, cur, best);
        cur.pop();
    }
}

/// Depth-first search below one value.
fn search_value(v: &DeValue<'_>, offset: usize, cur: &mut Vec<Seg>, best: &mut Vec<Seg>) {
    match v {
        DeValue::Table(t) => search_table(t, offset, cur, best),
        DeValue::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                cur.push(Seg::Index(i));
                if covers(&e.span(), offset) && cur.len() > best.len() {
                    *best = cur.clone();
                }
                search_value(e.get_ref(), offset, cur, best);
                cur.pop();
            }
        }
        _ => {}
    }
}

/// The value at a table key, if `v` is a table that has it.
fn get<'a, 'i>(v: &'a DeValue<'i>, key: &str) -> Option<&'a DeValue<'i>> {
    match v {
        DeValue::Table(t) => t.iter().find(|(k, _)| k.get_ref() == key).map(|(_, v)| v.get_ref()),
        _ => None,
    }
}

/// The string at a table key, if there is one.
fn get_str<'a>(v: &'a DeValue<'_>, key: &str) -> Option<&'a str> {
    match get(v, key) {
        Some(DeValue::String(s)) => Some(s.as_ref()),
        _ => None,
    }
}

/// How messages name object `index`: its `name`, else `TYPE#INDEX`.
pub(super) fn object_element(name: Option<&str>, kind: Option<&str>, index: usize) -> String {
    match name {
        Some(n) => format!("object \"{n}\""),
        None => format!("object \"{}#{index}\"", kind.unwrap_or("object")),
    }
}

/// How messages name material `name`.
pub(super) fn material_element(name: &str) -> String {
    format!("material \"{name}\"")
}

/// How messages name light `index`.
pub(super) fn light_element(index: usize) -> String {
    format!("light #{index}")
}

/// The element a path points into, named as in every other message.
pub(super) fn element_of(doc: &Spanned<DeTable<'_>>, path: &[Seg]) -> Option<String> {
    let root = doc.get_ref();
    let first = match path.first() {
        Some(Seg::Key(k)) => k.as_str(),
        _ => return None,
    };
    let top = root.iter().find(|(k, _)| k.get_ref() == first).map(|(_, v)| v.get_ref());
    match (first, path.get(1)) {
        ("camera" | "render", Some(Seg::Key(k))) => Some(format!("{first}.{k}")),
        ("light", Some(Seg::Index(i))) => Some(light_element(*i)),
        ("material", Some(Seg::Key(name))) => Some(material_element(name)),
        ("object", Some(Seg::Index(i))) => {
            let obj = match top {
                Some(DeValue::Array(a)) => a.get(*i).map(|e| e.get_ref()),
                _ => None,
            };
            let name = obj.and_then(|o| get_str(o, "name"));
            let kind = obj.and_then(|o| get_str(o, "type"));
            Some(object_element(name, kind, *i))
        }
        _ => Some(first.to_string()),
    }
}

/// A NaN or infinite number somewhere in the document.
pub(super) struct NonFinite {
    /// Path to the number.
    pub path: Vec<Seg>,
    /// Span of the literal.
    pub span: std::ops::Range<usize>,
    /// The literal as written.
    pub text: String,
}

/// The first (in file order) NaN or infinite float literal, which serde would pass on silently.
pub(super) fn first_non_finite(doc: &Spanned<DeTable<'_>>) -> Option<NonFinite> {
    let mut found: Option<NonFinite> = None;
    let mut cur = Vec::new();
    scan_table(doc.get_ref(), &mut cur, &mut found);
    found
}

/// Records a non-finite float at `span` if it comes before the one found so far.
fn note(found: &mut Option<NonFinite>, cur: &[Seg], v: &Spanned<DeValue<'_>>) {
    if let DeValue::Float(f) = v.get_ref() {
        let text = f.as_str().to_ascii_lowercase();
        if (text.contains("nan") || text.contains("inf"))
            && found.as_ref().is_none_or(|n| v.span().start < n.span.start)
        {
            *found = Some(NonFinite { path: cur.to_vec(), span: v.span(), text: f.as_str().to_string() });
        }
    }
}

/// Scans a table for non-finite floats.
fn scan_table(t: &DeTable<'_>, cur: &mut Vec<Seg>, found: &mut Option<NonFinite>) {
    for (k, v) in t.iter() {
        cur.push(Seg::Key(k.get_ref().to_string()));
        note(found, cur, v);
        scan_value(v.get_ref(), cur, found);
        cur.pop();
    }
}

/// Scans below one value for non-finite floats.
fn scan_value(v: &DeValue<'_>, cur: &mut Vec<Seg>, found: &mut Option<NonFinite>) {
    match v {
        DeValue::Table(t) => scan_table(t, cur, found),
        DeValue::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                cur.push(Seg::Index(i));
                note(found, cur, e);
                scan_value(e.get_ref(), cur, found);
                cur.pop();
            }
        }
        _ => {}
    }
}

/// `object[2].vertices[1][0]`-style rendering of a path, for messages.
pub(super) fn path_string(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "[camera]\nfov = 4.0\n[[object]]\ntype = \"box\"\nname = \"a\"\n[[object]]\ntype = \"quad\"\nvertices = [[0, 0, 0], [1, nan, 0]]\n[material.red]\nkd = 1\n";

    #[test]
    fn offsets_map_to_elements() {
        let doc = DeTable::parse(DOC).expect("valid toml");
        let at = |needle: &str| {
            let off = DOC.find(needle).expect("needle in doc");
            element_of(&doc, &path_at(&doc, off))
        };
        assert_eq!(at("fov").as_deref(), Some("camera.fov"));
        assert_eq!(at("\"box\"").as_deref(), Some("object \"a\""));
        assert_eq!(at("[1, nan").as_deref(), Some("object \"quad#1\""));
        assert_eq!(at("kd").as_deref(), Some("material \"red\""));
    }

    #[test]
    fn nan_is_found_with_its_path() {
        let doc = DeTable::parse(DOC).expect("valid toml");
        let nf = first_non_finite(&doc).expect("nan present");
        assert_eq!(path_string(&nf.path), "object[1].vertices[1][1]");
        assert_eq!(&DOC[nf.span.clone()], "nan");
    }
}

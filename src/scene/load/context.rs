//! What every object builder is given: the scene file (for messages and relative paths) and its
//! materials by name.

use super::raw::{RawObject, Str};
use crate::scene::error::{line_column, write_located};
use crate::scene::{SceneError, SceneErrorKind};
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// What the object builders need to name materials and report errors.
pub(super) struct FileContext<'a> {
    /// The scene file, for messages.
    pub(super) file: &'a Path,
    /// Its text, for turning spans into line:column.
    pub(super) text: &'a str,
    /// Directory that relative OBJ paths start from.
    pub(super) dir: PathBuf,
    /// Material name → index into the scene's materials.
    pub(super) materials: HashMap<String, usize>,
    /// Files its objects name beyond their own `file` (an OBJ's `mtllib` libraries, read or not):
    /// inputs that no output may replace, added to the scene's sources.
    pub(super) named_files: std::cell::RefCell<Vec<PathBuf>>,
}

impl FileContext<'_> {
    /// An error about `element` located at `span`.
    pub(super) fn err(
        &self,
        kind: SceneErrorKind,
        element: &str,
        span: Option<Range<usize>>,
        msg: impl Into<String>,
    ) -> SceneError {
        SceneError::new(self.file, kind, msg).with_element(element).at_span(self.text, span)
    }

    /// A warning line in the same `FILE:LINE:COL: ELEMENT: message` form as errors.
    pub(super) fn warning(&self, element: &str, span: Option<Range<usize>>, msg: &str) -> String {
        let (line, column) = match span {
            Some(s) => {
                let (l, c) = line_column(self.text, s.start);
                (Some(l), Some(c))
            }
            None => (None, None),
        };
        let mut out = String::new();
        // Writing into a String cannot fail.
        let _ = write_located(&mut out, self.file, line, column, Some(element), msg);
        out
    }

    /// Index of the material called `name`, or an UnknownMaterial error at its span.
    pub(super) fn material(&self, name: &Str, element: &str) -> Result<usize, SceneError> {
        self.materials.get(name.get_ref()).copied().ok_or_else(|| {
            let mut known: Vec<&str> = self.materials.keys().map(String::as_str).collect();
            known.sort_unstable();
            let defined = if known.is_empty() { "none".to_string() } else { known.join(", ") };
            self.err(
                SceneErrorKind::UnknownMaterial,
                element,
                Some(name.span()),
                format!("unknown material `{}` (defined: {defined})", name.get_ref()),
            )
        })
    }
}

/// The value of a required key, or a MissingKey error pointing at the object's `type`.
pub(super) fn require<'a, T>(
    ctx: &FileContext<'_>,
    v: &'a Option<T>,
    key: &str,
    kind: &str,
    element: &str,
    obj: &RawObject,
) -> Result<&'a T, SceneError> {
    v.as_ref().ok_or_else(|| {
        ctx.err(
            SceneErrorKind::MissingKey,
            element,
            Some(obj.kind.span()),
            format!("a {kind} object needs `{key}`"),
        )
    })
}

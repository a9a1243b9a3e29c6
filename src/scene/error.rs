//! Errors of the scene loader: where in which file, which element, what went wrong.

use std::fmt;
use std::path::{Path, PathBuf};

/// What kind of problem a [`SceneError`] reports, so callers and tests can match on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SceneErrorKind {
    /// The scene file (or another file it needs) could not be read.
    Io,
    /// The file is not valid TOML.
    Syntax,
    /// A key that the format does not know, or that is not allowed for this kind of element.
    UnknownKey,
    /// A required key is absent.
    MissingKey,
    /// A value of the wrong type or shape (a string for a number, two numbers for a point,
    /// an unknown object or material type).
    InvalidValue,
    /// A NaN or infinite number.
    InvalidNumber,
    /// A number outside its allowed range.
    OutOfRange,
    /// An object or face refers to a material that is not defined.
    UnknownMaterial,
    /// A face whose vertices do not lie in one plane.
    NonPlanarFace,
    /// A face whose boundary crosses itself, so it cannot be split into convex pieces.
    SelfIntersectingFace,
    /// The camera has no well-defined frame.
    DegenerateCamera,
    /// The scene produced no faces.
    EmptyScene,
    /// A mesh's OBJ file is missing or cannot be parsed.
    ObjFile,
    /// A face refers to a vertex that does not exist, or has fewer than three vertices.
    BadIndex,
    /// A closed solid whose faces are not all counter-clockwise seen from outside.
    WindingInconsistent,
    /// More faces than beamseg handles ([`crate::scene::MAX_FACES`]).
    TooManyFaces,
    /// A glass object that is not a closed solid, lies inside another glass solid, or holds the
    /// camera.
    Glass,
}

/// A scene loading error: `FILE:LINE:COL: ELEMENT: message`, with absent parts left out.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct SceneError {
    /// The file the error is about (the scene file, or the OBJ file of a mesh).
    pub file: PathBuf,
    /// 1-based line of the offending TOML text, where there is one.
    pub line: Option<usize>,
    /// 1-based column (in characters) of the offending TOML text, where there is one.
    pub column: Option<usize>,
    /// The scene element at fault, e.g. `object "mirror-plate" face 3`, `material "red"`, `camera.up`.
    pub element: Option<String>,
    /// What kind of problem this is.
    pub kind: SceneErrorKind,
    /// Human-readable description.
    pub message: String,
}

impl SceneError {
    /// An error with no location and no element yet.
    pub fn new(file: &Path, kind: SceneErrorKind, message: impl Into<String>) -> Self {
        SceneError {
            file: file.to_path_buf(),
            line: None,
            column: None,
            element: None,
            kind,
            message: message.into(),
        }
    }

    /// Sets the element at fault.
    pub fn with_element(mut self, element: impl Into<String>) -> Self {
        self.element = Some(element.into());
        self
    }

    /// Sets line and column from a byte offset into `text` (the text that `file` holds).
    pub fn at_offset(mut self, text: &str, offset: usize) -> Self {
        let (line, column) = line_column(text, offset);
        self.line = Some(line);
        self.column = Some(column);
        self
    }

    /// Sets line and column from an optional byte span into `text`; `None` leaves them unset.
    pub fn at_span(self, text: &str, span: Option<std::ops::Range<usize>>) -> Self {
        match span {
            Some(s) => self.at_offset(text, s.start),
            None => self,
        }
    }

    /// Whether this error is of kind `kind`.
    pub fn is(&self, kind: SceneErrorKind) -> bool {
        self.kind == kind
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_located(f, &self.file, self.line, self.column, self.element.as_deref(), &self.message)
    }
}

/// Writes `FILE:LINE:COL: ELEMENT: message`, leaving out absent parts; shared by errors and warnings.
pub(crate) fn write_located(
    f: &mut impl fmt::Write,
    file: &Path,
    line: Option<usize>,
    column: Option<usize>,
    element: Option<&str>,
    message: &str,
) -> fmt::Result {
    write!(f, "{}", file.display())?;
    if let Some(l) = line {
        write!(f, ":{l}")?;
        if let Some(c) = column {
            write!(f, ":{c}")?;
        }
    }
    if let Some(e) = element {
        write!(f, ": {e}")?;
    }
    write!(f, ": {message}")
}

/// 1-based line and column (counted in characters) of byte `offset` in `text`.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    // A span from a parser always starts on a char boundary, but be safe with foreign offsets.
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

/// A number as an error message shows it: as Rust writes it where that is short, in exponent form
/// where that would run to many digits (`1e300`, not three hundred of them; `1e-30`).
pub(crate) struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if self.0.is_finite() && a != 0.0 && !(1e-4..1e7).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// A vector as an error message shows it: `[x, y, z]`, each component as [`Num`] shows it.
pub(crate) struct Vector(pub glam::DVec3);

impl fmt::Display for Vector {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        write!(f, "[{}, {}, {}]", Num(v.x), Num(v.y), Num(v.z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_messages_are_short() {
        let shown = |v: f64| Num(v).to_string();
        assert_eq!(shown(0.5), "0.5");
        assert_eq!(shown(-3.75), "-3.75");
        assert_eq!(shown(0.0), "0");
        assert_eq!(shown(100000.0), "100000");
        assert_eq!(shown(1e300), "1e300");
        assert_eq!(shown(-1e30), "-1e30");
        assert_eq!(shown(1e-30), "1e-30");
        assert_eq!(shown(f64::NAN), "NaN");
        assert_eq!(shown(f64::INFINITY), "inf");
        assert_eq!(Vector(glam::DVec3::new(-3.75, -0.02, 1e300)).to_string(), "[-3.75, -0.02, 1e300]");
    }

    #[test]
    fn line_column_is_one_based_and_counts_chars() {
        let t = "ab\nçd = 1\n";
        assert_eq!(line_column(t, 0), (1, 1));
        assert_eq!(line_column(t, 3), (2, 1));
        // 'ç' is two bytes but one column.
        assert_eq!(line_column(t, 5), (2, 2));
        assert_eq!(line_column(t, 1000), (3, 1));
    }

    #[test]
    fn display_leaves_out_absent_parts() {
        let e = SceneError::new(Path::new("s.toml"), SceneErrorKind::OutOfRange, "ks = 1.5 is out of range")
            .with_element("material \"red\"");
        assert_eq!(e.to_string(), "s.toml: material \"red\": ks = 1.5 is out of range");
        let e = e.at_offset("a\nbc", 3);
        assert_eq!(e.to_string(), "s.toml:2:2: material \"red\": ks = 1.5 is out of range");
        let e = SceneError::new(Path::new("s.toml"), SceneErrorKind::EmptyScene, "no faces");
        assert_eq!(e.to_string(), "s.toml: no faces");
    }
}

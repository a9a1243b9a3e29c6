//! The scene file as written: serde structs that mirror the TOML, with spans kept on every value
//! that a later check may have to point at. Objects and materials are flat structs (not tagged
//! enums) because serde's tagged enums buffer their content and lose the spans.

use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

/// Exactly `N` numbers: a TOML array of another length (`eye = [1, 2, 3, 4]`) is an error, where
/// serde's fixed-size arrays would silently drop the extra elements.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Exact<const N: usize>(pub [f64; N]);

impl<'de, const N: usize> Deserialize<'de> for Exact<N> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<f64>::deserialize(d)?;
        let n = v.len();
        v.try_into()
            .map(Exact)
            .map_err(|_| serde::de::Error::custom(format!("expected an array of {N} numbers, found {n}")))
    }
}

impl From<Exact<3>> for glam::DVec3 {
    fn from(v: Exact<3>) -> Self {
        glam::DVec3::from(v.0)
    }
}

impl From<Exact<2>> for glam::DVec2 {
    fn from(v: Exact<2>) -> Self {
        glam::DVec2::from(v.0)
    }
}

impl<const N: usize> std::ops::Deref for Exact<N> {
    type Target = [f64; N];
    fn deref(&self) -> &[f64; N] {
        &self.0
    }
}

/// Three numbers with their span.
pub(super) type V3 = Spanned<Exact<3>>;
/// A string with its span.
pub(super) type Str = Spanned<String>;

/// Polyhedron faces: lists of signed vertex indices, each list and index with its span.
pub(super) type IndexFaces = Spanned<Vec<Spanned<Vec<Spanned<i64>>>>>;

/// The whole file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScene {
    // Optional only for scenes whose glTF object brings a camera; checked by the builder.
    #[serde(default)]
    pub camera: Option<Spanned<RawCamera>>,
    #[serde(default)]
    pub render: Option<Spanned<RawRender>>,
    #[serde(default)]
    pub light: Vec<RawLight>,
    #[serde(default)]
    pub material: BTreeMap<Str, RawMaterial>,
    #[serde(default)]
    pub object: Vec<RawObject>,
    #[serde(default)]
    pub keyframe: Vec<RawKeyframe>,
}

/// One `[[keyframe]]`: the keyed values at `frame` (see `keyframes.rs`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawKeyframe {
    // Signed so that a negative frame is reported as out of range, not as a type error.
    pub frame: Spanned<i64>,
    pub interpolation: Option<Str>,
    pub camera: Option<Spanned<RawCameraKeys>>,
    #[serde(default)]
    pub objects: BTreeMap<Str, Spanned<RawObjectKeys>>,
    #[serde(default)]
    pub lights: BTreeMap<Str, Spanned<RawLightKeys>>,
}

/// The camera keys a keyframe may set.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCameraKeys {
    pub eye: Option<V3>,
    pub look_at: Option<V3>,
    pub up: Option<V3>,
    pub fov: Option<Spanned<f64>>,
}

/// The transform keys of an object a keyframe may set.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawObjectKeys {
    pub translate: Option<V3>,
    pub rotate: Option<V3>,
    pub scale: Option<Spanned<RawScale>>,
}

/// The light keys a keyframe may set.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLightKeys {
    pub position: Option<V3>,
    pub intensity: Option<V3>,
}

/// `[camera]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCamera {
    pub eye: V3,
    pub look_at: V3,
    pub up: Option<V3>,
    pub fov: Spanned<f64>,
}

/// `[render]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRender {
    // Signed so that a negative level is reported as out of range, not as a type error.
    pub max_level: Option<Spanned<i64>>,
    pub ambient: Option<V3>,
    pub background: Option<V3>,
}

/// One `[[light]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLight {
    pub position: V3,
    pub intensity: V3,
    #[serde(default)]
    pub shadows: bool,
}

/// One `[material.NAME]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMaterial {
    #[serde(rename = "type")]
    pub kind: Str,
    pub color: Option<V3>,
    pub kd: Option<Spanned<f64>>,
    pub ks: Option<Spanned<f64>>,
    pub tint: Option<V3>,
    pub fresnel: Option<Spanned<bool>>,
    pub ior: Option<Spanned<f64>>,
}

/// `scale = 1.5` or `scale = [sx, sy, sz]`.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(untagged, expecting = "a number or an array of three numbers")]
pub(super) enum RawScale {
    Uniform(f64),
    Axes(Exact<3>),
}

/// One `[[object]]`: the union of every kind's keys; which are allowed is checked per kind.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawObject {
    #[serde(rename = "type")]
    pub kind: Str,
    pub name: Option<Str>,
    // Required for every kind but gltf; checked per kind.
    pub material: Option<Str>,
    pub translate: Option<V3>,
    pub rotate: Option<V3>,
    pub scale: Option<Spanned<RawScale>>,
    // box
    pub min: Option<V3>,
    pub max: Option<V3>,
    pub face_materials: Option<Spanned<BTreeMap<Str, Str>>>,
    // quad, polyhedron
    pub vertices: Option<Spanned<Vec<V3>>>,
    // polyhedron; signed so that a negative index is a bad index, not a type error
    pub faces: Option<IndexFaces>,
    // plate
    pub size: Option<Spanned<Exact<2>>>,
    pub thickness: Option<Spanned<f64>>,
    // plate, prism
    pub side_material: Option<Str>,
    // prism
    pub cap_material: Option<Str>,
    pub base: Option<Spanned<Vec<Spanned<Exact<2>>>>>,
    pub height: Option<Spanned<f64>>,
    // mesh, gltf
    pub file: Option<Str>,
    pub obj_materials: Option<Spanned<bool>>,
}

impl RawObject {
    /// The kind-specific keys that are present, with the span of each value.
    pub fn present_keys(&self) -> Vec<(&'static str, std::ops::Range<usize>)> {
        let mut keys = Vec::new();
        let mut add = |name: &'static str, span: Option<std::ops::Range<usize>>| {
            if let Some(s) = span {
                keys.push((name, s));
            }
        };
        add("min", self.min.as_ref().map(|v| v.span()));
        add("max", self.max.as_ref().map(|v| v.span()));
        add("face_materials", self.face_materials.as_ref().map(|v| v.span()));
        add("vertices", self.vertices.as_ref().map(|v| v.span()));
        add("faces", self.faces.as_ref().map(|v| v.span()));
        add("size", self.size.as_ref().map(|v| v.span()));
        add("thickness", self.thickness.as_ref().map(|v| v.span()));
        add("side_material", self.side_material.as_ref().map(|v| v.span()));
        add("cap_material", self.cap_material.as_ref().map(|v| v.span()));
        add("base", self.base.as_ref().map(|v| v.span()));
        add("height", self.height.as_ref().map(|v| v.span()));
        add("file", self.file.as_ref().map(|v| v.span()));
        add("obj_materials", self.obj_materials.as_ref().map(|v| v.span()));
        keys
    }
}

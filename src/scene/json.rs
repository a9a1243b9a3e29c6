//! The scene as JSON (`beamseg export --format json`), for other renderers to draw the same
//! picture in beamseg's shading model (the Mitsuba 3 peer of `bench`, `bench/peers/`): every face
//! with its id, vertices, plane and material, the camera, lights, materials, and the render
//! settings with the effects simulated. [`from_json`] reads it back into the same scene.
//!
//! The shading model, as the reference tracer computes it (also in the file's `model` field):
//! primary rays through pixel centres; faces one-sided (a ray arriving from behind a face passes
//! it); at each hit of a face with base colour `c`: `ambient * c`, plus for every light with
//! `cos = n · (L - p) / |L - p| > 0` that is not shadowed `c * intensity * kd * cos / |L - p|²`;
//! a shadow ray (only for lights with `shadows`, only when `effects.shadows`) is blocked by any
//! other face, from either side, crossing the segment `p + t (L - p)`, `shadow_eps < t < 1 -
//! shadow_eps`; at a mirror (`ks > 0`) above the last level the reflected ray's radiance is added,
//! weighted by `ks * tint`, with Schlick's `ks + (1 - ks)(1 - cos_i)^5` for `fresnel` materials;
//! a ray that hits nothing adds `background`. Colours are linear; images are written as 8-bit sRGB.
//! Glass materials carry `ior` and `transmittance` (absent otherwise); the model text says how
//! the tracers split rays at them.

use super::{Camera, Effects, Face, Light, Material, ObjectInfo, Plane, Scene, Settings};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The `format` field of the file.
pub const FORMAT: &str = "beamseg-scene";

/// The `version` field of the file.
pub const VERSION: u32 = 1;

/// The shading model in one paragraph (the file's `model` field; see the module docs).
pub const MODEL: &str = "Whitted, one-sided faces: at each hit ambient*color + sum over lights with \
cos = n.(L-p)/|L-p| > 0 and not shadowed of color*intensity*kd*cos/|L-p|^2; shadow rays only for \
lights with shadows=true (and effects.shadows), blocked by any other face from either side at \
shadow_eps < t < 1-shadow_eps along p + t(L-p); mirrors (ks > 0) below max_level add the reflected \
radiance times ks*tint (Schlick ks + (1-ks)(1-cos)^5 where fresnel); misses add background; primary \
rays through pixel centres, dir = right*x*half_w + up*y*half_h + forward for NDC (x, y) in [-1, 1], \
y up; linear RGB, written as 8-bit sRGB. Glass (materials with ior; only when effects.refraction): \
faces two-sided, no local term; at a hit with cos_i = |n.d|, entering when n.d < 0 (eta = 1/ior) \
else leaving (eta = ior), the unpolarised Fresnel R = (rs^2 + rp^2)/2 with rs = (eta cos_i - \
cos_t)/(eta cos_i + cos_t), rp = (cos_i - eta cos_t)/(cos_i + eta cos_t), cos_t = sqrt(1 - eta^2 \
(1 - cos_i^2)) (R = 1 past the critical angle); below max_level the reflected ray (weight R) and \
the refracted ray (weight (1-R)*transmittance) each go on one level down; a branch whose weight \
(max component) falls below 1/512 is dropped; glass blocks shadow rays like any face";

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    format: String,
    version: u32,
    model: String,
    camera: JsonCamera,
    render: JsonRender,
    lights: Vec<JsonLight>,
    materials: Vec<JsonMaterial>,
    objects: Vec<JsonObject>,
    faces: Vec<JsonFace>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonCamera {
    eye: [f64; 3],
    look_at: [f64; 3],
    up: [f64; 3],
    fov_y_deg: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonRender {
    /// The scene file's own `max_level`.
    scene_max_level: u32,
    /// The level simulated (the deepest the mirrors can reach, at most the one asked for).
    max_level: u32,
    ambient: [f64; 3],
    background: [f64; 3],
    shadow_eps: f64,
    effects: JsonEffects,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonEffects {
    lambert: bool,
    shadows: bool,
    reflection: bool,
    fresnel: bool,
    /// Absent in files of scenes without glass, which read as before.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    refraction: bool,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonLight {
    position: [f64; 3],
    intensity: [f64; 3],
    shadows: bool,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonMaterial {
    name: String,
    color: [f64; 3],
    kd: f64,
    ks: f64,
    tint: [f64; 3],
    fresnel: bool,
    /// Glass only (then color, kd and ks are 0): the index of refraction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ior: Option<f64>,
    /// Glass only: the transmittance per crossing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    transmittance: Option<[f64; 3]>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonObject {
    name: String,
    kind: String,
    first_face: usize,
    face_count: usize,
    convex_solid: bool,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonFace {
    id: u32,
    vertices: Vec<[f64; 3]>,
    normal: [f64; 3],
    d: f64,
    material: usize,
    object: usize,
}

fn v3(v: DVec3) -> [f64; 3] {
    v.to_array()
}

/// `scene` as JSON, with the effects (and level) it is rendered with.
pub fn to_json(scene: &Scene, effects: &Effects) -> String {
    let file = File {
        format: FORMAT.into(),
        version: VERSION,
        model: MODEL.into(),
        camera: JsonCamera {
            eye: v3(scene.camera.eye),
            look_at: v3(scene.camera.look_at),
            up: v3(scene.camera.up),
            fov_y_deg: scene.camera.fov_y_deg,
        },
        render: JsonRender {
            scene_max_level: scene.settings.max_level,
            max_level: effects.level,
            ambient: v3(scene.settings.ambient),
            background: v3(scene.settings.background),
            shadow_eps: crate::trace::SHADOW_EPS,
            effects: JsonEffects {
                lambert: effects.lambert,
                shadows: effects.shadows,
                reflection: effects.reflection,
                fresnel: effects.fresnel,
                refraction: effects.refraction,
            },
        },
        lights: scene
            .lights
            .iter()
            .map(|l| JsonLight { position: v3(l.position), intensity: v3(l.intensity), shadows: l.shadows })
            .collect(),
        materials: scene
            .materials
            .iter()
            .map(|m| JsonMaterial {
                name: m.name.clone(),
                color: v3(m.color),
                kd: m.kd,
                ks: m.ks,
                tint: v3(m.tint),
                fresnel: m.fresnel,
                ior: m.glass.map(|g| g.ior),
                transmittance: m.glass.map(|g| v3(g.tint)),
            })
            .collect(),
        objects: scene
            .objects
            .iter()
            .map(|o| JsonObject {
                name: o.name.clone(),
                kind: o.kind.clone(),
                first_face: o.first_face,
                face_count: o.face_count,
                convex_solid: o.convex_solid,
            })
            .collect(),
        faces: scene
            .faces
            .iter()
            .enumerate()
            .map(|(i, f)| JsonFace {
                id: i as u32,
                vertices: f.vertices.iter().map(|&v| v3(v)).collect(),
                normal: v3(f.plane.normal),
                d: f.plane.d,
                material: f.material,
                object: f.object,
            })
            .collect(),
    };
    serde_json::to_string(&file).expect("a scene serialises to JSON")
}

/// Reads a file written by [`to_json`] back: the scene (its `max_level` the scene file's own) and
/// the level it was exported for. Errors name the element that is wrong.
pub fn from_json(text: &str) -> Result<(Scene, u32), String> {
    let file: File = serde_json::from_str(text).map_err(|e| format!("not a beamseg scene JSON: {e}"))?;
    if file.format != FORMAT || file.version != VERSION {
        return Err(format!(
            "format {:?} version {}: only {FORMAT:?} version {VERSION} is read",
            file.format, file.version
        ));
    }
    let d3 = |a: [f64; 3]| DVec3::from_array(a);
    let materials: Vec<Material> = file
        .materials
        .into_iter()
        .map(|m| Material {
            name: m.name,
            color: d3(m.color),
            kd: m.kd,
            ks: m.ks,
            tint: d3(m.tint),
            fresnel: m.fresnel,
            glass: m.ior.map(|ior| super::Glass { ior, tint: d3(m.transmittance.unwrap_or([1.0; 3])) }),
        })
        .collect();
    for (i, m) in materials.iter().enumerate() {
        if let Some(g) = m.glass {
            if !super::ior_in_range(g.ior) {
                return Err(format!("materials[{i}]: ior {} must be in (1, {}]", g.ior, super::MAX_IOR));
            }
        }
    }
    let objects: Vec<ObjectInfo> = file
        .objects
        .into_iter()
        .map(|o| ObjectInfo {
            name: o.name,
            kind: o.kind,
            first_face: o.first_face,
            face_count: o.face_count,
            convex_solid: o.convex_solid,
        })
        .collect();
    let mut faces = Vec::with_capacity(file.faces.len());
    for (i, f) in file.faces.into_iter().enumerate() {
        if f.id as usize != i {
            return Err(format!("faces[{i}]: id {} out of order", f.id));
        }
        if f.vertices.len() < 3 {
            return Err(format!("faces[{i}]: {} vertices, at least 3 needed", f.vertices.len()));
        }
        if f.material >= materials.len() || f.object >= objects.len().max(1) {
            return Err(format!("faces[{i}]: material {} or object {} does not exist", f.material, f.object));
        }
        faces.push(Face {
            vertices: f.vertices.into_iter().map(d3).collect(),
            plane: Plane { normal: d3(f.normal), d: f.d },
            material: f.material,
            object: f.object,
        });
    }
    let scene = Scene {
        camera: Camera {
            eye: d3(file.camera.eye),
            look_at: d3(file.camera.look_at),
            up: d3(file.camera.up),
            fov_y_deg: file.camera.fov_y_deg,
        },
        settings: Settings {
            max_level: file.render.scene_max_level,
            ambient: d3(file.render.ambient),
            background: d3(file.render.background),
        },
        lights: file
            .lights
            .into_iter()
            .map(|l| Light { position: d3(l.position), intensity: d3(l.intensity), shadows: l.shadows })
            .collect(),
        materials,
        faces,
        objects,
        warnings: Vec::new(),
        sources: Vec::new(),
    };
    Ok((scene, file.render.max_level))
}

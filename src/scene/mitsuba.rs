//! The scene as a Mitsuba 3 scene (`beamseg export --format mitsuba`): an XML file that `mitsuba`
//! loads and renders unchanged, with the faces as OBJ meshes next to it, one per material.
//!
//! What carries over and how:
//! - camera: a `perspective` sensor with the same eye, target, up and vertical field of view;
//! - diffuse materials: `diffuse` with reflectance `kd * color`;
//! - mirrors: a perfect `conductor` (`material = none`) with specular reflectance `ks * tint`;
//! - glass: a `dielectric` with `int_ior` = its ior against `ext_ior` 1 and
//!   `specular_transmittance` = its tint (per crossing in both renderers);
//! - point lights: `point` emitters with intensity `π * intensity`, since beamseg's Lambert term
//!   is `color * kd * intensity * cos / d²` with no 1/π, and Mitsuba's diffuse BSDF divides by π;
//! - background: a `constant` emitter of that radiance.
//!
//! The mesh files of `X.xml` are `X-K.obj` beside it, K the material's index. Each begins with
//! [`mesh_stamp`]`("X.xml")`, a line that names the XML, and the command replaces an existing
//! `X-K.obj` only if it begins with that line, i.e. if an earlier export to `X.xml` wrote it; any
//! other file of that name is refused with an error naming it, since the user never named it.
//!
//! What does not: Mitsuba path-traces (`path`, `max_depth` = level + 1), so it adds diffuse
//! interreflection that beamseg's Whitted model leaves out; beamseg's ambient term has no
//! counterpart; a mirror's diffuse part (`kd * color` beside `ks`) is dropped, since Mitsuba blends
//! BSDFs but does not add them; faces are one-sided in beamseg but only their BSDFs are in Mitsuba
//! (a ray from behind is blocked by a black face instead of passing through); shadows are cast by
//! every light. For the same picture as beamseg's reference, use the peer of `bench --peer
//! mitsuba` (Mitsuba's ray API in beamseg's model).

use super::{Effects, Scene};
use glam::DVec3;
use std::fmt::Write as _;

/// One mesh file of the export: its name (relative to the XML) and OBJ text.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshFile {
    /// File name, relative to the XML's directory.
    pub name: String,
    /// The OBJ text (fan-triangulated faces of one material).
    pub text: String,
}

/// `s` for an XML attribute value.
fn attr(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn v(p: DVec3) -> String {
    format!("{:?}, {:?}, {:?}", p.x, p.y, p.z)
}

fn rgb(c: DVec3) -> String {
    format!("{:?} {:?} {:?}", c.x, c.y, c.z)
}

/// The first line of every mesh file of the export named `xml_name` (its file name, e.g.
/// `y.xml`): what shows that an existing `y-K.obj` is one an export to `y.xml` wrote, and so may be
/// replaced by the next. Control characters of the name are written as `?`.
pub fn mesh_stamp(xml_name: &str) -> String {
    let name: String = xml_name.chars().map(|c| if c.is_control() { '?' } else { c }).collect();
    format!("# beamseg export --format mitsuba: a mesh of {name}\n")
}

/// The stem of the mesh files of the export named `xml_name`: its file stem (`y` for `y.xml`).
fn stem_of(xml_name: &str) -> String {
    std::path::Path::new(xml_name)
        .file_stem()
        .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned())
}

/// The XML of `scene` for a `width` x `height` image at `effects.level`, to be written as the file
/// `xml_name` (`y.xml`), and its mesh files, named `{stem}-{k}.obj` (`y-0.obj`; one per material
/// that has faces), each beginning with [`mesh_stamp`]`(xml_name)`.
pub fn to_mitsuba(
    scene: &Scene,
    effects: &Effects,
    width: u32,
    height: u32,
    xml_name: &str,
) -> (String, Vec<MeshFile>) {
    let stem = stem_of(xml_name);
    let c = &scene.camera;
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n");
    let _ = writeln!(
        x,
        "<!-- beamseg export --format mitsuba: see beamseg's scene::mitsuba for what differs -->"
    );
    x.push_str("<scene version=\"3.0.0\">\n");
    let _ = writeln!(
        x,
        "    <integrator type=\"path\">\n        <integer name=\"max_depth\" value=\"{}\"/>\n    </integrator>",
        effects.level + 1
    );
    let _ = writeln!(
        x,
        "    <sensor type=\"perspective\">\n        <float name=\"fov\" value=\"{:?}\"/>\n        <string name=\"fov_axis\" value=\"y\"/>\n        <transform name=\"to_world\">\n            <lookat origin=\"{}\" target=\"{}\" up=\"{}\"/>\n        </transform>\n        <sampler type=\"independent\">\n            <integer name=\"sample_count\" value=\"64\"/>\n        </sampler>\n        <film type=\"hdrfilm\">\n            <integer name=\"width\" value=\"{width}\"/>\n            <integer name=\"height\" value=\"{height}\"/>\n            <rfilter type=\"box\"/>\n        </film>\n    </sensor>",
        c.fov_y_deg,
        v(c.eye),
        v(c.look_at),
        v(c.up)
    );
    for l in &scene.lights {
        let _ = writeln!(
            x,
            "    <emitter type=\"point\">\n        <point name=\"position\" value=\"{}\"/>\n        <rgb name=\"intensity\" value=\"{}\"/>\n    </emitter>",
            v(l.position),
            rgb(l.intensity * std::f64::consts::PI)
        );
    }
    let _ = writeln!(
        x,
        "    <emitter type=\"constant\">\n        <rgb name=\"radiance\" value=\"{}\"/>\n    </emitter>",
        rgb(scene.settings.background)
    );
    let mut meshes = Vec::new();
    for (k, m) in scene.materials.iter().enumerate() {
        let faces: Vec<&super::Face> = scene.faces.iter().filter(|f| f.material == k).collect();
        if faces.is_empty() {
            continue;
        }
        let mut obj = mesh_stamp(xml_name);
        let _ = writeln!(obj, "# material `{}`", m.name.replace(['\n', '\r'], " "));
        let mut base = 1;
        for f in &faces {
            for p in &f.vertices {
                let _ = writeln!(obj, "v {:?} {:?} {:?}", p.x, p.y, p.z);
            }
            for i in 1..f.vertices.len() - 1 {
                let _ = writeln!(obj, "f {} {} {}", base, base + i, base + i + 1);
            }
            base += f.vertices.len();
        }
        let name = format!("{stem}-{k}.obj");
        let bsdf = if let (Some(g), true) = (m.glass, effects.refraction) {
            format!(
                "<bsdf type=\"dielectric\">\n            <float name=\"int_ior\" value=\"{:?}\"/>\n            <float name=\"ext_ior\" value=\"1.0\"/>\n            <rgb name=\"specular_transmittance\" value=\"{}\"/>\n        </bsdf>",
                g.ior,
                rgb(g.tint)
            )
        } else if m.is_mirror() && effects.reflection {
            format!(
                "<bsdf type=\"conductor\">\n            <string name=\"material\" value=\"none\"/>\n            <rgb name=\"specular_reflectance\" value=\"{}\"/>\n        </bsdf>",
                rgb(m.tint * m.ks)
            )
        } else {
            format!(
                "<bsdf type=\"diffuse\">\n            <rgb name=\"reflectance\" value=\"{}\"/>\n        </bsdf>",
                rgb(m.color * m.kd)
            )
        };
        let _ = writeln!(
            x,
            "    <!-- material `{}`: {} faces -->\n    <shape type=\"obj\">\n        <string name=\"filename\" value=\"{}\"/>\n        <boolean name=\"face_normals\" value=\"true\"/>\n        {bsdf}\n    </shape>",
            m.name.replace("--", "- -"),
            faces.len(),
            attr(&name)
        );
        meshes.push(MeshFile { name, text: obj });
    }
    x.push_str("</scene>\n");
    (x, meshes)
}

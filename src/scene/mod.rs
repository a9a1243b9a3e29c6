//! The scene: camera, render settings, lights, materials and the flat list of convex faces that
//! every other stage (BSP, BVH, tracers, segmentation) works on.
//!
//! All CPU geometry is `f64`; the GPU receives `f32` copies. Faces are planar convex polygons,
//! counter-clockwise seen from their front (the side their normal points to). Faces are one-sided:
//! a ray or beam arriving from behind a face does not see it (back faces are culled), which is what
//! the segmentation's back-face test needs. Shadow rays are blocked by faces from either side.

mod effects;
mod error;
pub mod json;
mod load;
pub(crate) use load::read_input;
pub mod mitsuba;

pub use crate::geometry::{line::pixel_ndc, Aabb, Plane};
pub use effects::Effects;
pub use error::{SceneError, SceneErrorKind};
pub use load::{
    load_scene, parse_scene, Animation, MAX_COORD, MAX_FACE_VERTICES, MAX_FOV, MAX_FRAMES, MAX_MATERIALS,
    MAX_MESH_BYTES, MAX_OBJECTS, MAX_SCENE_BYTES, MIN_REL_FACE,
};

use glam::{DVec2, DVec3};

/// Most faces (after splitting into convex pieces) a scene may have. Beyond this the GPU tables
/// outgrow the 128 MiB per-buffer limit of lavapipe (and of many GPUs) and the world BSP takes
/// minutes, so the loader refuses such scenes up front, before building them.
pub const MAX_FACES: usize = 2_000_000;

/// Largest index of refraction a glass material may have (diamond is 2.42; past 10 no real
/// dielectric exists, and such a value is a typo).
pub const MAX_IOR: f64 = 10.0;

/// Index of refraction of a glass material that names none (window glass).
pub const DEFAULT_IOR: f64 = 1.5;

/// Whether `ior` is an index of refraction a glass material may have: in (1, [`MAX_IOR`]]
/// (false for NaN).
pub fn ior_in_range(ior: f64) -> bool {
    ior > 1.0 && ior <= MAX_IOR
}

/// Index of a face in [`Scene::faces`]; the id the path hashes are built from.
pub type FaceId = u32;

/// Pinhole camera: looks from `eye` towards `look_at`; `fov_y_deg` is the full vertical angle.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Eye position in world space.
    pub eye: DVec3,
    /// A point the camera looks at.
    pub look_at: DVec3,
    /// Approximate up direction (made orthogonal to the view direction).
    pub up: DVec3,
    /// Vertical field of view in degrees, in (0, 180).
    pub fov_y_deg: f64,
}

/// Orthonormal camera frame plus the screen scale, for a given aspect ratio (width / height).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Eye position.
    pub eye: DVec3,
    /// Unit right vector (camera +x).
    pub right: DVec3,
    /// Unit up vector (camera +y).
    pub up: DVec3,
    /// Unit view direction (camera -z).
    pub forward: DVec3,
    /// Half-extent of the screen plane z = -1 along x: `tan(fov/2) * aspect`.
    pub half_w: f64,
    /// Half-extent of the screen plane z = -1 along y: `tan(fov/2)`.
    pub half_h: f64,
}

/// Largest camera orbit, in degrees, that `animate --orbit` takes (far past any use; the bound
/// keeps every frame's share of it finite).
pub const MAX_ORBIT_DEGREES: f64 = 1e6;

impl Camera {
    /// The camera turned by `degrees` about its look-at point, around its up axis.
    pub fn orbited(&self, degrees: f64) -> Camera {
        let axis = self.up.normalize_or_zero();
        let turn = glam::DQuat::from_axis_angle(axis, degrees.to_radians());
        Camera { eye: self.look_at + turn * (self.eye - self.look_at), ..*self }
    }

    /// The camera frame for an image of the given aspect ratio (width / height).
    pub fn view(&self, aspect: f64) -> View {
        let forward = (self.look_at - self.eye).normalize();
        let right = forward.cross(self.up).normalize();
        let up = right.cross(forward);
        let half_h = (self.fov_y_deg.to_radians() * 0.5).tan();
        View { eye: self.eye, right, up, forward, half_w: half_h * aspect, half_h }
    }
}

impl View {
    /// Camera-space coordinates of a world point (x right, y up, looking down -z).
    pub fn to_camera(&self, p: DVec3) -> DVec3 {
        let q = p - self.eye;
        DVec3::new(q.dot(self.right), q.dot(self.up), -q.dot(self.forward))
    }

    /// Normalised screen coordinates of a camera-space point in front of the eye (z < 0).
    pub fn camera_to_ndc(&self, c: DVec3) -> DVec2 {
        DVec2::new(c.x / (-c.z * self.half_w), c.y / (-c.z * self.half_h))
    }

    /// Unnormalised direction of the primary ray through NDC point `ndc`.
    pub fn ray_dir(&self, ndc: DVec2) -> DVec3 {
        self.right * (ndc.x * self.half_w) + self.up * (ndc.y * self.half_h) + self.forward
    }
}

/// Global render settings from the scene's `[render]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Deepest ray-tree level to simulate (1 = primary rays only).
    pub max_level: u32,
    /// Ambient light intensity (linear RGB), multiplied by each face's base colour.
    pub ambient: DVec3,
    /// Colour of rays that hit nothing (linear RGB).
    pub background: DVec3,
}

/// A point light.
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    /// World position.
    pub position: DVec3,
    /// Linear RGB intensity; irradiance falls off with the inverse square of the distance.
    pub intensity: DVec3,
    /// Whether this light casts shadows (only then are shadow rays traced for it).
    pub shadows: bool,
}

/// A surface material: a diffuse part and an optional mirror part.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name from the scene file.
    pub name: String,
    /// Base colour (linear RGB), used by the ambient and Lambert terms.
    pub color: DVec3,
    /// Lambert coefficient in [0, 1].
    pub kd: f64,
    /// Mirror reflection coefficient in [0, 1] (at normal incidence when `fresnel` is set).
    pub ks: f64,
    /// Colour filter applied to reflected light.
    pub tint: DVec3,
    /// Use Schlick's Fresnel approximation with F0 = `ks` for the reflection coefficient.
    pub fresnel: bool,
    /// A dielectric (`type = "glass"`): no diffuse or mirror part, both sides of its faces seen.
    pub glass: Option<Glass>,
}

/// A dielectric: rays split at its faces into a reflected and a refracted ray, by the exact
/// unpolarised Fresnel equations (total internal reflection past the critical angle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Glass {
    /// Index of refraction against the air (vacuum) around it, in (1, 10].
    pub ior: f64,
    /// Transmittance per crossing (linear RGB in [0, 1]): every refraction, entering or leaving,
    /// multiplies the refracted ray's weight by it, so a ray through a solid is filtered twice.
    pub tint: DVec3,
}

impl Material {
    /// A material reflects (and so spawns reflection levels) when its `ks` is positive.
    pub fn is_mirror(&self) -> bool {
        self.ks > 0.0
    }

    /// Whether the material is glass (rays split at its faces, seen from both sides).
    pub fn is_glass(&self) -> bool {
        self.glass.is_some()
    }

    /// A plain diffuse material of base colour `color` (`kd` 1, no mirror part, no glass).
    pub fn diffuse(name: String, color: DVec3) -> Material {
        Material { name, color, kd: 1.0, ks: 0.0, tint: DVec3::ONE, fresnel: false, glass: None }
    }

    /// A glass material: no diffuse or mirror part, only the dielectric `glass`.
    pub fn glass(name: String, glass: Glass) -> Material {
        Material {
            name,
            color: DVec3::ZERO,
            kd: 0.0,
            ks: 0.0,
            tint: DVec3::ONE,
            fresnel: false,
            glass: Some(glass),
        }
    }
}

/// A planar convex polygon with at least three vertices, counter-clockwise seen from the front.
#[derive(Clone, Debug, PartialEq)]
pub struct Face {
    /// Vertices in counter-clockwise order seen from the front.
    pub vertices: Vec<DVec3>,
    /// The supporting plane; its normal points to the front.
    pub plane: Plane,
    /// Index into [`Scene::materials`].
    pub material: usize,
    /// Index into [`Scene::objects`].
    pub object: usize,
}

impl Face {
    /// Axis-aligned bounding box.
    pub fn bounds(&self) -> Aabb {
        Aabb::of_points(&self.vertices)
    }

    /// Area of the polygon.
    pub fn area(&self) -> f64 {
        let v0 = self.vertices[0];
        let mut s = DVec3::ZERO;
        for w in self.vertices[1..].windows(2) {
            s += (w[0] - v0).cross(w[1] - v0);
        }
        0.5 * s.length()
    }

    /// Mean of the vertices (inside the face, since it is convex).
    pub fn centroid(&self) -> DVec3 {
        self.vertices.iter().copied().sum::<DVec3>() / self.vertices.len() as f64
    }
}

/// Axis-aligned bounding box of `faces` ([`Aabb::EMPTY`] when there are none).
pub fn faces_bounds(faces: &[Face]) -> Aabb {
    faces.iter().fold(Aabb::EMPTY, |b, f| b.union(f.bounds()))
}

/// One object of the scene file, for messages and statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectInfo {
    /// Name given in the file, or `kind#index`.
    pub name: String,
    /// Object kind: box, quad, plate, prism, polyhedron, mesh or gltf.
    pub kind: String,
    /// Faces of this object are `faces[first_face .. first_face + face_count]`.
    pub first_face: usize,
    /// Number of (convex, split) faces this object produced.
    pub face_count: usize,
    /// Closed, outward and convex: a segment between two points outside it that crosses it
    /// leaves it through a face whose front faces the segment's far end.
    pub convex_solid: bool,
}

/// A loaded, validated scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// Render settings.
    pub settings: Settings,
    /// Point lights.
    pub lights: Vec<Light>,
    /// Materials, referenced by index from faces.
    pub materials: Vec<Material>,
    /// All faces, convex and planar.
    pub faces: Vec<Face>,
    /// Objects in file order.
    pub objects: Vec<ObjectInfo>,
    /// Non-fatal findings of the loader (e.g. dropped zero-area faces).
    pub warnings: Vec<String>,
    /// The files the scene was read from (the scene file, then its meshes); empty for scenes
    /// built in code.
    pub sources: Vec<std::path::PathBuf>,
}

impl Scene {
    /// Material of face `f`.
    pub fn material_of(&self, f: FaceId) -> &Material {
        &self.materials[self.faces[f as usize].material]
    }

    /// Axis-aligned bounding box of all faces.
    pub fn bounds(&self) -> Aabb {
        faces_bounds(&self.faces)
    }

    /// Length of the bounding-box diagonal, including the eye: the scene's size for relative tolerances.
    pub fn extent(&self) -> f64 {
        let b = self.bounds().grow(self.camera.eye);
        (b.hi - b.lo).length().max(f64::MIN_POSITIVE)
    }

    /// Number of faces whose material is glass.
    pub fn glass_count(&self) -> usize {
        self.faces.iter().filter(|f| self.materials[f.material].is_glass()).count()
    }

    /// Number of faces whose material is a mirror.
    pub fn mirror_count(&self) -> usize {
        self.faces.iter().filter(|f| self.materials[f.material].is_mirror()).count()
    }
}

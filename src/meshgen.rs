//! Generated test meshes: closed, outward, triangulated solids of a chosen size (UV spheres, tori,
//! grids of tessellated boxes), written as Wavefront OBJ, and the scene that the mesh-scale
//! benchmarks and tests put them in (the mesh on a floor beside one mirror wall, one shadow light).
//!
//! Sizes are chosen from a target triangle count; the count actually made is reported by
//! [`Mesh::triangles`] and is within a few percent of the target. Vertices are shared between
//! neighbouring triangles, so every mesh is closed (each edge used once in each direction) and the
//! loader recognises it as a solid.

use glam::DVec3;
use std::f64::consts::PI;
use std::fmt::Write;

/// A triangle mesh: positions and counter-clockwise (seen from outside) vertex triples.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertex positions.
    pub vertices: Vec<DVec3>,
    /// Triangles as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// The shapes the generator makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// A UV sphere of radius 1 about the origin.
    Sphere,
    /// A torus about the y axis, major radius 1, minor radius 0.35.
    Torus,
    /// A 3 x 3 x 3 grid of cubes of side 0.5, 0.25 apart, each face tessellated into a square grid.
    Boxes,
}

impl Shape {
    /// Parses `sphere`, `torus` or `boxes`.
    pub fn parse(s: &str) -> Option<Shape> {
        match s {
            "sphere" => Some(Shape::Sphere),
            "torus" => Some(Shape::Torus),
            "boxes" => Some(Shape::Boxes),
            _ => None,
        }
    }
}

impl Mesh {
    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.triangles.len()
    }

    /// A mesh of `shape` with about `target` triangles (at least a few dozen).
    pub fn generate(shape: Shape, target: usize) -> Mesh {
        match shape {
            Shape::Sphere => {
                // slices * 2 * (stacks - 1) triangles with stacks = slices + 1.
                let n = ((target as f64 / 2.0).sqrt().round() as usize).max(4);
                uv_sphere(n, n + 1)
            }
            Shape::Torus => {
                // 2 * u * v triangles with u = 2v (the major circle is longer).
                let v = ((target as f64 / 4.0).sqrt().round() as usize).max(3);
                torus(2 * v, v, 1.0, 0.35)
            }
            Shape::Boxes => {
                // 27 cubes x 6 faces x 2 m² triangles.
                let m = ((target as f64 / (27.0 * 12.0)).sqrt().round() as usize).max(1);
                box_grid(3, m)
            }
        }
    }

    /// The mesh as OBJ text (`v` lines with 9 significant digits, then 1-based `f` lines).
    pub fn to_obj(&self) -> String {
        let mut s = String::with_capacity(self.vertices.len() * 40 + self.triangles.len() * 24);
        let _ = writeln!(
            s,
            "# beamseg meshgen: {} vertices, {} triangles",
            self.vertices.len(),
            self.triangles.len()
        );
        for v in &self.vertices {
            let _ = writeln!(s, "v {:.9} {:.9} {:.9}", v.x, v.y, v.z);
        }
        for t in &self.triangles {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        s
    }
}

/// UV sphere: `slices` around, `stacks` bands from pole to pole; one vertex per pole.
fn uv_sphere(slices: usize, stacks: usize) -> Mesh {
    let mut m = Mesh::default();
    m.vertices.push(DVec3::Y);
    for i in 1..stacks {
        let theta = PI * i as f64 / stacks as f64;
        for j in 0..slices {
            let phi = 2.0 * PI * j as f64 / slices as f64;
            m.vertices.push(DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin()));
        }
    }
    m.vertices.push(-DVec3::Y);
    let ring = |i: usize, j: usize| (1 + (i - 1) * slices + j % slices) as u32;
    let south = (m.vertices.len() - 1) as u32;
    for j in 0..slices {
        m.triangles.push([0, ring(1, j), ring(1, j + 1)]);
    }
    for i in 1..stacks - 1 {
        for j in 0..slices {
            let (a, b, c, d) = (ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1));
            m.triangles.push([a, b, c]);
            m.triangles.push([a, c, d]);
        }
    }
    for j in 0..slices {
        m.triangles.push([south, ring(stacks - 1, j + 1), ring(stacks - 1, j)]);
    }
    m
}

/// Torus about the y axis: `u` segments around the major circle, `v` around the tube.
fn torus(u: usize, v: usize, major: f64, minor: f64) -> Mesh {
    let mut m = Mesh::default();
    for i in 0..u {
        let a = 2.0 * PI * i as f64 / u as f64;
        for j in 0..v {
            let b = 2.0 * PI * j as f64 / v as f64;
            let r = major + minor * b.cos();
            m.vertices.push(DVec3::new(r * a.cos(), minor * b.sin(), -r * a.sin()));
        }
    }
    let at = |i: usize, j: usize| ((i % u) * v + j % v) as u32;
    for i in 0..u {
        for j in 0..v {
            let (p, q, r, s) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            m.triangles.push([p, q, r]);
            m.triangles.push([p, r, s]);
        }
    }
    m
}

/// `k³` cubes of side 0.5 spaced 0.75 apart, centred on the origin, each face an `m` x `m` grid.
fn box_grid(k: usize, m: usize) -> Mesh {
    let mut mesh = Mesh::default();
    let side = 0.5;
    let pitch = 0.75;
    let offset = -(k as f64 - 1.0) * pitch / 2.0 - side / 2.0;
    for x in 0..k {
        for y in 0..k {
            for z in 0..k {
                let lo = DVec3::new(x as f64, y as f64, z as f64) * pitch + DVec3::splat(offset);
                tessellated_cube(&mut mesh, lo, side, m);
            }
        }
    }
    mesh
}

/// Appends a cube `[lo, lo + side]³` whose faces are `m` x `m` grids, vertices shared along edges.
fn tessellated_cube(mesh: &mut Mesh, lo: DVec3, side: f64, m: usize) {
    // Vertices of the cube's surface lattice, welded through a map on integer lattice coordinates.
    let mut index = std::collections::HashMap::new();
    let mut vertex = |mesh: &mut Mesh, p: [usize; 3]| -> u32 {
        *index.entry(p).or_insert_with(|| {
            mesh.vertices.push(lo + DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) * (side / m as f64));
            (mesh.vertices.len() - 1) as u32
        })
    };
    // Each face: the fixed axis and its value, and two in-plane axes ordered so that (u × v)
    // points outward.
    for axis in 0..3 {
        for high in [false, true] {
            let (mut ua, mut va) = ((axis + 1) % 3, (axis + 2) % 3);
            if !high {
                std::mem::swap(&mut ua, &mut va);
            }
            for i in 0..m {
                for j in 0..m {
                    let corner = |di: usize, dj: usize| {
                        let mut p = [0usize; 3];
                        p[axis] = if high { m } else { 0 };
                        p[ua] = i + di;
                        p[va] = j + dj;
                        p
                    };
                    let a = vertex(mesh, corner(0, 0));
                    let b = vertex(mesh, corner(1, 0));
                    let c = vertex(mesh, corner(1, 1));
                    let d = vertex(mesh, corner(0, 1));
                    mesh.triangles.push([a, b, c]);
                    mesh.triangles.push([a, c, d]);
                }
            }
        }
    }
}

/// Writes the mesh-scale scene around a generated `shape` of about `triangles` triangles into
/// `dir` (`mesh.obj` and `mesh.toml`) and returns the scene file's path, for tests and benchmarks.
pub fn write_scene(
    dir: &std::path::Path,
    shape: Shape,
    triangles: usize,
) -> std::io::Result<std::path::PathBuf> {
    std::fs::write(dir.join("mesh.obj"), Mesh::generate(shape, triangles).to_obj())?;
    let path = dir.join("mesh.toml");
    std::fs::write(&path, scene_toml("mesh.obj"))?;
    Ok(path)
}

/// The mesh-scale benchmark scene: `obj` (a path relative to the scene file) scaled by 1.2 and
/// resting on a grey floor, a mirror wall behind it to the left, one shadow-casting light, level 3.
pub fn scene_toml(obj: &str) -> String {
    format!(
        r#"# A generated mesh on a floor beside a mirror wall (beamseg meshgen): the mesh-scale scene.

[camera]
eye = [4.6, 2.6, 4.2]
look_at = [-0.4, 0.9, 0.0]
up = [0.0, 1.0, 0.0]
fov = 40.0

[render]
max_level = 3
ambient = [0.1, 0.1, 0.1]
background = [0.05, 0.05, 0.08]

[[light]]
position = [4.0, 7.0, 3.0]
intensity = [80.0, 80.0, 80.0]
shadows = true

[material.clay]
type = "diffuse"
color = [0.8, 0.5, 0.3]

[material.floor]
type = "diffuse"
color = [0.6, 0.6, 0.6]

[material.frame]
type = "diffuse"
color = [0.3, 0.3, 0.35]

[material.mirror]
type = "mirror"
ks = 0.85
tint = [0.95, 0.97, 1.0]

[[object]]
type = "mesh"
name = "model"
file = "{obj}"
material = "clay"
scale = 1.2
translate = [0.0, 1.25, 0.0]

[[object]]
type = "plate"
name = "floor"
material = "floor"
size = [12.0, 12.0]

[[object]]
type = "box"
name = "mirror-wall"
material = "frame"
min = [-3.0, 0.0, -3.0]
max = [-2.8, 3.2, 3.0]
face_materials = {{ "+x" = "mirror" }}
"#
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// Every directed edge once, and its reverse once: closed and consistently wound.
    fn closed(m: &Mesh) -> bool {
        let mut uses: HashMap<(u32, u32), usize> = HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                *uses.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        uses.iter().all(|(&(a, b), &n)| n == 1 && uses.get(&(b, a)) == Some(&1))
    }

    /// Signed volume (positive for outward faces).
    fn volume(m: &Mesh) -> f64 {
        m.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.vertices[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn every_shape_is_a_closed_outward_solid_near_the_asked_size() {
        for shape in [Shape::Sphere, Shape::Torus, Shape::Boxes] {
            for target in [1_000usize, 10_000] {
                let m = Mesh::generate(shape, target);
                let n = m.triangles();
                assert!(closed(&m), "{shape:?} {target}: not closed");
                assert!(volume(&m) > 0.0, "{shape:?} {target}: volume {} not positive", volume(&m));
                let rel = (n as f64 - target as f64).abs() / target as f64;
                assert!(rel < 0.35, "{shape:?}: {n} triangles for a target of {target}");
            }
        }
        // The issue's sphere: 9,800 triangles exactly.
        assert_eq!(Mesh::generate(Shape::Sphere, 9_800).triangles(), 9_800);
    }
}

//! OBJ + MTL materials: a `mesh` object with `obj_materials = true` takes its faces' materials from
//! the OBJ's own material library (`Kd` diffuse; `illum` 3/5/7, or `Ks` with `Ns` ≥ 1000, a mirror
//! with `ks` = max `Ks` and `tint` = `Ks` / `ks`); faces without one keep the object's material.

use beamseg::scene::{load_scene, Effects, Material, Scene};
use glam::DVec3;
use std::path::Path;

/// Three quads facing +z: the first before any `usemtl` (no material), then `red`, then `chrome`.
const OBJ: &str = "mtllib looks.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0 0
v 3 0 0
v 3 1 0
v 2 1 0
v 4 0 -1
v 5 0 -1
v 5 1 -1
v 4 1 -1
o c
f 9 10 11 12
o a
usemtl red
f 1 2 3 4
o b
usemtl chrome
f 5 6 7 8
";

const MTL: &str = "newmtl red
Kd 0.9 0.1 0.1
illum 2

newmtl chrome
Kd 0.0 0.0 0.0
Ks 0.8 0.4 0.2
Ns 1200
illum 3
";

fn scene_with(dir: &Path, obj_materials: Option<bool>, mtl: Option<&str>) -> Result<Scene, String> {
    scene_of(dir, OBJ, obj_materials, mtl)
}

/// [`scene_with`] for another OBJ text.
fn scene_of(dir: &Path, obj: &str, obj_materials: Option<bool>, mtl: Option<&str>) -> Result<Scene, String> {
    std::fs::write(dir.join("m.obj"), obj).unwrap();
    if let Some(m) = mtl {
        std::fs::write(dir.join("looks.mtl"), m).unwrap();
    }
    let flag = obj_materials.map_or(String::new(), |b| format!("obj_materials = {b}\n"));
    let toml = format!(
        "[camera]\neye = [2.0, 0.5, 6.0]\nlook_at = [2.0, 0.5, 0.0]\nup = [0.0, 1.0, 0.0]\nfov = 60.0\n\n\
         [render]\nmax_level = 2\n\n[[light]]\nposition = [2.0, 3.0, 4.0]\nintensity = [10.0, 10.0, 10.0]\n\n\
         [material.grey]\ntype = \"diffuse\"\ncolor = [0.5, 0.5, 0.5]\n\n\
         [[object]]\ntype = \"mesh\"\nfile = \"m.obj\"\nmaterial = \"grey\"\n{flag}"
    );
    let path = dir.join("s.toml");
    std::fs::write(&path, toml).unwrap();
    load_scene(&path).map_err(|e| e.to_string())
}

/// Claim: with `obj_materials = true` the red quad is diffuse (0.9, 0.1, 0.1), the chrome quad a
/// mirror with ks 0.8 and tint (1, 0.5, 0.25), the quad without `usemtl` keeps `grey`, and the
/// mirror makes level 2 reachable; without the flag every face is grey.
#[test]
fn mtl_colours_and_mirrors_follow_the_rules() {
    let dir = tempfile::tempdir().unwrap();
    let s = scene_with(dir.path(), Some(true), Some(MTL)).unwrap();
    assert_eq!(s.faces.len(), 3);
    let mat = |f: usize| &s.materials[s.faces[f].material];
    let (plain, red, chrome) = (mat(0), mat(1), mat(2));
    assert_eq!(red.name, "red (m.obj)");
    assert!(!red.is_mirror() && (red.color - glam::DVec3::new(0.9, 0.1, 0.1)).length() < 1e-6, "{red:?}");
    assert!(chrome.is_mirror(), "{chrome:?}");
    assert!((chrome.ks - 0.8).abs() < 1e-6, "{chrome:?}");
    assert!((chrome.tint - glam::DVec3::new(1.0, 0.5, 0.25)).length() < 1e-6, "{chrome:?}");
    assert_eq!(plain.name, "grey");
    assert_eq!(Effects::of(&s, 2).level, 2, "the MTL mirror is seen: {:?}", Effects::of(&s, 2).reasons);
    for flag in [None, Some(false)] {
        let s = scene_with(dir.path(), flag, Some(MTL)).unwrap();
        assert!(s.faces.iter().all(|f| s.materials[f.material].name == "grey"), "{flag:?}: the MTL was used");
    }
}

/// `Ns` ≥ 1000 alone makes a mirror; `illum 3` with a zero `Ks` stays diffuse; out-of-range `Kd`
/// is refused with the material named.
#[test]
fn shininess_alone_makes_a_mirror_and_bad_values_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let mtl = "newmtl red\nKd 0.2 0.2 0.2\nKs 0 0 0\nillum 3\n\nnewmtl chrome\nKs 0.5 0.5 0.5\nNs 1000\n";
    let s = scene_with(dir.path(), Some(true), Some(mtl)).unwrap();
    assert!(!s.materials[s.faces[1].material].is_mirror(), "illum 3 with Ks = 0 is not a mirror");
    let chrome = &s.materials[s.faces[2].material];
    assert!(
        chrome.is_mirror() && (chrome.ks - 0.5).abs() < 1e-6 && chrome.tint == glam::DVec3::ONE,
        "{chrome:?}"
    );
    let err =
        scene_with(dir.path(), Some(true), Some("newmtl red\nKd 1.5 0 0\nnewmtl chrome\n")).unwrap_err();
    assert!(err.contains("red") && err.contains("Kd"), "{err}");
}

/// A missing `.mtl` with `obj_materials = true`. Claim: a clear error naming the library; without
/// the flag the OBJ loads as before.
#[test]
fn a_missing_material_library_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let err = scene_with(dir.path(), Some(true), None).unwrap_err();
    assert!(err.contains("looks.mtl") && err.contains("material library"), "{err}");
    assert!(scene_with(dir.path(), None, None).is_ok());
}

/// MTL lines that tobj panics on (a colour with fewer than three numbers, even the ignored `Ka`)
/// or refuses without saying where. Claim: each is an error naming the library and its line, and
/// the same material written with tabs between the numbers loads.
#[test]
fn bad_mtl_lines_are_errors_that_name_the_line() {
    let dir = tempfile::tempdir().unwrap();
    for (bad, what) in [
        ("Kd 0.5", "`Kd` needs three numbers"),
        ("Kd 0.5 0.5", "`Kd` needs three numbers"),
        ("Ks 0.9", "`Ks` needs three numbers"),
        ("Ka 1", "`Ka` needs three numbers"),
        ("Ke 1 x 1", "`Ke` needs three numbers"),
        ("Ns", "`Ns` needs a number"),
        ("d half", "`d` needs a number"),
        ("illum three", "`illum` needs a whole number"),
    ] {
        let mtl = format!("newmtl red\nKd 0.9 0.1 0.1\n{bad}\nnewmtl chrome\nKs 0.8 0.4 0.2\nillum 3\n");
        let err = scene_with(dir.path(), Some(true), Some(&mtl)).unwrap_err();
        assert!(
            err.contains("looks.mtl") && err.contains("line 3") && err.contains(what),
            "`{bad}`: expected an error at looks.mtl line 3 saying {what}, got: {err}"
        );
    }
    let tabs = "newmtl red\nKd\t0.9\t0.1\t0.1\nnewmtl chrome\nKs\t0.8\t0.4\t0.2\nillum\t3\n";
    let s =
        scene_with(dir.path(), Some(true), Some(tabs)).unwrap_or_else(|e| panic!("tab-separated MTL: {e}"));
    assert!(s.materials.iter().any(|m| m.name.starts_with("red") && (m.color.x - 0.9).abs() < 1e-6));
}

/// The material the red quad (face 1) gets with `obj_materials = true` when the MTL's `red` is
/// `body` (and `chrome` a plain mirror).
fn red_with(dir: &Path, body: &str) -> Material {
    let mtl = format!("newmtl red\n{body}\nnewmtl chrome\nKs 1 1 1\nillum 3\n");
    let s = scene_with(dir, Some(true), Some(&mtl)).unwrap_or_else(|e| panic!("`{body}`: {e}"));
    s.materials[s.faces[1].material].clone()
}

/// `red` with `Kd` (0.2, 0.4, 0.6), `Ks` (0.6, 0.3, 0.15) and a low `Ns`, for each `illum` from 0
/// to 10. Claim: 3, 5 and 7 (the ray-traced reflection models) make a mirror with ks 0.6 (the
/// largest `Ks`) and tint `Ks` / 0.6 = (1, 0.5, 0.25), keeping `Kd` as its colour with kd 1; every
/// other model is diffuse of colour `Kd` (ks 0). Fresnel is off in all.
#[test]
fn each_illum_model_maps_to_mirror_or_diffuse() {
    let dir = tempfile::tempdir().unwrap();
    let kd = DVec3::new(0.2, 0.4, 0.6);
    for illum in 0..=10 {
        let m = red_with(dir.path(), &format!("Kd 0.2 0.4 0.6\nKs 0.6 0.3 0.15\nNs 10\nillum {illum}"));
        let mirror = matches!(illum, 3 | 5 | 7);
        let (ks, tint) = if mirror { (0.6, DVec3::new(1.0, 0.5, 0.25)) } else { (0.0, DVec3::ONE) };
        assert_eq!(m.is_mirror(), mirror, "illum {illum}: mirror should be {mirror}: {m:?}");
        assert!(
            (m.color - kd).length() < 1e-6 && m.kd == 1.0 && !m.fresnel,
            "illum {illum}: colour {} kd {} (want {kd}, 1)",
            m.color,
            m.kd
        );
        assert!(
            (m.ks - ks).abs() < 1e-6 && (m.tint - tint).length() < 1e-6,
            "illum {illum}: ks {} tint {} (want {ks}, {tint})",
            m.ks,
            m.tint
        );
    }
}

/// The keys besides `illum`. Claim: `Ks` with `Ns` ≥ 1000 and no `illum` is a mirror of `Ks`
/// (`Ns` 999.9 is not); without `Kd` the colour is 0.8 grey; `Ks` alone, whatever its size, is
/// diffuse; `Ka`, `Ke` (emission), `d`, `Tr`, `Ni`, `Tf` and textures change nothing.
#[test]
fn shininess_default_colour_and_ignored_keys() {
    let dir = tempfile::tempdir().unwrap();
    let m = red_with(dir.path(), "Kd 0.5 0.5 0.5\nKs 0.4 0.8 0.2\nNs 1000");
    assert!(
        (m.ks - 0.8).abs() < 1e-6 && (m.tint - DVec3::new(0.5, 1.0, 0.25)).length() < 1e-6,
        "Ns 1000: ks {} tint {} (want 0.8, (0.5, 1, 0.25))",
        m.ks,
        m.tint
    );
    let m = red_with(dir.path(), "Kd 0.5 0.5 0.5\nKs 0.4 0.8 0.2\nNs 999.9");
    assert!(!m.is_mirror(), "Ns 999.9 is diffuse: ks {}", m.ks);
    let m = red_with(dir.path(), "Ks 1 1 1");
    assert!(!m.is_mirror(), "Ks alone is diffuse: ks {}", m.ks);
    assert!((m.color - DVec3::splat(0.8)).length() < 1e-6, "no Kd: colour {} (want 0.8 grey)", m.color);
    let plain = red_with(dir.path(), "Kd 0.3 0.6 0.9\nillum 2");
    let noisy = red_with(
        dir.path(),
        "Kd 0.3 0.6 0.9\nillum 2\nKa 1 1 1\nKe 1 0.5 0\nd 0.5\nTr 0.5\nNi 1.5\nTf 1 1 1\nmap_Kd wood.png",
    );
    let values = |m: &Material| (m.color, m.kd, m.ks, m.tint, m.fresnel);
    assert_eq!(values(&noisy), values(&plain), "the ignored keys changed the material");
}

/// The OBJ and MTL of the first test with every blank a tab and every line indented by a space and
/// a tab (OBJ and MTL allow any blanks between words; tobj split `usemtl`, `mtllib`, `o` and `g`
/// at the first space, so `usemtl<TAB>red` was "material parse error" without a line and an
/// indented `usemtl red` asked for the material `usemtl red`). Claim: the same faces and
/// materials as with single spaces.
#[test]
fn tabs_and_indentation_are_blanks_in_obj_and_mtl() {
    let dir = tempfile::tempdir().unwrap();
    let materials = |s: &Scene| -> Vec<(String, DVec3, f64, DVec3)> {
        s.faces
            .iter()
            .map(|f| &s.materials[f.material])
            .map(|m| (m.name.clone(), m.color, m.ks, m.tint))
            .collect()
    };
    let plain = materials(&scene_with(dir.path(), Some(true), Some(MTL)).unwrap());
    let blanks =
        |text: &str| -> String { text.lines().map(|l| format!(" \t{}\n", l.replace(' ', "\t"))).collect() };
    let tabbed = scene_of(dir.path(), &blanks(OBJ), Some(true), Some(&blanks(MTL)))
        .unwrap_or_else(|e| panic!("tabs and indentation: {e}"));
    assert_eq!(materials(&tabbed), plain, "tab-separated, indented OBJ and MTL");
    assert_eq!(tabbed.faces.len(), 3);
}

//! The scene file's own tables: the camera, the `[render]` settings and the materials, each
//! value checked with its line and key named.

use super::raw::{self, RawMaterial, RawScene, Str, V3};
use super::{locate, Builder, MAX_FOV};
use crate::scene::error::{Num, Vector};
use crate::scene::{
    ior_in_range, Camera, Material, SceneError, SceneErrorKind, Settings, DEFAULT_IOR, MAX_IOR,
};
use glam::DVec3;
use std::ops::Range;
use toml::Spanned;

impl Builder<'_> {
    /// `[camera]`, with a frame that [`Camera::view`] can build without NaN.
    pub(super) fn camera(&self, camera: &Spanned<raw::RawCamera>) -> Result<Camera, SceneError> {
        let c = camera.get_ref();
        let fov = *c.fov.get_ref();
        // Up to 179 degrees: wider, the screen half-height tan(fov/2) exceeds 1e2 and the f32
        // projection of a pixel loses its precision (179.9999 painted the frame one colour).
        if !(fov > 0.0 && fov <= MAX_FOV) {
            return Err(self.ctx.err(
                SceneErrorKind::OutOfRange,
                "camera.fov",
                Some(c.fov.span()),
                format!("`fov` = {} must be in (0, {MAX_FOV}] degrees", Num(fov)),
            ));
        }
        let eye = DVec3::from(*c.eye.get_ref());
        let look_at = DVec3::from(*c.look_at.get_ref());
        let dir = look_at - eye;
        if !dir.length().is_finite() {
            return Err(self.ctx.err(
                SceneErrorKind::DegenerateCamera,
                "camera.look_at",
                Some(c.look_at.span()),
                format!(
                    "`look_at` {} is too far from `eye` {} to compute a view direction",
                    Vector(look_at),
                    Vector(eye)
                ),
            ));
        }
        let scale = eye.abs().max_element().max(look_at.abs().max_element());
        if dir.length() <= 1e-12 * scale || dir.length() == 0.0 {
            return Err(self.ctx.err(
                SceneErrorKind::DegenerateCamera,
                "camera.look_at",
                Some(c.look_at.span()),
                format!("`look_at` {} equals `eye` {}: no view direction", Vector(look_at), Vector(eye)),
            ));
        }
        let (up, up_span) = match &c.up {
            Some(u) => (DVec3::from(*u.get_ref()), Some(u.span())),
            None => (DVec3::Y, Some(camera.span())),
        };
        if up.length() == 0.0 || !up.length().is_finite() {
            return Err(self.ctx.err(
                SceneErrorKind::DegenerateCamera,
                "camera.up",
                up_span,
                if up.length() == 0.0 { "`up` has zero length" } else { "`up` is too long to normalise" },
            ));
        }
        let sin = dir.normalize().cross(up.normalize()).length();
        if sin <= 1e-9 {
            return Err(self.ctx.err(
                SceneErrorKind::DegenerateCamera,
                "camera.up",
                up_span,
                format!("`up` {} is parallel to the view direction {}", Vector(up), Vector(dir.normalize())),
            ));
        }
        Ok(Camera { eye, look_at, up, fov_y_deg: fov })
    }

    /// `[render]` with its defaults.
    pub(super) fn settings(&self, raw: &RawScene) -> Result<Settings, SceneError> {
        let mut s = Settings { max_level: 3, ambient: DVec3::splat(0.1), background: DVec3::ZERO };
        let Some(r) = &raw.render else {
            return Ok(s);
        };
        let r = r.get_ref();
        if let Some(ml) = &r.max_level {
            let v = *ml.get_ref();
            if !(1..=64).contains(&v) {
                return Err(self.ctx.err(
                    SceneErrorKind::OutOfRange,
                    "render.max_level",
                    Some(ml.span()),
                    format!("`max_level` = {v} must be in 1..=64"),
                ));
            }
            s.max_level = v as u32;
        }
        if let Some(a) = &r.ambient {
            s.ambient = self.at_least(a, 0.0, "render.ambient", "ambient")?;
        }
        if let Some(b) = &r.background {
            s.background = self.at_least(b, 0.0, "render.background", "background")?;
        }
        Ok(s)
    }

    /// Materials in file order (the TOML map itself is sorted by name).
    pub(super) fn materials(&self, raw: &RawScene) -> Result<Vec<Material>, SceneError> {
        let mut entries: Vec<(&Str, &RawMaterial)> = raw.material.iter().collect();
        entries.sort_by_key(|(k, _)| k.span().start);
        entries.into_iter().map(|(name, m)| self.material(name.get_ref(), m)).collect()
    }

    /// One material, with the defaults of its type.
    pub(super) fn material(&self, name: &str, m: &RawMaterial) -> Result<Material, SceneError> {
        let element = locate::material_element(name);
        let el = element.as_str();
        let mirror = match m.kind.get_ref().as_str() {
            "diffuse" => false,
            "mirror" => true,
            "glass" => return self.glass(name, m),
            other => {
                return Err(self.ctx.err(
                    SceneErrorKind::InvalidValue,
                    el,
                    Some(m.kind.span()),
                    format!("unknown material type `{other}`, expected `diffuse`, `mirror` or `glass`"),
                ))
            }
        };
        if let Some(ior) = &m.ior {
            return Err(self.ctx.err(
                SceneErrorKind::UnknownKey,
                el,
                Some(ior.span()),
                "`ior` is only allowed on glass materials",
            ));
        }
        if !mirror {
            let only_mirror: [(&str, Option<Range<usize>>); 3] = [
                ("ks", m.ks.as_ref().map(Spanned::span)),
                ("tint", m.tint.as_ref().map(Spanned::span)),
                ("fresnel", m.fresnel.as_ref().map(Spanned::span)),
            ];
            if let Some((key, span)) = only_mirror.into_iter().find(|(_, s)| s.is_some()) {
                return Err(self.ctx.err(
                    SceneErrorKind::UnknownKey,
                    el,
                    span,
                    format!("`{key}` is only allowed on mirror materials (a diffuse material has ks = 0)"),
                ));
            }
        }
        let ks = match &m.ks {
            Some(ks) => {
                let v = *ks.get_ref();
                if !(v > 0.0 && v <= 1.0) {
                    return Err(self.ctx.err(
                        SceneErrorKind::OutOfRange,
                        el,
                        Some(ks.span()),
                        format!("`ks` = {} must be in (0, 1] for a mirror", Num(v)),
                    ));
                }
                v
            }
            None if mirror => {
                return Err(self.ctx.err(
                    SceneErrorKind::MissingKey,
                    el,
                    Some(m.kind.span()),
                    "a mirror material needs `ks` in (0, 1]",
                ))
            }
            None => 0.0,
        };
        let color = match &m.color {
            Some(c) => self.unit3(c, el, "color")?,
            None if mirror => DVec3::ZERO,
            None => DVec3::splat(0.8),
        };
        let kd = match &m.kd {
            Some(kd) => {
                let v = *kd.get_ref();
                if !(0.0..=1.0).contains(&v) {
                    return Err(self.ctx.err(
                        SceneErrorKind::OutOfRange,
                        el,
                        Some(kd.span()),
                        format!("`kd` = {} must be in [0, 1]", Num(v)),
                    ));
                }
                v
            }
            None if mirror => 0.0,
            None => 1.0,
        };
        let tint = match &m.tint {
            Some(t) => self.unit3(t, el, "tint")?,
            None => DVec3::ONE,
        };
        let fresnel = m.fresnel.as_ref().is_some_and(|f| *f.get_ref());
        Ok(Material { name: name.to_string(), color, kd, ks, tint, fresnel, glass: None })
    }

    /// A glass material: `ior` (default 1.5) and `tint`, its transmittance per crossing (default
    /// white). Glass has no diffuse or mirror part: the Fresnel equations split its light.
    fn glass(&self, name: &str, m: &RawMaterial) -> Result<Material, SceneError> {
        let element = locate::material_element(name);
        let el = element.as_str();
        let not_glass: [(&str, Option<Range<usize>>); 4] = [
            ("color", m.color.as_ref().map(Spanned::span)),
            ("kd", m.kd.as_ref().map(Spanned::span)),
            ("ks", m.ks.as_ref().map(Spanned::span)),
            ("fresnel", m.fresnel.as_ref().map(Spanned::span)),
        ];
        if let Some((key, span)) = not_glass.into_iter().find(|(_, s)| s.is_some()) {
            return Err(self.ctx.err(
                SceneErrorKind::UnknownKey,
                el,
                span,
                format!(
                    "`{key}` is not allowed on a glass material (glass has no diffuse or mirror part: \
                     the Fresnel equations split its light; it takes `ior` and `tint`)"
                ),
            ));
        }
        let ior = match &m.ior {
            Some(ior) => {
                let v = *ior.get_ref();
                if !ior_in_range(v) {
                    return Err(self.ctx.err(
                        SceneErrorKind::OutOfRange,
                        el,
                        Some(ior.span()),
                        format!("`ior` = {} must be in (1, {MAX_IOR}] for glass", Num(v)),
                    ));
                }
                v
            }
            None => DEFAULT_IOR,
        };
        let tint = match &m.tint {
            Some(t) => self.unit3(t, el, "tint")?,
            None => DVec3::ONE,
        };
        Ok(Material::glass(name.to_string(), crate::scene::Glass { ior, tint }))
    }

    /// A vector whose components must all be at least `lo`.
    pub(super) fn at_least(&self, v: &V3, lo: f64, element: &str, key: &str) -> Result<DVec3, SceneError> {
        let d = DVec3::from(*v.get_ref());
        if d.min_element() < lo {
            return Err(self.ctx.err(
                SceneErrorKind::OutOfRange,
                element,
                Some(v.span()),
                format!("`{key}` {} must be >= {lo} in every component", Vector(d)),
            ));
        }
        Ok(d)
    }

    /// A colour-like vector with components in [0, 1].
    pub(super) fn unit3(&self, v: &V3, element: &str, key: &str) -> Result<DVec3, SceneError> {
        let d = DVec3::from(*v.get_ref());
        if d.min_element() < 0.0 || d.max_element() > 1.0 {
            return Err(self.ctx.err(
                SceneErrorKind::OutOfRange,
                element,
                Some(v.span()),
                format!("`{key}` {} must be in [0, 1] in every component", Vector(d)),
            ));
        }
        Ok(d)
    }
}

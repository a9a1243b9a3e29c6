//! A glTF file's materials (metallic-roughness mapped to diffuse or mirror), its camera and its
//! punctual lights, as beamseg's.

use super::nodes::Instance;
use super::{
    file_name, GltfExtras, Reader, DIRECTIONAL_DISTANCE, GLASS_TRANSMISSION, MIRROR_METALLIC,
    MIRROR_ROUGHNESS,
};
use crate::scene::error::{Num, Vector};
use crate::scene::{Camera, Light, Material, SceneError, SceneErrorKind};
use glam::DVec3;

impl Reader<'_> {
    /// The file's materials: mirrors by the metallic/roughness rule, diffuse otherwise.
    pub(super) fn materials(
        &self,
        doc: &gltf::Document,
        warnings: &mut Vec<String>,
    ) -> Result<Vec<Material>, SceneError> {
        let file = file_name(self.path);
        doc.materials()
            .map(|m| {
                let k = m.index().expect("document materials have an index");
                let el = format!("materials[{k}]");
                let name = match m.name() {
                    Some(n) => format!("{n} ({file})"),
                    None => format!("{el} ({file})"),
                };
                let pbr = m.pbr_metallic_roughness();
                let textured = pbr.base_color_texture().is_some()
                    || pbr.metallic_roughness_texture().is_some()
                    || m.normal_texture().is_some()
                    || m.occlusion_texture().is_some()
                    || m.emissive_texture().is_some();
                if textured {
                    warnings.push(self.warning(
                        &format!("{el} {:?}", m.name().unwrap_or("")),
                        "textures are ignored: beamseg uses the material's constant factors only",
                    ));
                }
                let [r, g, b, _] = pbr.base_color_factor();
                let color = DVec3::new(r.into(), g.into(), b.into());
                if !(color.min_element() >= 0.0 && color.max_element() <= 1.0) {
                    return Err(self.err(
                        SceneErrorKind::OutOfRange,
                        &format!("{el}.pbrMetallicRoughness.baseColorFactor"),
                        format!("{} must be in [0, 1] in every component", Vector(color)),
                    ));
                }
                // KHR_materials_transmission with a factor of at least GLASS_TRANSMISSION is glass
                // of KHR_materials_ior's index (glTF's default 1.5), its base colour the tint.
                if let Some(t) = m.transmission().filter(|t| t.transmission_factor() >= GLASS_TRANSMISSION) {
                    let ior = f64::from(m.ior().unwrap_or(1.5));
                    if !crate::scene::ior_in_range(ior) {
                        return Err(self.err(
                            SceneErrorKind::OutOfRange,
                            &format!("{el}.extensions.KHR_materials_ior.ior"),
                            format!(
                                "{} must be in (1, {}] for glass (transmissionFactor {})",
                                Num(ior),
                                crate::scene::MAX_IOR,
                                t.transmission_factor()
                            ),
                        ));
                    }
                    return Ok(Material::glass(name, crate::scene::Glass { ior, tint: color }));
                }
                let mirror =
                    pbr.metallic_factor() >= MIRROR_METALLIC && pbr.roughness_factor() <= MIRROR_ROUGHNESS;
                let ks = m.specular().map_or(1.0, |s| f64::from(s.specular_factor()));
                if mirror && !(0.0..=1.0).contains(&ks) {
                    return Err(self.err(
                        SceneErrorKind::OutOfRange,
                        &format!("{el}.extensions.KHR_materials_specular.specularFactor"),
                        format!("{} must be in [0, 1]", Num(ks)),
                    ));
                }
                Ok(if mirror && ks > 0.0 {
                    // A metal has no diffuse part: its base colour filters what it reflects.
                    Material {
                        name,
                        color: DVec3::ZERO,
                        kd: 0.0,
                        ks,
                        tint: color,
                        fresnel: false,
                        glass: None,
                    }
                } else {
                    Material { name, color, kd: 1.0, ks: 0.0, tint: DVec3::ONE, fresnel: false, glass: None }
                })
            })
            .collect()
    }

    /// Takes the node's camera if it is the first perspective one.
    pub(super) fn camera(
        &self,
        cam: &gltf::Camera,
        inst: &Instance,
        node_el: &str,
        extras: &mut GltfExtras,
    ) -> Result<(), SceneError> {
        if extras.camera.is_some() {
            return Ok(());
        }
        let el = format!("{node_el} cameras[{}]", cam.index());
        let gltf::camera::Projection::Perspective(p) = cam.projection() else {
            extras.warnings.push(self.warning(&el, "orthographic cameras are not supported; skipped"));
            return Ok(());
        };
        let fov = f64::from(p.yfov()).to_degrees();
        if !(fov > 0.0 && fov <= crate::scene::load::MAX_FOV) {
            return Err(self.err(
                SceneErrorKind::OutOfRange,
                &format!("cameras[{}].perspective.yfov", cam.index()),
                format!(
                    "{} radians ({fov:.3} degrees) must be in (0, {}] degrees",
                    p.yfov(),
                    crate::scene::load::MAX_FOV
                ),
            ));
        }
        // glTF cameras look down their local -z with +y up.
        let eye = inst.world.transform_point3(DVec3::ZERO);
        let forward = inst.world.transform_vector3(DVec3::NEG_Z);
        let up = inst.world.transform_vector3(DVec3::Y);
        if !(forward.length() > 0.0
            && up.length() > 0.0
            && forward.normalize().cross(up.normalize()).length() > 1e-9)
        {
            return Err(self.err(
                SceneErrorKind::DegenerateCamera,
                &el,
                "the node's transform collapses the camera's view or up direction",
            ));
        }
        extras.camera =
            Some(Camera { eye, look_at: eye + forward.normalize(), up: up.normalize(), fov_y_deg: fov });
        Ok(())
    }

    /// A punctual light as a beamseg point light: intensity (candela) / π, see docs/scene-format.md.
    pub(super) fn light(
        &self,
        light: &gltf::khr_lights_punctual::Light,
        inst: &Instance,
        node_el: &str,
        warnings: &mut Vec<String>,
    ) -> Result<Light, SceneError> {
        use gltf::khr_lights_punctual::Kind;
        let el = format!("{node_el} KHR_lights_punctual.lights[{}]", light.index());
        let [r, g, b] = light.color();
        let color = DVec3::new(r.into(), g.into(), b.into());
        let intensity = f64::from(light.intensity());
        if !(color.min_element() >= 0.0 && color.is_finite() && intensity >= 0.0 && intensity.is_finite()) {
            return Err(self.err(
                SceneErrorKind::OutOfRange,
                &el,
                format!("color {} and intensity {} must be finite and >= 0", Vector(color), Num(intensity)),
            ));
        }
        match light.kind() {
            Kind::Point => {}
            Kind::Spot { .. } => warnings
                .push(self.warning(&el, "spot light: beamseg has point lights only, its cone is ignored")),
            Kind::Directional => warnings.push(self.warning(
                &el,
                &format!(
                    "directional light: stands in as a point light {DIRECTIONAL_DISTANCE} scene radii away, \
                     as bright at the scene's centre"
                ),
            )),
        }
        if light.range().is_some() {
            warnings
                .push(self.warning(&el, "`range` is ignored: beamseg's lights fall off with 1 / d² only"));
        }
        Ok(Light {
            position: inst.world.transform_point3(DVec3::ZERO),
            intensity: color * intensity / std::f64::consts::PI,
            shadows: true,
        })
    }
}

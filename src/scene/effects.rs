//! Which optical effects a scene calls for, decided at load time with a reason for each, so the
//! renderer runs only those: no reflection pass without a visible mirror, no shadow rays without
//! an occluder, no level deeper than the mirrors can reach.

use super::{Face, FaceId, Scene};
use serde::Serialize;

/// Above this many faces the quadratic occluder search is skipped and shadows are assumed needed.
const OCCLUDER_SEARCH_LIMIT: usize = 4000;

/// The effects to simulate and why.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Effects {
    /// Trace reflected rays (some mirror is visible and the level allows a reflection).
    pub reflection: bool,
    /// Trace shadow rays (some light casts shadows and some face can occlude it).
    pub shadows: bool,
    /// Use Schlick's Fresnel for some mirror.
    pub fresnel: bool,
    /// Evaluate Lambert terms (there are lights and diffuse surfaces).
    pub lambert: bool,
    /// Split rays at glass faces (a glass face faces the eye, or mirrors may show one).
    pub refraction: bool,
    /// The deepest level that can occur: min(requested, 1 + longest chain of mirrors).
    pub level: u32,
    /// The level that was asked for.
    pub requested_level: u32,
    /// One line per decision.
    pub reasons: Vec<String>,
}

impl Effects {
    /// Every effect on at the requested level (`--effects all`).
    pub fn all(requested_level: u32) -> Self {
        Self {
            reflection: requested_level > 1,
            shadows: true,
            fresnel: true,
            lambert: true,
            refraction: true,
            level: requested_level,
            requested_level,
            reasons: vec!["all effects forced on (--effects all)".into()],
        }
    }

    /// The effects `scene` needs when rendered down to `requested_level`.
    pub fn of(scene: &Scene, requested_level: u32) -> Self {
        let mut reasons = Vec::new();
        let mirrors: Vec<FaceId> =
            (0..scene.faces.len() as FaceId).filter(|&f| scene.material_of(f).is_mirror()).collect();
        let eye = scene.camera.eye;
        let seen: Vec<FaceId> =
            mirrors.iter().copied().filter(|&m| scene.faces[m as usize].plane.distance(eye) > 0.0).collect();
        let chain = match longest_chain(scene, &mirrors, &seen) {
            Chain::Unbounded => {
                reasons.push("mirrors see each other in a cycle: reflections can go on to any level".into());
                u32::MAX
            }
            Chain::Length(n) => n,
        };
        let glass: Vec<FaceId> =
            (0..scene.faces.len() as FaceId).filter(|&f| scene.material_of(f).is_glass()).collect();
        let glass_seen = glass.iter().any(|&g| scene.faces[g as usize].plane.distance(eye) > 0.0);
        // Mirrors that can be reached may show glass that the eye does not face.
        let refraction = !glass.is_empty() && (glass_seen || (!seen.is_empty() && requested_level > 1));
        let mirror_level = requested_level.min(chain.saturating_add(1)).max(1);
        let reflection = mirror_level > 1;
        // Refracted and internally reflected rays can go on level after level inside a solid.
        let level = if refraction { requested_level } else { mirror_level };
        if mirrors.is_empty() {
            reasons.push("reflection off: the scene has no mirrors".into());
        } else if seen.is_empty() {
            reasons.push(format!("reflection off: none of the {} mirror faces faces the eye", mirrors.len()));
        } else if requested_level == 1 {
            reasons.push("reflection off: level 1 (primary rays only) was requested".into());
        } else if chain != u32::MAX {
            reasons.push(format!(
                "reflection on: {} mirror face(s) face the eye; the longest chain of mirrors that can see each other has {chain}, so paths reach at most level {}",
                seen.len(),
                chain + 1
            ));
        } else {
            reasons.push(format!("reflection on: {} mirror face(s) face the eye", seen.len()));
        }
        if glass.is_empty() {
            reasons.push("refraction off: the scene has no glass".into());
        } else if refraction {
            reasons.push(format!(
                "refraction on: {} glass face(s){}; rays split at glass and can go on to any level",
                glass.len(),
                if glass_seen { " and one faces the eye" } else { ", which mirrors may show" }
            ));
        } else {
            reasons.push(format!(
                "refraction off: none of the {} glass faces faces the eye, and no mirror can show one",
                glass.len()
            ));
        }
        reasons.push(format!("level: {level} used of {requested_level} requested"));

        let lit = !scene.lights.is_empty() && scene.materials.iter().any(|m| m.kd > 0.0);
        reasons.push(if lit {
            format!("lambert on: {} light(s) and diffuse surfaces", scene.lights.len())
        } else if scene.lights.is_empty() {
            "lambert off: no lights (ambient only)".into()
        } else {
            "lambert off: no surface has kd > 0".into()
        });

        let casting = scene.lights.iter().filter(|l| l.shadows).count();
        let shadows = lit
            && casting > 0
            && if scene.faces.len() > OCCLUDER_SEARCH_LIMIT {
                reasons.push(format!(
                    "shadows on: {casting} light(s) cast shadows; {} faces is too many to rule occluders out",
                    scene.faces.len()
                ));
                true
            } else if let Some((a, b)) = find_occluder(&scene.faces) {
                reasons.push(format!(
                    "shadows on: {casting} light(s) cast shadows and face {a} lies in front of face {b}, so it can shade it"
                ));
                true
            } else {
                reasons.push(
                    "shadows off: no face lies in front of another, so nothing can cast a shadow".into(),
                );
                false
            };
        if casting == 0 {
            reasons.push("shadows off: no light has shadows = true".into());
        } else if !lit {
            reasons.push("shadows off: nothing is lit by a Lambert term".into());
        }

        let fresnel = reflection && mirrors.iter().any(|&m| scene.material_of(m).fresnel);
        reasons.push(if fresnel {
            "fresnel on: a mirror material asks for Schlick's approximation".into()
        } else {
            "fresnel off: no reachable mirror asks for it".into()
        });
        Self { reflection, shadows, fresnel, lambert: lit, refraction, level, requested_level, reasons }
    }

    /// The effects as the specialisation constants of the tracing shaders, by their names in
    /// scene.glsl.
    pub fn spec_constants(&self) -> [(&'static str, bool); 5] {
        [
            ("EFFECT_LAMBERT", self.lambert),
            ("EFFECT_SHADOWS", self.shadows),
            ("EFFECT_REFLECTION", self.reflection),
            ("EFFECT_FRESNEL", self.fresnel),
            ("EFFECT_REFRACTION", self.refraction),
        ]
    }

    /// Short names of the effects that run, e.g. `["reflection", "lambert"]`.
    pub fn enabled(&self) -> Vec<&'static str> {
        [
            ("reflection", self.reflection),
            ("shadows", self.shadows),
            ("fresnel", self.fresnel),
            ("lambert", self.lambert),
            ("refraction", self.refraction),
        ]
        .into_iter()
        .filter_map(|(n, on)| on.then_some(n))
        .collect()
    }
}

/// Whether some vertex of `a` lies strictly in front of face `b`'s plane (relative tolerance).
fn in_front(a: &Face, b: &Face, eps: f64) -> bool {
    a.vertices.iter().any(|v| b.plane.distance(*v) > eps)
}

/// A pair (occluder, receiver): a face with part of it in front of another face and vice versa
/// (an occluder strictly in front of the receiver that also faces towards it from somewhere).
fn find_occluder(faces: &[Face]) -> Option<(usize, usize)> {
    let eps = scale(faces) * 1e-9;
    for (b, fb) in faces.iter().enumerate() {
        for (a, fa) in faces.iter().enumerate() {
            if a != b && in_front(fa, fb, eps) {
                return Some((a, b));
            }
        }
    }
    None
}

fn scale(faces: &[Face]) -> f64 {
    let b = super::faces_bounds(faces);
    (b.hi - b.lo).length()
}

enum Chain {
    Length(u32),
    Unbounded,
}

/// Length of the longest chain M1 → M2 → … of mirrors starting at one the eye faces, where B can
/// follow A only if part of B lies on A's reflecting side and part of A on B's (B faces A).
fn longest_chain(scene: &Scene, mirrors: &[FaceId], seen: &[FaceId]) -> Chain {
    if seen.is_empty() {
        return Chain::Length(0);
    }
    let eps = scene.extent() * 1e-9;
    let face = |m: FaceId| &scene.faces[m as usize];
    let next: Vec<Vec<usize>> = mirrors
        .iter()
        .map(|&a| {
            (0..mirrors.len())
                .filter(|&j| {
                    let b = mirrors[j];
                    b != a && in_front(face(b), face(a), eps) && in_front(face(a), face(b), eps)
                })
                .collect()
        })
        .collect();
    // Depth-first longest path with cycle detection (0 = unvisited, 1 = on stack, 2 = done).
    let mut state = vec![0u8; mirrors.len()];
    let mut memo = vec![0u32; mirrors.len()];
    fn visit(i: usize, next: &[Vec<usize>], state: &mut [u8], memo: &mut [u32]) -> Option<u32> {
        match state[i] {
            1 => return None,
            2 => return Some(memo[i]),
            _ => {}
        }
        state[i] = 1;
        let mut best = 0;
        for &j in &next[i] {
            best = best.max(visit(j, next, state, memo)?);
        }
        state[i] = 2;
        memo[i] = best + 1;
        Some(best + 1)
    }
    let mut longest = 0;
    for &s in seen {
        let i = mirrors.iter().position(|&m| m == s).unwrap_or(0);
        match visit(i, &next, &mut state, &mut memo) {
            Some(n) => longest = longest.max(n),
            None => return Chain::Unbounded,
        }
    }
    Chain::Length(longest)
}

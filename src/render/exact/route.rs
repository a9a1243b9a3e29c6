//! Which route `exact` takes: the closed form (the lean and listed span passes) or the per-pixel
//! pass, by the scene's lights, the pieces' sizes and the share of the screen that tests occluder
//! lists per pixel.

use crate::closed_form;
use crate::scene::Scene;

/// Largest share of the screen (by area) that listed pieces may cover for `exact` in `auto` to
/// take the closed-form route whatever the pieces' sizes: their pixels cost the listed pass's
/// per-pixel shadow tests in 16-column jobs, dearer than the per-pixel route's (boxes-40 at 1024²
/// with every listed piece in the listed pass: 54 ms, against 24 ms per pixel).
pub const MAX_LISTED_SHARE: f64 = 0.05;

/// Whether `exact` takes the closed-form route for `scene` segmented into `pieces` leaf pieces at
/// `pixels` pixels, where the listed pieces (neither lit alike nor cut into shadow pieces: they
/// test occluder lists per pixel) cover `listed_share` of the screen (see [`ExactRoute`]).
pub fn takes_closed_form(
    route: ExactRoute,
    scene: &Scene,
    pieces: usize,
    listed_share: f64,
    pixels: u64,
) -> bool {
    may_take_closed_form(route, scene, pieces, pixels)
        && (route == ExactRoute::ClosedForm
            || listed_share <= MAX_LISTED_SHARE
            || closed_form::suits(pieces, pixels))
}

/// Whether `exact` may take the closed-form route at all (and so cuts its listed pieces into
/// shadow pieces): at most [`closed_form::MAX_LIGHTS`] lights, and in `auto` pieces large enough
/// for the lean span pass ([`closed_form::suits_lean`]).
pub fn may_take_closed_form(route: ExactRoute, scene: &Scene, pieces: usize, pixels: u64) -> bool {
    scene.lights.len() <= closed_form::MAX_LIGHTS
        && match route {
            ExactRoute::Auto => closed_form::suits_lean(pieces, pixels),
            ExactRoute::ClosedForm => true,
            ExactRoute::PerPixel => false,
        }
}

/// How `exact` shades its pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub enum ExactRoute {
    /// The closed form where the scene has at most 4 lights, and the pieces are large enough
    /// ([`closed_form::suits`]), or large enough for the lean pass ([`closed_form::suits_lean`])
    /// with the listed pieces on at most [`MAX_LISTED_SHARE`] of the screen; else per pixel.
    #[default]
    Auto,
    /// The closed-form span pass (`shade_spans.comp`) for every scene of at most 4 lights.
    ClosedForm,
    /// The span pass of piece ids, then `shade_exact.comp` over every pixel.
    PerPixel,
}

impl ExactRoute {
    /// Every route.
    pub const ALL: [ExactRoute; 3] = [ExactRoute::Auto, ExactRoute::ClosedForm, ExactRoute::PerPixel];

    /// The route's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ExactRoute::Auto => "auto",
            ExactRoute::ClosedForm => "closed-form",
            ExactRoute::PerPixel => "per-pixel",
        }
    }

    /// One line on the route, for `--exact-route` help.
    pub fn summary(self) -> &'static str {
        match self {
            ExactRoute::Auto => "The closed form where the scene has at most 4 lights and few pixels test shadow lists or the pieces are large, else per pixel",
            ExactRoute::ClosedForm => "The closed-form span pass for every scene of at most 4 lights",
            ExactRoute::PerPixel => "The span pass of piece ids, then a shading pass over every pixel",
        }
    }
}

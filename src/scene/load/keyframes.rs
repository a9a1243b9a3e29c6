//! `[[keyframe]]`s: checked once against the scene they animate, then applied to the parsed file
//! for each frame before it is built, so that a frame is built exactly as a still scene with
//! those values written in (the same checks, the same arithmetic).
//!
//! Every keyed value (a camera key, an object's transform key, a light key) is a track of its own:
//! the keyframes that set it, in frame order. Between two of them the value is interpolated per
//! component, linearly, or with ease-in/out (`interpolation = "smooth"` on the earlier keyframe:
//! t → t²(3 − 2t)); before the first it holds the first's value, after the last the last's. A
//! value no keyframe sets keeps the scene's.

use super::raw::{Exact, RawKeyframe, RawScale, RawScene, V3};
use crate::scene::{SceneError, SceneErrorKind};
use std::path::Path;
use toml::Spanned;

/// How a keyframe's values lead to the next keyframe's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ease {
    Linear,
    Smooth,
}

/// Checks the keyframes of `raw`: frames from 0 and strictly increasing, known interpolations,
/// objects named as in the scene (explicit `name`s, or the default `TYPE#INDEX`), lights by index
/// into `[[light]]`, and a `[camera]` table for camera keys. `text` and `file` locate errors.
pub(super) fn check(raw: &RawScene, text: &str, file: &Path) -> Result<(), SceneError> {
    let err = |kind, msg: String, span: std::ops::Range<usize>| {
        SceneError::new(file, kind, msg).at_span(text, Some(span))
    };
    let names = object_names(raw);
    let mut previous: Option<i64> = None;
    for (i, k) in raw.keyframe.iter().enumerate() {
        let frame = *k.frame.get_ref();
        if frame < 0 || frame > i64::from(u32::MAX) {
            return Err(err(
                SceneErrorKind::OutOfRange,
                format!("keyframe #{i}: frame {frame} is not a frame number (0 or more)"),
                k.frame.span(),
            ));
        }
        if let Some(p) = previous.filter(|&p| frame <= p) {
            return Err(err(
                SceneErrorKind::InvalidValue,
                format!("keyframe #{i}: frame {frame} is out of order (the keyframe before it is at frame {p}; frames must increase)"),
                k.frame.span(),
            ));
        }
        previous = Some(frame);
        if let Some(e) = &k.interpolation {
            if !matches!(e.get_ref().as_str(), "linear" | "smooth") {
                return Err(err(
                    SceneErrorKind::InvalidValue,
                    format!("keyframe #{i}: interpolation `{}` is not \"linear\" or \"smooth\"", e.get_ref()),
                    e.span(),
                ));
            }
        }
        if let (Some(c), None) = (&k.camera, &raw.camera) {
            return Err(err(
                SceneErrorKind::MissingKey,
                format!("keyframe #{i}: camera keys, but the scene has no [camera] table"),
                c.span(),
            ));
        }
        for name in k.objects.keys() {
            if !names.iter().any(|n| n == name.get_ref()) {
                return Err(err(
                    SceneErrorKind::InvalidValue,
                    format!(
                        "keyframe #{i}: no object is named `{}` (objects: {})",
                        name.get_ref(),
                        names.join(", ")
                    ),
                    name.span(),
                ));
            }
        }
        for index in k.lights.keys() {
            match index.get_ref().parse::<usize>() {
                Ok(l) if l < raw.light.len() => {}
                _ => {
                    return Err(err(
                        SceneErrorKind::InvalidValue,
                        format!(
                            "keyframe #{i}: `{}` is not a light: lights are keyed by their index among the {} [[light]]s, from 0",
                            index.get_ref(),
                            raw.light.len()
                        ),
                        index.span(),
                    ))
                }
            }
        }
    }
    Ok(())
}

/// The names objects are keyed by: each one's `name`, or `TYPE#INDEX` without one.
fn object_names(raw: &RawScene) -> Vec<String> {
    raw.object
        .iter()
        .enumerate()
        .map(|(i, o)| {
            o.name.as_ref().map_or_else(|| format!("{}#{i}", o.kind.get_ref()), |n| n.get_ref().clone())
        })
        .collect()
}

/// Per object: whether some keyframe names it (only those change from frame to frame).
pub(super) fn keyed_objects(raw: &RawScene) -> Vec<bool> {
    object_names(raw)
        .iter()
        .map(|name| raw.keyframe.iter().any(|kf| kf.objects.iter().any(|(n, _)| n.get_ref() == name)))
        .collect()
}

/// Frame of the last keyframe (0 without keyframes).
pub(super) fn last_frame(raw: &RawScene) -> u32 {
    raw.keyframe.last().map_or(0, |k| *k.frame.get_ref() as u32)
}

/// The value of one track at `frame`: `keys` are (frame, ease to the next, value) in frame order.
fn at<const N: usize>(keys: &[(f64, Ease, [f64; N])], frame: f64) -> Option<[f64; N]> {
    let (first, last) = (keys.first()?, keys.last()?);
    if frame <= first.0 {
        return Some(first.2);
    }
    if frame >= last.0 {
        return Some(last.2);
    }
    let i = keys.iter().rposition(|k| k.0 <= frame)?;
    let (a, b) = (&keys[i], &keys[i + 1]);
    let mut t = (frame - a.0) / (b.0 - a.0);
    if a.1 == Ease::Smooth {
        t = t * t * (3.0 - 2.0 * t);
    }
    Some(std::array::from_fn(|c| a.2[c] + (b.2[c] - a.2[c]) * t))
}

/// The track of the value that `get` reads from a keyframe (None where it is not set).
fn track<const N: usize>(
    keyframes: &[RawKeyframe],
    get: impl Fn(&RawKeyframe) -> Option<[f64; N]>,
) -> Vec<(f64, Ease, [f64; N])> {
    keyframes
        .iter()
        .filter_map(|k| {
            let ease = match k.interpolation.as_ref().map(|e| e.get_ref().as_str()) {
                Some("smooth") => Ease::Smooth,
                _ => Ease::Linear,
            };
            get(k).map(|v| (*k.frame.get_ref() as f64, ease, v))
        })
        .collect()
}

/// Sets `slot` to the track's value at `frame`, keeping the span of the value it replaces (or
/// `span` where the scene had none), if the track has keys.
fn set3(slot: &mut Option<V3>, keys: &[(f64, Ease, [f64; 3])], frame: f64, span: std::ops::Range<usize>) {
    if let Some(v) = at(keys, frame) {
        let span = slot.as_ref().map_or(span, |s| s.span());
        *slot = Some(Spanned::new(span, Exact(v)));
    }
}

/// `raw` with every keyed value set to its value at `frame` (the keyframes stay, unused).
pub(super) fn apply(raw: &RawScene, frame: f64) -> RawScene {
    let mut out = raw.clone();
    let k = &raw.keyframe;
    if let Some(cam) = out.camera.as_mut() {
        let span = cam.span();
        let c = cam.get_mut();
        let v3 = |f: fn(&super::raw::RawCameraKeys) -> Option<&V3>| {
            track(k, move |kf| kf.camera.as_ref().and_then(|c| f(c.get_ref())).map(|v| v.get_ref().0))
        };
        let mut eye = Some(c.eye.clone());
        set3(&mut eye, &v3(|c| c.eye.as_ref()), frame, span.clone());
        c.eye = eye.expect("set above");
        let mut look_at = Some(c.look_at.clone());
        set3(&mut look_at, &v3(|c| c.look_at.as_ref()), frame, span.clone());
        c.look_at = look_at.expect("set above");
        set3(&mut c.up, &v3(|c| c.up.as_ref()), frame, span.clone());
        let fov =
            track(k, |kf| kf.camera.as_ref().and_then(|c| c.get_ref().fov.as_ref()).map(|f| [*f.get_ref()]));
        if let Some([v]) = at(&fov, frame) {
            c.fov = Spanned::new(c.fov.span(), v);
        }
    }
    let names = object_names(raw);
    for ((o, name), is_keyed) in out.object.iter_mut().zip(&names).zip(keyed_objects(raw)) {
        if !is_keyed {
            continue;
        }
        let keyed = |kf: &RawKeyframe| {
            kf.objects.iter().find(|(n, _)| n.get_ref() == name).map(|(_, v)| v.get_ref().clone())
        };
        let span = o.kind.span();
        let translate = track(k, |kf| keyed(kf).and_then(|v| v.translate).map(|v| v.get_ref().0));
        set3(&mut o.translate, &translate, frame, span.clone());
        let rotate = track(k, |kf| keyed(kf).and_then(|v| v.rotate).map(|v| v.get_ref().0));
        set3(&mut o.rotate, &rotate, frame, span.clone());
        let axes = |s: &RawScale| match *s {
            RawScale::Uniform(u) => [u; 3],
            RawScale::Axes(a) => a.0,
        };
        let scale = track(k, |kf| keyed(kf).and_then(|v| v.scale).map(|s| axes(s.get_ref())));
        if let Some(v) = at(&scale, frame) {
            let span = o.scale.as_ref().map_or(span, |s| s.span());
            o.scale = Some(Spanned::new(span, RawScale::Axes(Exact(v))));
        }
    }
    for (i, l) in out.light.iter_mut().enumerate() {
        let key = i.to_string();
        let keyed = |kf: &RawKeyframe| {
            kf.lights.iter().find(|(n, _)| *n.get_ref() == key).map(|(_, v)| v.get_ref().clone())
        };
        let span = l.position.span();
        let position = track(k, |kf| keyed(kf).and_then(|v| v.position).map(|v| v.get_ref().0));
        let mut p = Some(l.position.clone());
        set3(&mut p, &position, frame, span.clone());
        l.position = p.expect("set above");
        let intensity = track(k, |kf| keyed(kf).and_then(|v| v.intensity).map(|v| v.get_ref().0));
        let mut q = Some(l.intensity.clone());
        set3(&mut q, &intensity, frame, span);
        l.intensity = q.expect("set above");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_hold_before_and_after_and_interpolate_between() {
        let keys = [
            (0.0, Ease::Linear, [0.0, 10.0]),
            (10.0, Ease::Smooth, [10.0, 20.0]),
            (20.0, Ease::Linear, [0.0, 0.0]),
        ];
        assert_eq!(at(&keys, -5.0), Some([0.0, 10.0]));
        assert_eq!(at(&keys, 2.5), Some([2.5, 12.5]));
        assert_eq!(at(&keys, 10.0), Some([10.0, 20.0]));
        // Smooth from frame 10: t = 0.25 eases to 0.15625.
        assert_eq!(at(&keys, 12.5), Some([10.0 - 10.0 * 0.15625, 20.0 - 20.0 * 0.15625]));
        assert_eq!(at(&keys, 99.0), Some([0.0, 0.0]));
        assert_eq!(at::<2>(&[], 1.0), None);
    }
}

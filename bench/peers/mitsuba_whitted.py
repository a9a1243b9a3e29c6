#!/usr/bin/env python3
"""Mitsuba 3 peer of beamseg's reference tracer (`beamseg bench --peer`).

Renders a scene written by `beamseg export` (JSON, src/scene/json.rs) in beamseg's shading model
with Mitsuba's ray-intersection API only (`Scene.ray_intersect_preliminary`, `Scene.ray_test`):
a vectorised Whitted loop (one Dr.Jit symbolic `while_loop`, i.e. one JIT kernel) that does the
work of shaders/include/trace.glsl `trace_path` for every pixel centre:

* primary rays as `primary_dir` (scene.glsl), coordinates relative to the eye as on the GPU;
* one-sided faces: a hit from behind (n . d >= 0), or on the face the ray leaves, is passed
  through and the ray relaunched just past it (Mitsuba reports the nearest hit of either side);
* at a front hit: ambient * colour + Lambert from every unshadowed light (n . (L - p) > 0);
  shadow rays (effects.shadows and light.shadows) are blocked by any face crossed at
  shadow_eps < t < 1 - shadow_eps along p + t (L - p);
* mirrors (ks > 0) below render.max_level continue along reflect(d, n) with the weight times
  tint * ks (Schlick's ks + (1 - ks)(1 - cos)^5 for fresnel materials); a miss adds background;
* glass (materials with ior, when effects.refraction): faces hit from either side; below
  render.max_level the ray splits by Mitsuba's Fresnel formulas (`Peer.fresnel`: mi.fresnel's
  arithmetic, written with selects that LLVM 15 compiles) and its own `mi.refract` into a reflected
  ray (weight R) and a refracted one (weight (1 - R) * transmittance), each one level down, and a
  branch whose weight (largest component) is below 1/512 is dropped. The tree is traced in
  generations: each `while_loop` follows its rays through mirrors until they end or split, and
  the children of the splits (compacted with numpy) are the next generation, their colours added
  to their pixels. Unlike the reference's stack of 8 waiting branches, the generations have no
  bound on the branches, which the reference reaches in none of the shipped scenes.

Usage:
    python3 bench/peers/mitsuba_whitted.py S.json --size WxH --repeat N --out IMAGE.f32 [--threads T]

Writes the last image as raw little-endian float32 linear RGB, row-major, top row first, and one
JSON line on stdout: {"peer", "version", "variant", "threads", "width", "height", "times_ms",
"setup_ms"}. Exit codes: 2 bad input, 3 mitsuba / numpy / a JIT backend missing.
"""

import argparse
import glob
import json
import math
import os
import sys
import time

EXIT_BAD_INPUT = 2
EXIT_MISSING = 3

NO_FACE = 0xFFFFFFFF
# Relative distance a ray is moved past a face it passes through (times 1 + the largest
# coordinate magnitude of the hit point): ~8-16 float ulps, enough to leave the face (a re-hit of
# the same face at t ~ 0 is simply passed again) and far below any feature of the scenes (1e-5
# skipped the floor a mirror stands on in concave-mirror and two-mirrors).
PASS_EPS = 1e-6
# Safety bound on the loop iterations of one ray (levels plus pass-throughs).
MAX_STEPS = 4096


def fail(code, msg):
    print(f"mitsuba_whitted: {msg}", file=sys.stderr)
    sys.exit(code)


def parse_args(argv):
    ap = argparse.ArgumentParser(description="Mitsuba 3 Whitted peer of beamseg's reference tracer")
    ap.add_argument("scene", help="scene JSON written by `beamseg export`")
    ap.add_argument("--size", required=True, help="image size WxH")
    ap.add_argument("--repeat", type=int, default=1, help="timed renders after one warm-up (>= 1)")
    ap.add_argument("--out", required=True, help="output image: raw little-endian float32 RGB")
    ap.add_argument("--threads", type=int, default=None, help="Dr.Jit worker threads (default: all cores)")
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:
        sys.exit(EXIT_BAD_INPUT if e.code else 0)
    try:
        w, h = (int(x) for x in args.size.lower().split("x"))
        if w <= 0 or h <= 0:
            raise ValueError
    except ValueError:
        fail(EXIT_BAD_INPUT, f"--size {args.size!r}: expected WxH with positive integers")
    if args.repeat < 1:
        fail(EXIT_BAD_INPUT, f"--repeat {args.repeat}: must be at least 1")
    if args.threads is not None and args.threads < 1:
        fail(EXIT_BAD_INPUT, f"--threads {args.threads}: must be at least 1")
    args.width, args.height = w, h
    return args


def vec3(v, what):
    if not (isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                         and math.isfinite(x) for x in v)):
        raise ValueError(f"{what}: expected [x, y, z] of finite numbers, got {v!r}")
    return [float(x) for x in v]


def load_scene(path):
    """Reads and checks the exported JSON; returns a plain dict (ValueError on bad input)."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            data = json.load(f)
    except OSError as e:
        raise ValueError(f"cannot read {path}: {e}")
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON: {e}")
    if not isinstance(data, dict) or data.get("format") != "beamseg-scene" or data.get("version") != 1:
        raise ValueError(f"{path}: not a beamseg-scene version 1 file")
    try:
        cam = data["camera"]
        camera = dict(eye=vec3(cam["eye"], "camera.eye"), look_at=vec3(cam["look_at"], "camera.look_at"),
                      up=vec3(cam["up"], "camera.up"), fov_y_deg=float(cam["fov_y_deg"]))
        r = data["render"]
        eff = r["effects"]
        render = dict(max_level=int(r["max_level"]), ambient=vec3(r["ambient"], "render.ambient"),
                      background=vec3(r["background"], "render.background"), shadow_eps=float(r["shadow_eps"]),
                      lambert=bool(eff["lambert"]), shadows=bool(eff["shadows"]),
                      reflection=bool(eff["reflection"]), fresnel=bool(eff["fresnel"]),
                      refraction=bool(eff.get("refraction", False)))
        if render["max_level"] < 1:
            raise ValueError("render.max_level must be at least 1")
        lights = [dict(position=vec3(l["position"], f"lights[{i}].position"),
                       intensity=vec3(l["intensity"], f"lights[{i}].intensity"), shadows=bool(l["shadows"]))
                  for i, l in enumerate(data["lights"])]
        materials = [dict(color=vec3(m["color"], f"materials[{i}].color"), kd=float(m["kd"]), ks=float(m["ks"]),
                          tint=vec3(m["tint"], f"materials[{i}].tint"), fresnel=bool(m["fresnel"]),
                          # Glass only (absent otherwise): 0 marks a face that is not glass.
                          ior=float(m.get("ior", 0.0)),
                          transmittance=vec3(m.get("transmittance", [1.0, 1.0, 1.0]),
                                             f"materials[{i}].transmittance"))
                     for i, m in enumerate(data["materials"])]
        faces = []
        for i, fc in enumerate(data["faces"]):
            verts = [vec3(v, f"faces[{i}].vertices") for v in fc["vertices"]]
            if len(verts) < 3:
                raise ValueError(f"faces[{i}]: fewer than 3 vertices")
            m = int(fc["material"])
            if not 0 <= m < len(materials):
                raise ValueError(f"faces[{i}]: material {m} out of range")
            if int(fc["id"]) != i:
                raise ValueError(f"faces[{i}]: id {fc['id']} is not its index")
            faces.append(dict(vertices=verts, normal=vec3(fc["normal"], f"faces[{i}].normal"),
                              d=float(fc["d"]), material=m))
    except (KeyError, TypeError) as e:
        raise ValueError(f"{path}: missing or malformed field: {e!r}")
    if not faces:
        raise ValueError(f"{path}: no faces")
    return dict(camera=camera, render=render, lights=lights, materials=materials, faces=faces)


def import_mitsuba(threads):
    """Imports numpy, drjit and mitsuba and selects the LLVM variant; exits 3 if impossible."""
    try:
        import numpy as np  # noqa: F401
    except ImportError:
        fail(EXIT_MISSING, "numpy is not installed (pip install mitsuba numpy)")
    try:
        import drjit as dr
        import mitsuba as mi
    except ImportError as e:
        fail(EXIT_MISSING, f"mitsuba is not installed ({e}); pip install mitsuba numpy")
    variant = "llvm_ad_rgb"
    try:
        if variant not in mi.variants():
            raise RuntimeError(f"variant {variant} not compiled into this mitsuba")
        mi.set_variant(variant)
        if threads is not None:
            dr.set_thread_count(threads)
        probe = mi.Float(1.0) + mi.Float(2.0)
        dr.eval(probe)
    except Exception as e:  # noqa: BLE001  (any backend failure ends up here)
        # Dr.Jit loads libLLVM at run time; where its default search fails, point it at the
        # system's (lavapipe's) LLVM and start again (the variable is read when Dr.Jit loads).
        if "DRJIT_LIBLLVM_PATH" not in os.environ:
            for pat in ("/usr/lib/x86_64-linux-gnu/libLLVM-15.so*", "/usr/lib/x86_64-linux-gnu/libLLVM-*.so*",
                        "/usr/lib/llvm-*/lib/libLLVM*.so*", "/usr/lib64/libLLVM*.so*"):
                found = sorted(glob.glob(pat), reverse=True)
                if found:
                    env = dict(os.environ, DRJIT_LIBLLVM_PATH=found[0])
                    sys.stdout.flush()
                    os.execve(sys.executable, [sys.executable] + sys.argv, env)
        fail(EXIT_MISSING,
             f"cannot initialise Mitsuba's {variant} (LLVM JIT): {e}; set DRJIT_LIBLLVM_PATH to a libLLVM "
             "shared library (e.g. /usr/lib/x86_64-linux-gnu/libLLVM-15.so.1)")
    return np, dr, mi, variant


class Peer:
    """The Mitsuba scene and the per-face tables of one exported scene (eye-relative, float32)."""

    def __init__(self, np, dr, mi, scene):
        self.np, self.dr, self.mi = np, dr, mi
        self.cfg = scene
        cam = scene["camera"]
        origin = np.array(cam["eye"], dtype=np.float64)
        self.origin = origin
        faces = scene["faces"]
        mats = scene["materials"]

        # Fan-triangulated mesh, each face with its own vertices (as the GPU tables: v - eye).
        counts = np.array([len(f["vertices"]) for f in faces], dtype=np.int64)
        verts = np.concatenate([np.array(f["vertices"], dtype=np.float64) for f in faces]) - origin
        first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        tri_count = counts - 2
        tri_face = np.repeat(np.arange(len(faces), dtype=np.uint32), tri_count)
        base = np.repeat(first, tri_count)
        k = np.arange(int(tri_count.sum())) - np.repeat(np.cumsum(tri_count) - tri_count, tri_count)
        tris = np.stack([base, base + k + 1, base + k + 2], axis=1).astype(np.uint32)

        mesh = mi.Mesh("beamseg", vertex_count=len(verts), face_count=len(tris),
                       has_vertex_normals=False, has_vertex_texcoords=False)
        params = mi.traverse(mesh)
        params["vertex_positions"] = mi.Float(verts.astype(np.float32).ravel())
        params["faces"] = mi.UInt32(tris.ravel())
        params.update()
        self.scene = mi.load_dict({"type": "scene", "mesh": mesh})

        normals = np.array([f["normal"] for f in faces], dtype=np.float64)
        mat = np.array([f["material"] for f in faces], dtype=np.int64)
        color = np.array([m["color"] for m in mats], dtype=np.float64)[mat]
        kd = np.array([m["kd"] for m in mats], dtype=np.float64)[mat]
        ks = np.array([m["ks"] for m in mats], dtype=np.float64)[mat]
        tint = np.array([m["tint"] for m in mats], dtype=np.float64)[mat]
        fres = np.array([m["fresnel"] for m in mats], dtype=bool)[mat]
        ior_of = np.array([m["ior"] for m in mats], dtype=np.float64)
        bad = np.flatnonzero((ior_of != 0.0) & ~((ior_of > 1.0) & (ior_of <= 10.0)))
        if len(bad):
            raise ValueError(f"materials[{bad[0]}].ior {ior_of[bad[0]]} must be in (1, 10]")
        ior = ior_of[mat]
        trans = np.array([m["transmittance"] for m in mats], dtype=np.float64)[mat]

        def v3(a, t=mi.Vector3f):
            a = np.ascontiguousarray(a.astype(np.float32).T)
            return t(a[0], a[1], a[2])

        self.tri_face = mi.UInt32(tri_face)
        self.face_normal = v3(normals)
        self.face_color = v3(color, mi.Color3f)
        self.face_tint = v3(tint, mi.Color3f)
        self.face_kd = mi.Float(kd.astype(np.float32))
        self.face_ks = mi.Float(ks.astype(np.float32))
        self.face_fresnel = mi.Bool(fres)
        self.face_ior = mi.Float(ior.astype(np.float32))
        self.face_trans = v3(trans, mi.Color3f)
        dr.eval(self.tri_face, self.face_normal, self.face_color, self.face_tint, self.face_kd,
                self.face_ks, self.face_fresnel, self.face_ior, self.face_trans)

        # Camera (Camera::view, GpuFrame::new): right * half_w, up * half_h, forward, in float32.
        eye = origin
        fwd = np.array(cam["look_at"]) - eye
        fwd /= np.linalg.norm(fwd)
        right = np.cross(fwd, np.array(cam["up"]))
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        self.half_h = math.tan(math.radians(cam["fov_y_deg"]) * 0.5)
        self.fwd, self.right, self.up = fwd, right, up
        self.lights = [dict(position=[float(x) for x in np.array(l["position"]) - origin],
                            intensity=l["intensity"], shadows=l["shadows"]) for l in scene["lights"]]

    def render(self, width, height):
        """The whole Whitted loop for every pixel; returns the (unevaluated) colour array."""
        dr, mi = self.dr, self.mi
        r = self.cfg["render"]
        max_level = r["max_level"]
        eps = r["shadow_eps"]
        amb = mi.Color3f(*r["ambient"])
        bg = mi.Color3f(*r["background"])
        do_lambert, do_shadows = r["lambert"], r["shadows"]
        do_reflect, do_fresnel = r["reflection"], r["fresnel"]
        half_w = self.half_h * width / height
        right = mi.Vector3f(*[float(v) for v in self.right * half_w])
        up = mi.Vector3f(*[float(v) for v in self.up * self.half_h])
        fwd = mi.Vector3f(*[float(v) for v in self.fwd])

        n_px = width * height
        idx = dr.arange(mi.UInt32, n_px)
        j = idx // width
        i = idx - j * width
        # pixel_ndc (scene.glsl): integer arithmetic, then one multiply by the rounded reciprocal.
        x = mi.Float(mi.Int32(2 * i + 1) - width) * mi.Float(1.0 / width)
        y = mi.Float(height - mi.Int32(2 * j + 1)) * mi.Float(1.0 / height)
        d0 = dr.normalize(fwd + right * x + up * y)
        o0 = dr.zeros(mi.Point3f, n_px)

        scene = self.scene
        lights = self.lights
        do_glass = r["refraction"]

        def cond(active, o, d, weight, color, level, exclude, steps, split, sp, sr, st, wr, wt, sf):
            return active

        def body(active, o, d, weight, color, level, exclude, steps, split, sp, sr, st, wr, wt, sf):
            pi = scene.ray_intersect_preliminary(mi.Ray3f(o, d), coherent=True, active=active)
            hit = active & pi.is_valid()
            fid = dr.gather(mi.UInt32, self.tri_face, pi.prim_index, hit)
            n = dr.gather(mi.Vector3f, self.face_normal, fid, hit)
            p = o + d * pi.t
            denom = dr.dot(n, d)
            if do_glass:
                ior = dr.gather(mi.Float, self.face_ior, fid, hit)
                glass = hit & (ior > 0) & (fid != exclude)
            else:
                glass = mi.Bool(False)
            front = hit & (denom < 0) & (fid != exclude) & ~glass
            skip = hit & ~front & ~glass
            miss = active & ~hit

            color = dr.select(miss, color + weight * bg, color)

            # Local shading at front hits.
            base = dr.gather(mi.Color3f, self.face_color, fid, front)
            kd = dr.gather(mi.Float, self.face_kd, fid, front)
            c = amb * base
            if do_lambert:
                lit_face = front & (kd > 0)
                for light in lights:
                    lp = mi.Point3f(*light["position"])
                    l = lp - p
                    dist2 = dr.squared_norm(l)
                    cosine = dr.dot(n, l) * dr.rsqrt(dist2)
                    lit = lit_face & (cosine > 0)
                    if do_shadows and light["shadows"]:
                        dist = dr.sqrt(dist2)
                        ldir = l / dist
                        ray = mi.Ray3f(p + ldir * (eps * dist), ldir)
                        ray.maxt = (1.0 - 2.0 * eps) * dist
                        lit &= ~scene.ray_test(ray, lit)
                    inten = mi.Color3f(*light["intensity"])
                    c = dr.select(lit, c + base * inten * (kd * cosine / dist2), c)
            color = dr.select(front, color + weight * c, color)

            # Reflection.
            if do_reflect:
                ks = dr.gather(mi.Float, self.face_ks, fid, front)
                reflects = front & (ks > 0) & (level < max_level)
                k = ks
                if do_fresnel:
                    fres = dr.gather(mi.Bool, self.face_fresnel, fid, reflects)
                    # clamp(-denom, 0, 1) by selects: dr.clip's llvm.minimum/maximum intrinsics
                    # fail instruction selection in LLVM 15 (lavapipe's).
                    cc = -denom
                    cc = dr.select(cc < 0.0, 0.0, dr.select(cc > 1.0, 1.0, cc))
                    xx = 1.0 - cc
                    k = dr.select(fres, ks + (1.0 - ks) * (xx * xx) * (xx * xx) * xx, ks)
                tint = dr.gather(mi.Color3f, self.face_tint, fid, reflects)
                weight = dr.select(reflects, weight * tint * k, weight)
                d_new = d - n * (2.0 * denom)
            else:
                reflects = mi.Bool(False)
                d_new = d

            # Glass: the lane stops and leaves its two children for the next generation.
            if do_glass:
                splits = glass & (level < max_level)
                wi = -d
                f_r, cos_t, eta_ti = self.fresnel(dr.dot(n, wi), ior)
                t_dir = mi.refract(wi, mi.Normal3f(n), cos_t, eta_ti)
                trans = dr.gather(mi.Color3f, self.face_trans, fid, splits)
                split = split | splits
                sp = dr.select(splits, p, sp)
                sr = dr.select(splits, d - n * (2.0 * denom), sr)
                st = dr.select(splits, t_dir, st)
                wr = dr.select(splits, weight * f_r, wr)
                wt = dr.select(splits, weight * ((1.0 - f_r) * trans), wt)
                sf = dr.select(splits, fid, sf)

            # Pass-through of back faces / the face the ray leaves: move just past the hit.
            ap = dr.abs(p)
            big = dr.select(ap.x > ap.y, ap.x, ap.y)
            big = dr.select(big > ap.z, big, ap.z)
            off = PASS_EPS * (1.0 + big)
            o = dr.select(skip, p + d * off, dr.select(reflects, p, o))
            d = dr.select(reflects, d_new, d)
            exclude = dr.select(reflects, fid, exclude)
            level = dr.select(reflects, level + 1, level)
            steps = steps + 1
            active = (skip | reflects) & (steps < MAX_STEPS)
            return active, o, d, weight, color, level, exclude, steps, split, sp, sr, st, wr, wt, sf

        def generation(o, d, weight, level, exclude):
            n = dr.width(o)
            state = (mi.Bool(dr.full(mi.Bool, True, n)), o, d, weight, dr.zeros(mi.Color3f, n), level, exclude,
                     dr.zeros(mi.UInt32, n), dr.full(mi.Bool, False, n), dr.zeros(mi.Point3f, n),
                     dr.zeros(mi.Vector3f, n), dr.zeros(mi.Vector3f, n), dr.zeros(mi.Color3f, n),
                     dr.zeros(mi.Color3f, n), dr.zeros(mi.UInt32, n))
            return dr.while_loop(state=state, cond=cond, body=body,
                                 labels=("active", "o", "d", "weight", "color", "level", "exclude", "steps",
                                         "split", "sp", "sr", "st", "wr", "wt", "sf"),
                                 label="whitted")

        out = generation(o0, d0, dr.full(mi.Color3f, 1.0, n_px), dr.full(mi.UInt32, 1, n_px),
                         dr.full(mi.UInt32, NO_FACE, n_px))
        if not do_glass:
            return out[4]
        return self.descend(out, n_px, generation)

    def fresnel(self, cos_i, ior):
        """mi.fresnel's unpolarised reflectance, cos_theta_t and eta_ti, written with selects:
        mi.fresnel's own clamps compile to llvm.maximum, which LLVM 15 (lavapipe's) cannot
        select, so the JIT aborts. Same formulas and conventions as Mitsuba's fresnel()."""
        dr = self.dr
        outside = cos_i >= 0
        eta_it = dr.select(outside, ior, 1.0 / ior)
        eta_ti = dr.select(outside, 1.0 / ior, ior)
        cos_t_sqr = 1.0 - eta_ti * eta_ti * (1.0 - cos_i * cos_i)
        cos_i_abs = dr.abs(cos_i)
        cos_t_abs = dr.sqrt(dr.select(cos_t_sqr > 0, cos_t_sqr, 0.0))
        a_s = (cos_i_abs - eta_it * cos_t_abs) / (cos_i_abs + eta_it * cos_t_abs)
        a_p = (cos_t_abs - eta_it * cos_i_abs) / (cos_t_abs + eta_it * cos_i_abs)
        r = dr.select(cos_t_sqr <= 0, 1.0, 0.5 * (a_s * a_s + a_p * a_p))
        cos_t = dr.select(outside, -cos_t_abs, cos_t_abs)
        return r, cos_t, eta_ti

    def descend(self, out, n_px, generation):
        """The generations below the first: the children of every split, until none is left;
        returns the pixels' colours (numpy-compacted between generations)."""
        np, dr, mi = self.np, self.dr, self.mi
        cutoff = 1.0 / 512.0
        total = np.stack([np.asarray(out[4][k]) for k in range(3)], axis=1).astype(np.float64)
        pix = np.arange(n_px)
        while True:
            dr.eval(out)
            split = np.asarray(out[8])
            if not split.any():
                break
            arr = lambda v: np.stack([np.asarray(v[k]) for k in range(3)], axis=1)[split]  # noqa: E731
            p, sr, st, wr, wt = arr(out[9]), arr(out[10]), arr(out[11]), arr(out[12]), arr(out[13])
            level = np.asarray(out[5])[split] + 1
            fid = np.asarray(out[14])[split]
            owner = pix[split]
            keep_r = wr.max(axis=1) >= cutoff
            keep_t = (wt.max(axis=1) >= cutoff) & (np.abs(st).sum(axis=1) > 0)
            o = np.concatenate([p[keep_r], p[keep_t]])
            d = np.concatenate([sr[keep_r], st[keep_t]])
            w = np.concatenate([wr[keep_r], wt[keep_t]])
            lv = np.concatenate([level[keep_r], level[keep_t]]).astype(np.uint32)
            ex = np.concatenate([fid[keep_r], fid[keep_t]]).astype(np.uint32)
            pix = np.concatenate([owner[keep_r], owner[keep_t]])
            if len(pix) == 0:
                break
            v = lambda a, t: t(*[np.ascontiguousarray(a[:, k], dtype=np.float32) for k in range(3)])  # noqa: E731
            out = generation(v(o, mi.Point3f), v(d, mi.Vector3f), v(w, mi.Color3f), mi.UInt32(lv),
                                     mi.UInt32(ex))
            dr.eval(out[4])
            c = np.stack([np.asarray(out[4][k]) for k in range(3)], axis=1).astype(np.float64)
            np.add.at(total, pix, c)
        img = total.astype(np.float32)
        return mi.Color3f(*[np.ascontiguousarray(img[:, k]) for k in range(3)])


def main(argv):
    args = parse_args(argv)
    try:
        scene_cfg = load_scene(args.scene)
    except ValueError as e:
        fail(EXIT_BAD_INPUT, str(e))
    np, dr, mi, variant = import_mitsuba(args.threads)
    threads = dr.thread_count()

    t0 = time.perf_counter()
    try:
        peer = Peer(np, dr, mi, scene_cfg)
    except Exception as e:  # noqa: BLE001
        fail(EXIT_BAD_INPUT, f"{args.scene}: cannot build the Mitsuba scene: {e}")
    dr.sync_thread()
    setup_ms = (time.perf_counter() - t0) * 1e3

    w, h = args.width, args.height
    color = peer.render(w, h)  # warm-up (compiles the kernel)
    dr.eval(color)
    dr.sync_thread()
    times = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        color = peer.render(w, h)
        dr.eval(color)
        dr.sync_thread()
        times.append((time.perf_counter() - t) * 1e3)

    img = np.stack([np.asarray(color[0]), np.asarray(color[1]), np.asarray(color[2])], axis=1)
    img = np.ascontiguousarray(img, dtype="<f4").reshape(h, w, 3)
    try:
        with open(args.out, "wb") as f:
            f.write(img.tobytes())
    except OSError as e:
        fail(EXIT_BAD_INPUT, f"cannot write {args.out}: {e}")

    print(json.dumps({"peer": "mitsuba", "version": mi.__version__, "variant": variant, "threads": threads,
                      "width": w, "height": h, "times_ms": [round(t, 3) for t in times],
                      "setup_ms": round(setup_ms, 3)}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

//! Output files are safe (src/output.rs): the renderer never replaces an input, a device, a FIFO
//! or a directory; writes through symlinks; keeps modes; refuses unknown formats and two outputs
//! with one name; checks every output before rendering and commits all or nothing; concurrent
//! writers never mix; and no temporary file is ever left behind.

use crate::common::beamseg;
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const SCENE: &str = "scenes/cube-mirror.toml";

/// A fast render to `out` with extra arguments.
fn render(out: &Path, extra: &[&str]) -> (i32, String) {
    let mut args = vec!["render", SCENE, "--mode", "flat", "--size", "32x32", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    beamseg(&args)
}

/// Names in `dir` that look like beamseg temporaries.
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect()
}

fn is_png(p: &Path) -> Option<(u32, u32)> {
    image::open(p).ok().map(|i| (i.width(), i.height()))
}

fn copy_scene(dir: &Path) -> PathBuf {
    let p = dir.join("scene.toml");
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join(SCENE), &p).unwrap();
    p
}

#[test]
fn inputs_are_never_overwritten_by_path_or_by_link() {
    let dir = tempfile::tempdir().unwrap();
    let scene = copy_scene(dir.path());
    let before = std::fs::read(&scene).unwrap();
    let s = scene.to_str().unwrap();
    let link = dir.path().join("link.png");
    std::os::unix::fs::symlink(&scene, &link).unwrap();
    let hard = dir.path().join("hard.png");
    std::fs::hard_link(&scene, &hard).unwrap();
    for out in [s.to_string(), link.to_str().unwrap().to_string(), hard.to_str().unwrap().to_string()] {
        let (code, err) = beamseg(&["render", s, "--size", "16x16", "--out", &out]);
        assert_ne!(code, 0, "--out {out} over the input must fail");
        assert!(err.contains("input of this run"), "--out {out}: {err}");
        assert_eq!(std::fs::read(&scene).unwrap(), before, "--out {out} changed the scene");
    }
    let (code, err) = beamseg(&["render", s, "--size", "16x16", "--out", "x.png", "--stats", s]);
    assert!(code != 0 && err.contains("input of this run"), "--stats over the scene: {err}");
    assert_eq!(std::fs::read(&scene).unwrap(), before);
    assert!(temporaries(dir.path()).is_empty());
}

#[test]
fn devices_fifos_and_directories_are_refused_and_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.png");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let sub = dir.path().join("sub.png");
    std::fs::create_dir(&sub).unwrap();
    for (target, what) in
        [(PathBuf::from("/dev/null"), "a device"), (fifo.clone(), "a FIFO"), (sub.clone(), "a directory")]
    {
        let (code, err) = render(&target, &[]);
        assert!(code != 0 && err.contains(what), "--out {}: exit {code}, {err}", target.display());
    }
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device(), "/dev/null was replaced");
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    assert!(std::fs::metadata(&sub).unwrap().is_dir());
    assert!(temporaries(dir.path()).is_empty());
}

#[test]
fn symlinks_are_written_through_and_modes_kept() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real.png");
    std::fs::write(&real, b"old").unwrap();
    std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o444)).unwrap();
    let link = dir.path().join("link.png");
    std::os::unix::fs::symlink("real.png", &link).unwrap();
    let (code, err) = render(&link, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link was replaced");
    assert_eq!(is_png(&real), Some((32, 32)), "the linked file holds the image");
    let mode = std::fs::metadata(&real).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o444, "mode {mode:o} not kept");
    let dangling = dir.path().join("dangling.png");
    std::os::unix::fs::symlink("nowhere/x.png", &dangling).unwrap();
    let (code, err) = render(&dangling, &[]);
    assert!(code != 0 && err.contains("symlink"), "dangling link: {err}");
    assert!(temporaries(dir.path()).is_empty());
}

#[test]
fn formats_duplicates_and_unwritable_outputs_fail_before_anything_is_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.png");
    std::fs::write(&out, b"keep me").unwrap();
    let o = out.to_str().unwrap();
    let jpg = dir.path().join("x.bmp");
    let none = dir.path().join("noext");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["render", SCENE, "--size", "16x16", "--out", jpg.to_str().unwrap()], "unknown image format"),
        (vec!["render", SCENE, "--size", "16x16", "--out", none.to_str().unwrap()], "no file extension"),
        (
            vec!["render", SCENE, "--mode", "reference", "--size", "16x16", "--out", o, "--path-ids", o],
            "same file",
        ),
        (
            vec!["render", SCENE, "--size", "16x16", "--out", o, "--stats", "/nonexistent-dir/s.json"],
            "not usable",
        ),
        (vec!["render", SCENE, "--size", "16x16,16x100000", "--mode", "exact", "--out", o], "16x100000"),
        (vec!["segment", SCENE, "--png", o, "--size", "65536x65536"], "refused"),
    ];
    for (args, want) in cases {
        let (code, err) = beamseg(&args);
        assert!(code != 0 && err.contains(want), "{args:?}: exit {code}, want {want:?} in: {err}");
        assert_eq!(std::fs::read(&out).unwrap(), b"keep me", "{args:?} replaced the existing output");
    }
    assert!(!jpg.exists() && !none.exists());
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 1, "only the kept file remains: {names:?}");
}

#[test]
fn jpeg_is_written_where_asked() {
    let dir = tempfile::tempdir().unwrap();
    for (mode, name) in [("flat", "f.jpg"), ("exact", "e.JPEG")] {
        let out = dir.path().join(name);
        let (code, err) =
            beamseg(&["render", SCENE, "--mode", mode, "--size", "40x24", "--out", out.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(&bytes[..3], &[0xFF, 0xD8, 0xFF], "{name}: not a JPEG");
        let img = image::open(&out).unwrap();
        assert_eq!((img.width(), img.height()), (40, 24));
    }
}

#[test]
fn regions_mode_writes_a_real_exr() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.exr");
    let (code, err) =
        beamseg(&["render", SCENE, "--mode", "regions", "--size", "24x16", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[..4], &[0x76, 0x2f, 0x31, 0x01], "not an OpenEXR file (magic {:x?})", &bytes[..4]);
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (24, 16));
}

#[test]
fn concurrent_writers_never_mix_and_leave_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("same.png");
    let o = out.to_str().unwrap().to_string();
    for round in 0..10 {
        let spawn = |size: &str| {
            Command::new(env!("CARGO_BIN_EXE_beamseg"))
                .args(["render", SCENE, "--mode", "flat", "--size", size, "--out", &o])
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .stderr(Stdio::null())
                .spawn()
                .unwrap()
        };
        let (mut a, mut b) = (spawn("40x40"), spawn("56x56"));
        let (ra, rb) = (a.wait().unwrap(), b.wait().unwrap());
        assert!(ra.success() && rb.success(), "round {round}: {ra} {rb}");
        let size = is_png(&out);
        assert!(size == Some((40, 40)) || size == Some((56, 56)), "round {round}: the file is {size:?}");
        let len = std::fs::metadata(&out).unwrap().len();
        let reencoded = image::open(&out).unwrap();
        assert!(len > 0 && reencoded.width() > 0);
        assert!(temporaries(dir.path()).is_empty(), "round {round}: {:?}", temporaries(dir.path()));
    }
}

#[test]
fn sigterm_leaves_no_temporary_and_keeps_the_old_file() {
    // Two sizes: the first image is staged (a complete temporary) while the second renders, so
    // the poll below finds the run mid-write. Killed every 8 ms through the start (where the
    // outputs' probes are made and removed: a kill between a temporary's creation and its listing
    // once left it behind, about 1 run in 100), at two later delays, and once mid-write.
    let dir = tempfile::tempdir().unwrap();
    let named = dir.path().join("big.png");
    let out = dir.path().join("big-512x512.png");
    let mut caught_mid_write = false;
    let delays = (0..16u64).map(|i| Some(5 + 8 * i)).chain([Some(200), Some(400), None]);
    let second = dir.path().join("big-1024x1024.png");
    for delay_ms in delays {
        std::fs::write(&out, b"old").unwrap();
        // A run that finished before its kill wrote the second image: each run starts without it.
        let _ = std::fs::remove_file(&second);
        let mut child = Command::new(env!("CARGO_BIN_EXE_beamseg"))
            .args([
                "render",
                "scenes/boxes-40.toml",
                "--mode",
                "reference",
                "--size",
                "512x512,1024x1024",
                "--out",
            ])
            .arg(&named)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        match delay_ms {
            Some(ms) => std::thread::sleep(std::time::Duration::from_millis(ms)),
            None => {
                // Poll for the staged image (the planning probe is created and removed at once).
                let t0 = std::time::Instant::now();
                while t0.elapsed().as_secs() < 20 && child.try_wait().unwrap().is_none() {
                    if std::fs::read_dir(dir.path()).unwrap().any(|e| {
                        let e = e.unwrap();
                        e.file_name().to_string_lossy().contains(".tmp")
                            && e.metadata().is_ok_and(|m| m.len() > 0)
                    }) {
                        caught_mid_write = true;
                        break;
                    }
                    std::thread::sleep(std::time::Duration::from_micros(200));
                }
            }
        }
        // Whether the process catches SIGTERM yet (bit 15 of /proc's SigCgt mask): once it does,
        // only the handler may end it. Load on the machine decides how early that is.
        let caught = std::fs::read_to_string(format!("/proc/{}/status", child.id())).ok().and_then(|s| {
            let mask = s.lines().find_map(|l| l.strip_prefix("SigCgt:"))?;
            Some(u64::from_str_radix(mask.trim(), 16).ok()? & (1 << (15 - 1)) != 0)
        });
        // The shell's builtin kill: present wherever sh is, unlike /bin/kill.
        let _ = Command::new("sh").args(["-c", &format!("kill -TERM {}", child.id())]).status();
        let status = child.wait().unwrap();
        let content = std::fs::read(&out).unwrap();
        assert!(
            content == b"old" || is_png(&out) == Some((512, 512)),
            "after SIGTERM ({delay_ms:?} ms, {status}): neither the old file nor a whole image"
        );
        if status.success() {
            // The run finished before the signal: both images are whole.
            assert_eq!(is_png(&second), Some((1024, 1024)), "finished before SIGTERM ({delay_ms:?} ms)");
        } else {
            use std::os::unix::process::ExitStatusExt;
            // The handler exits with the shell's status for SIGTERM; only a kill before it is
            // installed ends the process by the signal itself. Where /proc cannot say, that is
            // taken to be the first 100 ms.
            let early = caught.map_or(delay_ms.is_some_and(|ms| ms < 100), |c| !c);
            assert!(
                status.code() == Some(143) || (status.signal() == Some(15) && early),
                "after SIGTERM ({delay_ms:?} ms, SIGTERM caught: {caught:?}): status {status}, expected exit code 143"
            );
            assert!(
                !second.exists() || is_png(&second) == Some((1024, 1024)),
                "after SIGTERM ({delay_ms:?} ms): the second image is neither absent nor whole"
            );
        }
        if delay_ms.is_none() && caught_mid_write {
            assert_eq!(status.code(), Some(143), "killed mid-write: the handler must have run");
            assert!(!second.exists(), "killed while the first image was staged, the second was committed");
        }
        assert!(
            temporaries(dir.path()).is_empty(),
            "after SIGTERM ({delay_ms:?} ms): {:?}",
            temporaries(dir.path())
        );
    }
    assert!(caught_mid_write, "the poll never saw the staged first image");
}

/// A scene whose mesh names a material library (`mtllib looks.mtl`, read with `obj_materials =
/// true` or not): the OBJ and the MTL are inputs of every command, and `animate` refuses its
/// `--stats` or `--apng` onto the scene's OBJ or MTL too. Claim: each refused naming the input,
/// every input byte for byte as it was.
#[test]
fn meshes_and_their_material_libraries_are_inputs_of_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let obj = "mtllib looks.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nusemtl red\nf 1 2 3 4\n";
    let mtl = "newmtl red\nKd 0.9 0.1 0.1\n";
    std::fs::write(dir.path().join("m.obj"), obj).unwrap();
    std::fs::write(dir.path().join("looks.mtl"), mtl).unwrap();
    for own in [false, true] {
        let scene = dir.path().join(format!("s-{own}.toml"));
        std::fs::write(
            &scene,
            format!(
                "[camera]\neye = [0.5, 0.5, 3.0]\nlook_at = [0.5, 0.5, 0.0]\nfov = 60.0\n\
                 [[light]]\nposition = [0.5, 2.0, 2.0]\nintensity = [10.0, 10.0, 10.0]\n\
                 [material.grey]\ntype = \"diffuse\"\ncolor = [0.5, 0.5, 0.5]\n\
                 [[object]]\ntype = \"mesh\"\nmaterial = \"grey\"\nfile = \"m.obj\"\nobj_materials = {own}\n"
            ),
        )
        .unwrap();
        let s = scene.to_str().unwrap();
        let frames = dir.path().join("frames");
        for input in ["m.obj", "looks.mtl"] {
            let target = dir.path().join(input);
            let t = target.to_str().unwrap();
            let png = dir.path().join("x.png");
            let p = png.to_str().unwrap();
            let f = frames.to_str().unwrap();
            let animate = |flag| vec!["animate", s, "--size", "16x16", "--frames", "1", "--out", f, flag, t];
            for args in [
                vec!["render", s, "--size", "16x16", "--out", t],
                vec!["render", s, "--size", "16x16", "--out", p, "--stats", t],
                vec!["segment", s, "--svg", t],
                vec!["export", s, "--out", t],
                animate("--stats"),
                animate("--apng"),
            ] {
                let (code, err) = beamseg(&args);
                assert!(
                    code != 0 && err.contains("input of this run"),
                    "obj_materials = {own}, {args:?}: {err}"
                );
                assert_eq!(std::fs::read_to_string(dir.path().join("m.obj")).unwrap(), obj, "{args:?}");
                assert_eq!(std::fs::read_to_string(dir.path().join("looks.mtl")).unwrap(), mtl, "{args:?}");
            }
        }
    }
}

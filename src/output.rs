//! Safe output files, for every writer (images, statistics, path ids, SVG, bench files, meshes).
//!
//! * **Only regular files are replaced.** A target that exists must be a regular file (after
//!   following symlinks): devices, FIFOs, sockets and directories are refused, so `--out
//!   /dev/null` never replaces the device node. A symlink is written through: the file it names is
//!   replaced and the link stays. A dangling symlink is refused.
//! * **Never an input.** A run names its inputs (scene, meshes); a target that is one of them, by
//!   canonical path or by device and inode (hard links), is refused.
//! * **One name, one output.** Two outputs of one run that resolve to the same file are refused.
//! * **Only what was named.** An output the user did not name, but one they named implies (the
//!   mesh files beside `export --format mitsuba`'s XML), replaces an existing file only if that
//!   file begins with the line its writer stamps first, i.e. is one the same command wrote
//!   before ([`Outputs::plan_implied`]); any other file there is refused, never replaced.
//! * **All or nothing.** Every target is checked before any work ([`Outputs::plan`]); each output
//!   is written to a temporary file beside its target ([`Outputs::stage`]), and only when all
//!   were written are they renamed into place ([`Outputs::commit`]). A failed run leaves every
//!   existing file as it was and no temporary behind.
//! * **Unique temporaries.** `.NAME.tmp-PID-RANDOM`, created with `O_EXCL` in the target's
//!   directory (so the rename stays on one file system and is atomic). Two processes writing the
//!   same target each write their own temporary: the last complete rename wins, never a mix.
//!   Temporaries are removed on error, when an [`Outputs`] is dropped uncommitted, and on
//!   SIGINT/SIGTERM (see [`install_signal_cleanup`]).
//! * **Modes kept.** A replaced file keeps its permission bits (a 0444 file stays 0444).
//! * **Formats by extension.** [`ImageFormat::of`] accepts `.png`, `.exr` and `.jpg`/`.jpeg` only
//!   (case insensitive); anything else is an error naming the path, never PNG bytes under another
//!   name.
//!
//! Hard links are not written through: the rename gives the target a new inode, so other names
//! of the old file keep the old content (writing in place would lose atomicity).

use std::collections::hash_map::RandomState;
use std::hash::{BuildHasher, Hasher};
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use thiserror::Error;

/// Why an output cannot be written.
#[derive(Debug, Error)]
#[error("output `{}`: {message}", path.display())]
pub struct OutputError {
    /// The output as named by the user.
    pub path: PathBuf,
    /// What is wrong.
    pub message: String,
}

fn err(path: &Path, message: impl Into<String>) -> OutputError {
    OutputError { path: path.to_owned(), message: message.into() }
}

/// The image formats beamseg writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// 8-bit sRGB PNG (`.png`).
    Png,
    /// Linear float OpenEXR (`.exr`).
    Exr,
    /// 8-bit sRGB JPEG (`.jpg`, `.jpeg`), quality 95, no alpha.
    Jpeg,
}

impl ImageFormat {
    /// The format named by `path`'s extension.
    pub fn of(path: &Path) -> Result<ImageFormat, OutputError> {
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("png") => Ok(ImageFormat::Png),
            Some("exr") => Ok(ImageFormat::Exr),
            Some("jpg" | "jpeg") => Ok(ImageFormat::Jpeg),
            Some(other) => Err(err(path, format!("unknown image format `.{other}`: use .png, .exr or .jpg"))),
            None => Err(err(path, "no file extension: use .png (8-bit sRGB), .exr (linear float) or .jpg")),
        }
    }
}

/// Temporaries alive in this process, removed by the signal handler. Creating a temporary and
/// listing it happen under this lock, and the handler keeps it until the process is gone, so no
/// temporary is made after the handler's sweep or between its creation and its listing.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Installs a SIGINT/SIGTERM/SIGHUP handler that removes this process's temporary output files
/// and exits with the shell's status for that signal, 128 + its number (130 for SIGINT, 143 for
/// SIGTERM). Call once, early, from the binary; a second call is a no-op.
pub fn install_signal_cleanup() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
            return;
        };
        std::thread::spawn(move || {
            if let Some(signal) = signals.forever().next() {
                // Held through the exit: any other thread that would make a temporary waits for
                // the end.
                let live = live();
                for p in live.iter() {
                    let _ = std::fs::remove_file(p);
                }
                // `_exit`, not `exit`: the other threads are still in the driver, and the
                // process's exit handlers (Mesa's among them) tearing it down under them once
                // ended a run with SIGABRT instead of this status.
                signal_hook::low_level::exit(128 + signal);
            }
        });
    });
}

fn untrack(p: &Path) {
    live().retain(|q| q != p);
}

/// Opens a temporary that [`Outputs::stage`] or [`Outputs::begin`] made, for writing. It never
/// creates the file: one that the signal handler removed stays removed (the open fails).
pub fn open_temp(tmp: &Path) -> std::io::Result<std::fs::File> {
    std::fs::OpenOptions::new().write(true).truncate(true).open(tmp)
}

/// Writes `bytes` into a temporary, as [`open_temp`] opens it.
pub fn write_temp(tmp: &Path, bytes: impl AsRef<[u8]>) -> std::io::Result<()> {
    use std::io::Write;
    open_temp(tmp)?.write_all(bytes.as_ref())
}

/// A planned output: as named, and the file that will really be replaced.
#[derive(Debug)]
struct Planned {
    named: PathBuf,
    target: PathBuf,
    /// Permission bits of the existing file, to keep.
    mode: Option<u32>,
}

/// A temporary being written, or written and awaiting its rename.
#[derive(Debug)]
struct Staged {
    tmp: PathBuf,
    target: PathBuf,
    /// The output as named.
    named: PathBuf,
    /// Permission bits to give it.
    mode: Option<u32>,
    /// Written and checked ([`Outputs::finish`]).
    done: bool,
}

/// The outputs of one run: planned up front, staged as they are produced, committed together.
#[derive(Debug, Default)]
pub struct Outputs {
    /// Inputs: canonical paths and (device, inode).
    inputs: Vec<(PathBuf, (u64, u64))>,
    planned: Vec<Planned>,
    staged: Vec<Staged>,
}

impl Outputs {
    /// A run that reads `inputs` (files that do not exist are ignored).
    pub fn new<P: AsRef<Path>>(inputs: &[P]) -> Outputs {
        let inputs = inputs
            .iter()
            .filter_map(|p| {
                let p = p.as_ref();
                let m = std::fs::metadata(p).ok()?;
                Some((std::fs::canonicalize(p).ok()?, (m.dev(), m.ino())))
            })
            .collect();
        Outputs { inputs, planned: Vec::new(), staged: Vec::new() }
    }

    /// Checks that `path` may be written by this run (see the module docs), and that its
    /// directory takes a new file, before any work is done.
    pub fn plan(&mut self, path: &Path) -> Result<(), OutputError> {
        let (target, mode) = resolve(path)?;
        if let Ok(m) = std::fs::metadata(&target) {
            if self.inputs.iter().any(|(c, id)| *c == target || *id == (m.dev(), m.ino())) {
                return Err(err(path, "is an input of this run; refusing to overwrite it"));
            }
        }
        if let Some(other) = self.planned.iter().find(|p| p.target == target) {
            return Err(err(path, format!("names the same file as output `{}`", other.named.display())));
        }
        // A real probe of the directory: create and remove a temporary.
        let probe = create_temp(path, &target)?;
        let _ = std::fs::remove_file(&probe);
        untrack(&probe);
        self.planned.push(Planned { named: path.to_owned(), target, mode });
        Ok(())
    }

    /// Checks that `path`, an output the user did not name but that a named one implies (the mesh
    /// files beside a Mitsuba XML), may be written: as [`plan`](Self::plan), and if a file is
    /// there, it must begin with `stamp`, the line this output's writer puts first, i.e. be a file
    /// that this writer made before for the same named output. Anything else there (a file of the
    /// user's, of another output, an empty one) is refused and never replaced. Reads at most
    /// `stamp.len()` bytes of it.
    pub fn plan_implied(&mut self, path: &Path, stamp: &str) -> Result<(), OutputError> {
        self.plan(path)?;
        let target = &self.planned.last().expect("planned just above").target;
        let made_by_us = match std::fs::File::open(target) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
            Err(e) => return Err(self.unplan(path, format!("cannot read it to see what it is: {e}"))),
            Ok(file) => {
                use std::io::Read;
                let mut head = Vec::with_capacity(stamp.len());
                let read = file.take(stamp.len() as u64).read_to_end(&mut head);
                read.is_ok() && !stamp.is_empty() && head == stamp.as_bytes()
            }
        };
        if !made_by_us {
            return Err(self.unplan(
                path,
                format!(
                    "exists, was not named on the command line, and is not a file this command \
                     wrote before (its first line is not {:?}): refusing to replace it; move it \
                     away, or give the output it goes with another name",
                    stamp.trim_end()
                ),
            ));
        }
        Ok(())
    }

    /// Forgets planned output `path` (planned last), and returns the error `message` about it.
    fn unplan(&mut self, path: &Path, message: String) -> OutputError {
        self.planned.retain(|p| p.named != path);
        err(path, message)
    }

    /// Writes output `path` (planned before, or planned now) with `write`, which gets the
    /// temporary file's path; nothing is replaced until [`commit`](Self::commit).
    pub fn stage<E: std::fmt::Display>(
        &mut self,
        path: &Path,
        write: impl FnOnce(&Path) -> Result<(), E>,
    ) -> Result<(), OutputError> {
        let tmp = self.begin(path)?;
        match write(&tmp) {
            Ok(()) => self.finish(path),
            Err(e) => {
                self.abandon(path);
                Err(err(path, e.to_string()))
            }
        }
    }

    /// Starts output `path` (planned before, or planned now) for a writer that takes a while (a
    /// tiled render streaming its image): returns the temporary to write, which is removed unless
    /// [`finish`](Self::finish) and [`commit`](Self::commit) follow.
    pub fn begin(&mut self, path: &Path) -> Result<PathBuf, OutputError> {
        if !self.planned.iter().any(|p| p.named == path) {
            self.plan(path)?;
        }
        let planned = self.planned.iter().find(|p| p.named == path).expect("planned just above");
        let (target, mode) = (planned.target.clone(), planned.mode);
        let tmp = create_temp(path, &target)?;
        self.staged.push(Staged { tmp: tmp.clone(), target, named: path.to_owned(), mode, done: false });
        Ok(tmp)
    }

    /// Ends output `path` once its temporary is written: checks that the writer wrote something
    /// and gives the file the replaced one's mode.
    pub fn finish(&mut self, path: &Path) -> Result<(), OutputError> {
        let Some(s) = self.staged.iter_mut().find(|s| s.named == path && !s.done) else {
            return Err(err(path, "was not begun"));
        };
        // Nothing written (a writer that silently did nothing) is an error, not an empty file.
        let result = match std::fs::metadata(&s.tmp) {
            Ok(m) if m.len() > 0 => Ok(()),
            Ok(_) => Err(err(path, "the writer produced an empty file")),
            Err(e) => Err(err(path, format!("the writer left no file: {e}"))),
        };
        let result = result.and_then(|()| match s.mode {
            Some(bits) => {
                use std::os::unix::fs::PermissionsExt;
                std::fs::set_permissions(&s.tmp, std::fs::Permissions::from_mode(bits))
                    .map_err(|e| err(path, format!("cannot keep the file's mode: {e}")))
            }
            None => Ok(()),
        });
        match result {
            Ok(()) => {
                s.done = true;
                Ok(())
            }
            Err(e) => {
                self.abandon(path);
                Err(e)
            }
        }
    }

    /// Removes output `path`'s unfinished temporary.
    fn abandon(&mut self, path: &Path) {
        self.staged.retain(|s| {
            let keep = s.named != path || s.done;
            if !keep {
                let _ = std::fs::remove_file(&s.tmp);
                untrack(&s.tmp);
            }
            keep
        });
    }

    /// Renames every staged output into place.
    pub fn commit(mut self) -> Result<(), OutputError> {
        let staged = std::mem::take(&mut self.staged);
        let mut result = match staged.iter().find(|s| !s.done) {
            Some(s) => Err(err(&s.named, "was begun but not finished")),
            None => Ok(()),
        };
        for s in &staged {
            if result.is_ok() {
                result = std::fs::rename(&s.tmp, &s.target).map_err(|e| err(&s.target, e.to_string()));
            }
            if result.is_err() {
                let _ = std::fs::remove_file(&s.tmp);
            }
            untrack(&s.tmp);
        }
        result
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        for s in self.staged.drain(..) {
            let _ = std::fs::remove_file(&s.tmp);
            untrack(&s.tmp);
        }
    }
}

/// Writes one output safely and at once (for writers with a single file).
pub fn write_file<E: std::fmt::Display>(
    path: &Path,
    inputs: &[&Path],
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), OutputError> {
    let mut out = Outputs::new(inputs);
    out.stage(path, write)?;
    out.commit()
}

/// The file that writing `path` replaces (through symlinks), and the mode of the existing one;
/// refuses anything but a regular file or a new name in an existing directory.
fn resolve(path: &Path) -> Result<(PathBuf, Option<u32>), OutputError> {
    if path.file_name().is_none() {
        return Err(err(path, "is not a file name"));
    }
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let dir = match path.parent() {
                Some(d) if !d.as_os_str().is_empty() => d,
                _ => Path::new("."),
            };
            let dir = std::fs::canonicalize(dir)
                .map_err(|e| err(path, format!("its directory `{}` is not usable: {e}", dir.display())))?;
            Ok((dir.join(path.file_name().expect("checked above")), None))
        }
        Err(e) => Err(err(path, e.to_string())),
        Ok(_) => {
            let m = std::fs::metadata(path)
                .map_err(|e| err(path, format!("is a symlink to nothing usable: {e}")))?;
            let ft = m.file_type();
            let kind = if ft.is_dir() {
                Some("a directory")
            } else if ft.is_fifo() {
                Some("a FIFO")
            } else if ft.is_char_device() || ft.is_block_device() {
                Some("a device")
            } else if ft.is_socket() {
                Some("a socket")
            } else if !ft.is_file() {
                Some("not a regular file")
            } else {
                None
            };
            if let Some(kind) = kind {
                return Err(err(path, format!("is {kind}; beamseg only replaces regular files")));
            }
            let target = std::fs::canonicalize(path).map_err(|e| err(path, e.to_string()))?;
            Ok((target, Some(m.mode() & 0o7777)))
        }
    }
}

/// Creates a new, empty, uniquely named temporary beside `target` (`O_EXCL`), tracked for the
/// signal handler.
fn create_temp(named: &Path, target: &Path) -> Result<PathBuf, OutputError> {
    let dir = target.parent().unwrap_or(Path::new("."));
    let name = target.file_name().unwrap_or_default().to_string_lossy();
    for attempt in 0..16u32 {
        let mut h = RandomState::new().build_hasher();
        h.write_u32(attempt);
        h.write_u128(
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos()),
        );
        let tmp = dir.join(format!(".{name}.tmp-{}-{:016x}", std::process::id(), h.finish()));
        let mut live = live();
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(_) => {
                live.push(tmp.clone());
                return Ok(tmp);
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(err(named, format!("cannot create a file in `{}`: {e}", dir.display())));
            }
        }
    }
    Err(err(named, "cannot find a free temporary name"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_come_from_the_extension_only() {
        assert_eq!(ImageFormat::of(Path::new("a/b.PNG")).unwrap(), ImageFormat::Png);
        assert_eq!(ImageFormat::of(Path::new("x.exr")).unwrap(), ImageFormat::Exr);
        assert_eq!(ImageFormat::of(Path::new("x.JPEG")).unwrap(), ImageFormat::Jpeg);
        for bad in ["x.bmp", "x.gif", "x", "x.png.tmp"] {
            let e = ImageFormat::of(Path::new(bad)).unwrap_err();
            assert!(e.to_string().contains(bad), "{bad}: {e}");
        }
    }

    #[test]
    fn a_failed_writer_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        std::fs::write(&p, "old").unwrap();
        let r = write_file(&p, &[], |_| Err::<(), _>("encoder failed"));
        assert!(r.unwrap_err().to_string().contains("encoder failed"));
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1, "a temporary was left: {names:?}");
    }

    #[test]
    fn an_implied_output_replaces_only_a_file_that_begins_with_its_stamp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("y-0.obj");
        let stamp = "# made by x for y\n";
        for (there, replaced) in [
            (None, true),
            (Some(format!("{stamp}v 0 0 0\n")), true),
            (Some(String::new()), false),
            (Some("# made by x for y".into()), false),
            (Some("# made by x for y2\n".into()), false),
            (Some("v 0 0 0\n".into()), false),
        ] {
            let _ = std::fs::remove_file(&p);
            if let Some(text) = &there {
                std::fs::write(&p, text).unwrap();
            }
            let mut out = Outputs::new::<&Path>(&[]);
            let r = out.plan_implied(&p, stamp);
            assert_eq!(r.is_ok(), replaced, "{there:?}: {r:?}");
            if replaced {
                out.stage(&p, |tmp| write_temp(tmp, format!("{stamp}new\n"))).unwrap();
                out.commit().unwrap();
                assert_eq!(std::fs::read_to_string(&p).unwrap(), format!("{stamp}new\n"));
            } else {
                let e = r.unwrap_err().to_string();
                assert!(e.contains("y-0.obj") && e.contains("refusing to replace it"), "{e}");
                assert_eq!(std::fs::read_to_string(&p).ok(), there, "{there:?}: changed");
            }
        }
        assert!(Outputs::default().plan_implied(&p, "").is_err(), "an empty stamp matches nothing");
    }

    #[test]
    fn a_temporary_removed_under_its_writer_is_not_made_again() {
        // What the signal handler does between `begin` and the writer's open.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        let mut out = Outputs::new::<&Path>(&[]);
        let tmp = out.begin(&p).unwrap();
        std::fs::remove_file(&tmp).unwrap();
        assert!(write_temp(&tmp, b"late").is_err(), "the writer made `{}` again", tmp.display());
        assert!(open_temp(&tmp).is_err());
        assert!(!tmp.exists() && !p.exists());
    }
}

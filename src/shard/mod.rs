//! Shards: one render or animation split across processes (a Slurm job array, a Kubernetes
//! Indexed Job). Shard I of N of a render is a band of whole rows whose edges fall on tile
//! boundaries; of an animation, a block of consecutive frames. Every shard segments on its own
//! and shares no file with the others; `merge` puts a render's bands back together
//! (docs/scale-out.md).

pub mod manifest;
pub mod merge;

use std::ops::Range;
use std::path::PathBuf;

/// What goes wrong with a shard: its spec, its environment, a shard file or the merge.
#[derive(Debug, thiserror::Error)]
pub enum ShardError {
    /// `--shard` (or `--shards`) is not a shard of this render or animation.
    #[error("--shard {spec}: {message}")]
    Spec {
        /// The spec as given (or as read from the environment).
        spec: String,
        /// What is wrong with it.
        message: String,
    },
    /// A shard file is unreadable, or does not fit with the others.
    #[error("{path}: {message}")]
    File {
        /// The shard file.
        path: PathBuf,
        /// What is wrong, naming the manifest's field.
        message: String,
    },
    /// The shards given do not make one image.
    #[error("{0}")]
    Set(String),
    /// The merged image could not be written.
    #[error("cannot write {path}: {message}")]
    Output {
        /// The output.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Shard `index` of `count` (0 ≤ index < count).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// Its number, from 0.
    pub index: u32,
    /// How many shards there are.
    pub count: u32,
}

/// `--shard` as given: `I/N`, or `auto` (from the environment of a job array).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardSpec {
    /// `I/N`.
    Fixed(Shard),
    /// `auto`: `SLURM_ARRAY_TASK_ID` and `SLURM_ARRAY_TASK_COUNT`, or `JOB_COMPLETION_INDEX`
    /// with `--shards N`.
    Auto,
}

fn spec_error(spec: &str, message: impl Into<String>) -> ShardError {
    ShardError::Spec { spec: spec.to_owned(), message: message.into() }
}

impl ShardSpec {
    /// Parses `I/N` (I from 0 to N-1) or `auto`.
    pub fn parse(spec: &str) -> Result<ShardSpec, ShardError> {
        if spec.trim() == "auto" {
            return Ok(ShardSpec::Auto);
        }
        let (i, n) = spec.split_once('/').ok_or_else(|| spec_error(spec, "is not I/N (or auto)"))?;
        let number = |v: &str, what: &str| {
            v.trim()
                .parse::<u32>()
                .map_err(|_| spec_error(spec, format!("{what} {v:?} is not a whole number")))
        };
        let (index, count) = (number(i, "the shard index")?, number(n, "the shard count")?);
        Shard::new(index, count).map(ShardSpec::Fixed).map_err(|m| spec_error(spec, m))
    }

    /// The shard this process renders: the fixed one, or for `auto` the one `var` (the
    /// environment) names. `shards` is `--shards N`, which only `auto` under an Indexed Job takes.
    pub fn resolve(
        self,
        shards: Option<u32>,
        var: impl Fn(&str) -> Option<String>,
    ) -> Result<Shard, ShardError> {
        let auto = "auto";
        match self {
            ShardSpec::Fixed(s) => match shards {
                Some(_) => Err(spec_error(
                    &format!("{}/{}", s.index, s.count),
                    "--shards N goes with --shard auto (a Kubernetes Indexed Job); I/N already says N",
                )),
                None => Ok(s),
            },
            ShardSpec::Auto => {
                let read = |name: &str| -> Result<Option<u32>, ShardError> {
                    match var(name) {
                        None => Ok(None),
                        Some(v) => v
                            .trim()
                            .parse::<u32>()
                            .map(Some)
                            .map_err(|_| spec_error(auto, format!("{name}={v:?} is not a whole number"))),
                    }
                };
                if let (Some(id), Some(count)) =
                    (read("SLURM_ARRAY_TASK_ID")?, read("SLURM_ARRAY_TASK_COUNT")?)
                {
                    // An array numbered from another first task id (--array=1-4) counts from it.
                    let min = read("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
                    let index = id.checked_sub(min).ok_or_else(|| {
                        spec_error(
                            auto,
                            format!("SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"),
                        )
                    })?;
                    if shards.is_some_and(|n| n != count) {
                        return Err(spec_error(
                            auto,
                            format!("--shards disagrees with SLURM_ARRAY_TASK_COUNT {count}"),
                        ));
                    }
                    return Shard::new(index, count)
                        .map_err(|m| spec_error(auto, format!("from Slurm: {m}")));
                }
                if let Some(index) = read("JOB_COMPLETION_INDEX")? {
                    let count = shards.ok_or_else(|| {
                        spec_error(auto, "JOB_COMPLETION_INDEX is set (a Kubernetes Indexed Job): give the job's completions as --shards N")
                    })?;
                    return Shard::new(index, count)
                        .map_err(|m| spec_error(auto, format!("from JOB_COMPLETION_INDEX: {m}")));
                }
                Err(spec_error(
                    auto,
                    "neither SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (a Slurm job array) nor \
                     JOB_COMPLETION_INDEX (a Kubernetes Indexed Job, with --shards N) is set; give I/N",
                ))
            }
        }
    }
}

impl Shard {
    /// Shard `index` of `count`, or why there is none.
    pub fn new(index: u32, count: u32) -> Result<Shard, String> {
        if count == 0 {
            return Err("the shard count must be at least 1".into());
        }
        if index >= count {
            return Err(format!("shard {index} of {count}: shards are numbered 0 to {}", count - 1));
        }
        Ok(Shard { index, count })
    }

    /// The rows of this shard's band of a `height`-row image rendered in tiles `tile_h` rows
    /// high: whole tile rows of a grid whose rows are at most `height / count` high, so that
    /// every band has rows and its edges are tile edges. Also the tile height to render it in.
    pub fn band(&self, height: u32, tile_h: u32) -> Result<(Range<u32>, u32), ShardError> {
        if self.count > height {
            return Err(spec_error(
                &self.to_string(),
                format!("{} shards of an image of {height} rows: at most one shard a row", self.count),
            ));
        }
        let th = tile_h.clamp(1, height / self.count);
        let tile_rows = u64::from(height.div_ceil(th));
        let edge = |i: u32| ((tile_rows * u64::from(i) / u64::from(self.count)) as u32 * th).min(height);
        Ok((edge(self.index)..edge(self.index + 1), th))
    }

    /// The frames of this shard's block of an animation of `frames` frames: consecutive, so
    /// frame-to-frame reuse works within it.
    pub fn block(&self, frames: u32) -> Result<Range<u32>, ShardError> {
        if self.count > frames {
            return Err(spec_error(
                &self.to_string(),
                format!("{} shards of {frames} frames: at most one shard a frame", self.count),
            ));
        }
        let edge = |i: u32| (u64::from(frames) * u64::from(i) / u64::from(self.count)) as u32;
        Ok(edge(self.index)..edge(self.index + 1))
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_specs_are_refused_with_what_is_wrong() {
        for (spec, says) in [
            ("4/4", "numbered 0 to 3"),
            ("0/0", "at least 1"),
            ("-1/3", "\"-1\" is not a whole number"),
            ("a/b", "\"a\" is not a whole number"),
            ("3", "is not I/N"),
        ] {
            let e = ShardSpec::parse(spec).unwrap_err().to_string();
            assert!(e.contains(says) && e.contains(spec), "{spec}: {e}");
        }
        assert_eq!(ShardSpec::parse("2/5").unwrap(), ShardSpec::Fixed(Shard { index: 2, count: 5 }));
    }

    #[test]
    fn auto_reads_slurm_or_an_indexed_job_and_fails_without_either() {
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |k: &str| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
        };
        let slurm = env(&[("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_COUNT", "4")]);
        assert_eq!(ShardSpec::Auto.resolve(None, slurm).unwrap(), Shard { index: 2, count: 4 });
        let from_one = env(&[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
        ]);
        assert_eq!(ShardSpec::Auto.resolve(None, from_one).unwrap(), Shard { index: 3, count: 4 });
        let k8s = env(&[("JOB_COMPLETION_INDEX", "1")]);
        assert_eq!(ShardSpec::Auto.resolve(Some(3), k8s).unwrap(), Shard { index: 1, count: 3 });
        let e = ShardSpec::Auto.resolve(None, env(&[("JOB_COMPLETION_INDEX", "1")])).unwrap_err();
        assert!(e.to_string().contains("--shards N"), "{e}");
        let e = ShardSpec::Auto.resolve(None, env(&[])).unwrap_err().to_string();
        assert!(e.contains("SLURM_ARRAY_TASK_ID") && e.contains("JOB_COMPLETION_INDEX"), "{e}");
    }

    #[test]
    fn bands_tile_the_rows_on_tile_edges_and_blocks_the_frames() {
        for (height, tile_h, count) in [(64, 64, 7), (100, 29, 3), (8192, 510, 4), (5, 5, 5), (9, 4, 1)] {
            let mut next = 0;
            for index in 0..count {
                let (rows, th) = Shard { index, count }.band(height, tile_h).unwrap();
                assert_eq!(rows.start, next, "{height} rows, {count} shards: shard {index}");
                assert!(!rows.is_empty() && rows.start % th == 0, "{rows:?} by {th}");
                next = rows.end;
            }
            assert_eq!(next, height);
        }
        assert!(Shard { index: 0, count: 6 }.band(5, 5).is_err());
        let blocks: Vec<_> = (0..3).map(|i| Shard { index: i, count: 3 }.block(48).unwrap()).collect();
        assert_eq!(blocks, [0..16, 16..32, 32..48]);
        assert!(Shard { index: 0, count: 4 }.block(3).is_err());
    }
}

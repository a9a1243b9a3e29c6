//! `--shard` of `render` and `animate`, and `beamseg merge` (docs/scale-out.md).

use anyhow::{bail, Context, Result};
use beamseg::output::{ImageFormat, Outputs};
use beamseg::shard::{merge, Shard, ShardSpec};
use std::path::PathBuf;
use std::process::ExitCode;

/// `--shard` and `--shards`, shared by `render` and `animate`.
#[derive(clap::Args, Clone, Debug)]
pub struct ShardArgs {
    /// Render only shard I of N (I from 0 to N-1): `render` a band of whole rows into --out, a
    /// shard file with its manifest for `beamseg merge`; `animate` a block of consecutive
    /// frames. `auto`: I and N from a Slurm job array (SLURM_ARRAY_TASK_ID,
    /// SLURM_ARRAY_TASK_COUNT) or a Kubernetes Indexed Job (JOB_COMPLETION_INDEX, with --shards).
    #[arg(long, value_parser = parse_shard, allow_hyphen_values = true)]
    pub shard: Option<ShardSpec>,
    /// The shard count N of `--shard auto` in a Kubernetes Indexed Job (its completions).
    #[arg(long, requires = "shard")]
    pub shards: Option<u32>,
}

fn parse_shard(s: &str) -> Result<ShardSpec, String> {
    ShardSpec::parse(s).map_err(|e| e.to_string())
}

impl ShardArgs {
    /// The shard this process renders, if one was asked for (`auto` read from the environment).
    pub fn resolve(&self) -> Result<Option<Shard>> {
        match self.shard {
            None => Ok(None),
            Some(spec) => Ok(Some(spec.resolve(self.shards, |k| std::env::var(k).ok())?)),
        }
    }
}

/// `beamseg merge`'s arguments.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The shard files of one render (`render --shard I/N`), in any order.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// The merged image: the format of the shards (.png or .exr).
    #[arg(long)]
    out: PathBuf,
}

/// Checks every shard's manifest, then streams the bands into `--out` (put in place at the end).
pub fn merge_command(args: MergeArgs) -> Result<ExitCode> {
    let mut outputs = Outputs::new(&args.shards);
    outputs.plan(&args.out)?;
    let plan = merge::plan(&args.shards)?;
    let format = match ImageFormat::of(&args.out)? {
        ImageFormat::Png => "png",
        ImageFormat::Exr => "exr",
        ImageFormat::Jpeg => "jpg",
    };
    if format != plan.image.format {
        bail!(
            "--out {}: the shards are {} images; merge writes the format of its shards (.{})",
            args.out.display(),
            plan.image.format.to_uppercase(),
            plan.image.format
        );
    }
    let tmp = outputs.begin(&args.out)?;
    merge::write(&plan, &args.out, &tmp).with_context(|| format!("merging into {}", args.out.display()))?;
    outputs.finish(&args.out)?;
    outputs.commit()?;
    let m = &plan.image;
    eprintln!(
        "merged {} shards of {} {}x{} (scene {}) -> {}",
        plan.shards.len(),
        m.mode,
        m.width,
        m.height,
        &m.scene_hash[..m.scene_hash.len().min(12)],
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

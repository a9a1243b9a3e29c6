#!/usr/bin/env bash
#SBATCH --job-name=beamseg-shard
#SBATCH --cpus-per-task=1
# One task of a job array per band of one image: task I renders `beamseg render --shard auto`
# (I and N from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT) into SHARD_DIR/shard-I.EXT.
#
#   sbatch --array=0-$((N-1)) render-shard.sbatch BEAMSEG SHARD_DIR EXT SCENE [render options]
#
# submit.sh submits it with merge.sbatch after it. A task run again on its own (`--array=I`, so
# that Slurm's count is 1) takes N from BEAMSEG_SHARD_COUNT instead. With BEAMSEG_PEAK_DIR set
# and GNU time installed, the task's peak resident memory (KiB) goes to PEAK_DIR/peak-I.kib.
set -euo pipefail
beamseg=$1 dir=$2 ext=$3
shift 3
id=$SLURM_ARRAY_TASK_ID
shard=auto
if [ -n "${BEAMSEG_SHARD_COUNT:-}" ]; then shard=$id/$BEAMSEG_SHARD_COUNT; fi
cmd=("$beamseg" render "$@" --shard "$shard" --out "$dir/shard-$id.$ext")
if [ -n "${BEAMSEG_PEAK_DIR:-}" ] && [ -x /usr/bin/time ]; then
    exec /usr/bin/time -f %M -o "$BEAMSEG_PEAK_DIR/peak-$id.kib" "${cmd[@]}"
fi
exec "${cmd[@]}"

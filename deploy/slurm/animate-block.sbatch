#!/usr/bin/env bash
#SBATCH --job-name=beamseg-frames
#SBATCH --cpus-per-task=1
# One task of a job array per block of consecutive frames: task I renders `beamseg animate
# --shard auto` into OUT_DIR/frame-NNNN.png, the frames of its block under their global numbers
# (each file the frame a one-process run writes; no merge is needed).
#
#   sbatch --array=0-$((N-1)) animate-block.sbatch BEAMSEG OUT_DIR SCENE [animate options]
#
# As render-shard.sbatch: BEAMSEG_SHARD_COUNT for a task run again alone, BEAMSEG_PEAK_DIR for
# its peak memory (peak-I.kib).
set -euo pipefail
beamseg=$1 dir=$2
shift 2
id=$SLURM_ARRAY_TASK_ID
shard=auto
if [ -n "${BEAMSEG_SHARD_COUNT:-}" ]; then shard=$id/$BEAMSEG_SHARD_COUNT; fi
cmd=("$beamseg" animate "$@" --shard "$shard" --out "$dir")
if [ -n "${BEAMSEG_PEAK_DIR:-}" ] && [ -x /usr/bin/time ]; then
    exec /usr/bin/time -f %M -o "$BEAMSEG_PEAK_DIR/peak-$id.kib" "${cmd[@]}"
fi
exec "${cmd[@]}"

#!/usr/bin/env bash
#SBATCH --job-name=beamseg-merge
#SBATCH --cpus-per-task=1
# The merge after a render's job array (submitted with --dependency=afterok:ARRAY, so it runs
# only once every shard succeeded): SHARD_DIR/shard-0.EXT ... shard-(N-1).EXT into OUT, which
# appears whole or not at all.
#
#   sbatch --dependency=afterok:ARRAY merge.sbatch BEAMSEG SHARD_DIR N EXT OUT
set -euo pipefail
beamseg=$1 dir=$2 n=$3 ext=$4 out=$5
shards=()
for ((i = 0; i < n; i++)); do shards+=("$dir/shard-$i.$ext"); done
exec "$beamseg" merge "${shards[@]}" --out "$out"

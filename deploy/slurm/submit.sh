#!/usr/bin/env bash
# Submits a sharded beamseg render to Slurm: a job array of N band renders (render-shard.sbatch)
# and the merge that runs once all succeeded (merge.sbatch, --dependency=afterok). Once the
# queue is empty, OUT holds the image `beamseg render SCENE --size WxH --out OUT` writes.
#
#   deploy/slurm/submit.sh SCENE --size WxH --shards N --out OUT [render options]
#   deploy/slurm/submit.sh --animate SCENE --shards N --out DIR [animate options]
#
# The second form submits the job array of frame blocks (animate-block.sbatch); the frames need
# no merge. On stdout: `array JOBID`, and `merge JOBID` for a render. The shards, the tasks'
# logs and their peak memory go to OUT.shards/ (DIR.logs/ for frames). The beamseg binary is
# $BEAMSEG, else target/release/beamseg of this checkout, else the one on PATH; every path is
# made absolute, and must be on a file system the nodes share.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
usage() {
    sed -n '6,7p' "$0" | sed 's/^# *//' >&2
    exit 2
}

animate=""
if [ "${1:-}" = --animate ]; then animate=1; shift; fi
[ $# -ge 1 ] || usage
scene=$(realpath "$1")
shift
shards="" out="" pass=()
while [ $# -gt 0 ]; do
    case "$1" in
        --shards) shards=${2:?--shards N}; shift 2 ;;
        --out) out=${2:?--out PATH}; shift 2 ;;
        *) pass+=("$1"); shift ;;
    esac
done
[ -n "$shards" ] && [ -n "$out" ] || usage
[[ $shards =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: --shards $shards is not a whole number from 1" >&2; exit 2; }
out=$(realpath -m "$out")

beamseg=${BEAMSEG:-}
if [ -z "$beamseg" ] && [ -x "$here/../../target/release/beamseg" ]; then beamseg=$here/../../target/release/beamseg; fi
if [ -z "$beamseg" ]; then beamseg=$(command -v beamseg || true); fi
[ -n "$beamseg" ] || { echo "submit.sh: no beamseg binary (set BEAMSEG, or cargo build --release)" >&2; exit 1; }
beamseg=$(realpath "$beamseg")
last=$((shards - 1))

if [ -n "$animate" ]; then
    logs=$out.logs
    mkdir -p "$out" "$logs"
    array=$(sbatch --parsable --array="0-$last" --output="$logs/%x-%A_%a.log" \
        --export="ALL,BEAMSEG_PEAK_DIR=$logs" \
        "$here/animate-block.sbatch" "$beamseg" "$out" "$scene" "${pass[@]}")
    echo "submit.sh: $shards frame blocks: job array $array -> $out (logs in $logs)" >&2
    echo "array $array"
    exit 0
fi

ext=${out##*.}
case "$ext" in
    png | exr) ;;
    *) echo "submit.sh: --out $out: shards are PNG or EXR, so the image is .png or .exr" >&2; exit 2 ;;
esac
dir=$out.shards
mkdir -p "$dir"
array=$(sbatch --parsable --array="0-$last" --output="$dir/%x-%A_%a.log" \
    --export="ALL,BEAMSEG_PEAK_DIR=$dir" \
    "$here/render-shard.sbatch" "$beamseg" "$dir" "$ext" "$scene" "${pass[@]}")
array=${array%%;*}
merge=$(sbatch --parsable --dependency="afterok:$array" --output="$dir/%x-%j.log" \
    "$here/merge.sbatch" "$beamseg" "$dir" "$shards" "$ext" "$out")
merge=${merge%%;*}
echo "submit.sh: $shards shards: job array $array, merge job $merge -> $out (shards and logs in $dir)" >&2
echo "array $array"
echo "merge $merge"

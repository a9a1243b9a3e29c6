#!/usr/bin/env bash
# The scale-out check (docs/scale-out.md), on a real one-node Slurm cluster on this machine:
#  1. boxes-40 at 8192x8192 `exact` as 4 band shards and their merge (deploy/slurm/submit.sh),
#     compared with a one-process render: the decoded pixels must be equal;
#  2. a 48-frame orbit of cube-mirror as 3 frame blocks, compared with a one-process animate:
#     every frame file must be equal;
#  3. the render again, one task cancelled (scancel) while it writes its shard: no shard file or
#     temporary is left of it, the task run again alone, and the merge still equal.
# Then one line of figures: wall times sharded and in one process, peak memory per shard.
# Runs as root (apt-get, the daemons); the cluster is stopped however the check ends.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
say() { echo "scale-out-check: $*" >&2; }
fail() { say "FAILED: $*"; exit 1; }

export DEBIAN_FRONTEND=noninteractive
# GNU time gives each shard's peak resident memory.
if [ ! -x /usr/bin/time ]; then apt-get install -y -qq --no-install-recommends time >/dev/null; fi
target=${CARGO_TARGET_DIR:-$root/target}
cargo build --release --quiet
cargo build --release --quiet --example same_pixels
export BEAMSEG=$target/release/beamseg
same_pixels=$target/release/examples/same_pixels

work=$(mktemp -d /tmp/beamseg-scale-out.XXXXXX)
cleanup() {
    local rc=$?
    deploy/slurm/local-cluster.sh stop || rc=1
    if [ "$rc" = 0 ] && [ -z "${KEEP:-}" ]; then rm -rf "$work"; else say "files kept in $work"; fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM HUP
eval "$(deploy/slurm/local-cluster.sh start)"

now() { date +%s.%N; }
# Waits until none of the jobs given is in the queue (at most 20 minutes).
wait_jobs() {
    local t=0
    while [ -n "$(squeue -h -j "$(IFS=,; echo "$*")" -o %i 2>/dev/null)" ]; do
        sleep 0.5
        t=$((t + 1))
        [ "$t" -lt 2400 ] || fail "jobs $* still queued after 20 minutes"
    done
}
id_of() { sed -n "s/^$1 //p"; }
# The largest and smallest peak (MiB) of the peak-I.kib files in $1.
peaks() { cat "$1"/peak-*.kib | sort -n | awk 'NR==1{lo=$1} {hi=$1} END{printf "%.0f-%.0f MiB", lo/1024, hi/1024}'; }
mib() { awk '{printf "%.0f MiB", $1/1024}' "$1"; }

scene=scenes/boxes-40.toml
size=8192x8192
say "1. $scene $size exact: 4 shards and their merge"
t0=$(now)
jobs=$(deploy/slurm/submit.sh "$scene" --size "$size" --shards 4 --out "$work/sharded.png" --mode exact)
array=$(id_of array <<<"$jobs") merge=$(id_of merge <<<"$jobs")
wait_jobs "$array" "$merge"
t1=$(now)
[ -s "$work/sharded.png" ] || { cat "$work"/sharded.png.shards/*.log >&2; fail "no merged image"; }
/usr/bin/time -f %M -o "$work/whole.kib" "$BEAMSEG" render "$scene" --size "$size" --mode exact --out "$work/whole.png" 2>"$work/whole.log"
t2=$(now)
"$same_pixels" "$work/whole.png" "$work/sharded.png" >&2 || fail "the merged image differs from the one-process render"
render_peaks=$(peaks "$work/sharded.png.shards")

say "2. cube-mirror: a 48-frame orbit as 3 blocks"
anim=(--frames 48 --orbit 360 --size 512x512)
t3=$(now)
jobs=$(deploy/slurm/submit.sh --animate scenes/cube-mirror.toml --shards 3 --out "$work/frames-sharded" "${anim[@]}")
wait_jobs "$(id_of array <<<"$jobs")"
t4=$(now)
"$BEAMSEG" animate scenes/cube-mirror.toml "${anim[@]}" --out "$work/frames-whole" 2>"$work/frames-whole.log"
t5=$(now)
for f in $(seq -f 'frame-%04g.png' 0 47); do
    cmp -s "$work/frames-whole/$f" "$work/frames-sharded/$f" || fail "$f of the blocks differs from the one-process run's"
done
[ "$(ls "$work/frames-sharded" | wc -l)" = 48 ] || fail "the blocks wrote other files than the 48 frames"

say "3. the render again, task 1 cancelled while it writes its shard"
jobs=$(deploy/slurm/submit.sh "$scene" --size "$size" --shards 4 --out "$work/again.png" --mode exact)
array=$(id_of array <<<"$jobs") merge=$(id_of merge <<<"$jobs")
dir=$work/again.png.shards
killed=""
for _ in $(seq 1 6000); do
    if compgen -G "$dir/.shard-1.png.tmp-*" >/dev/null; then
        scancel "${array}_1"
        killed="while writing its shard"
        break
    fi
    if [ -e "$dir/shard-1.png" ]; then break; fi
    sleep 0.02
done
[ -n "$killed" ] || fail "task ${array}_1 finished before it could be cancelled"
wait_jobs "${array}_0" "${array}_1" "${array}_2" "${array}_3"
# The merge waits on a task that did not succeed: its dependency can never be met.
scancel "$merge"
state=$(scontrol -o show job "${array}_1" | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
[ "$state" = CANCELLED ] || fail "task ${array}_1 ended $state, not CANCELLED"
[ ! -e "$dir/shard-1.png" ] || fail "the cancelled task left shard-1.png"
! compgen -G "$dir/.shard-1.png.tmp-*" >/dev/null || fail "the cancelled task left a temporary"
[ ! -e "$work/again.png" ] || fail "a merge ran without shard 1"
say "task ${array}_1 $state $killed; no file left of it; running it again"
rerun=$(sbatch --parsable --array=1 --output="$dir/%x-%A_%a.log" --export="ALL,BEAMSEG_SHARD_COUNT=4" \
    deploy/slurm/render-shard.sbatch "$BEAMSEG" "$dir" png "$root/$scene" --size "$size" --mode exact)
rerun=${rerun%%;*}
remerge=$(sbatch --parsable --dependency="afterok:$rerun" --output="$dir/%x-%j.log" \
    deploy/slurm/merge.sbatch "$BEAMSEG" "$dir" 4 png "$work/again.png")
wait_jobs "$rerun" "${remerge%%;*}"
"$same_pixels" "$work/whole.png" "$work/again.png" >&2 || fail "the merge after the re-run differs"

sec() { awk -v a="$1" -v b="$2" 'BEGIN{printf "%.1f s", b - a}'; }
echo "scale-out: boxes-40 $size exact, 4 shards on 1 node ($(nproc) CPUs): $(sec "$t0" "$t1") sharded (submit to merged image)" \
    "vs $(sec "$t1" "$t2") in one process, peak memory $render_peaks per shard vs $(mib "$work/whole.kib");" \
    "cube-mirror 48-frame orbit 512x512 in 3 blocks: $(sec "$t3" "$t4") vs $(sec "$t4" "$t5"), peak $(peaks "$work/frames-sharded.logs") per block;" \
    "merge, frames and the merge after a cancelled and re-run task all equal"

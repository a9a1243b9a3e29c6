#!/usr/bin/env bash
# Mesh-scale measurements (optional; not used by the tests or the build): generated spheres of
# several sizes beside a mirror, segmentation time and peak memory (`beamseg segment`), and
# reference / flat / exact at 1024x1024 (`beamseg bench`, median of REPEAT). Writes
# OUT/mesh-scale.csv; scripts/plot_mesh_scale.py turns it into docs/mesh-scale.png.
# MIN_PIECE_PX (default 1) is the segmentation's floor in both (0: none, as before the floor).
#   scripts/mesh-scale.sh [OUT] [REPEAT] [SIZES...]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-mesh-scale-out}
REPEAT=${2:-1}
shift 2 || true
SIZES=${*:-1000 10000 40000 160000}
BIN=target/release/beamseg
FLOOR=${MIN_PIECE_PX:-1}
cargo build --release --quiet
mkdir -p "$OUT"
echo "triangles,faces,segment_ms,build_ms,pieces,peak_mib,reference_ms,flat_ms,exact_ms,flat_traced,exact_traced,traced_leaves,traced_share,min_piece_px" > "$OUT/mesh-scale.csv"
for n in $SIZES; do
  $BIN mesh sphere --triangles "$n" --out "$OUT/sphere-$n.obj" --scene "$OUT/sphere-$n.toml" >/dev/null
  peak=$( { /usr/bin/time -f "%M" $BIN segment "$OUT/sphere-$n.toml" --size 1024x1024 --min-piece-px "$FLOOR" --stats "$OUT/seg-$n.json" >/dev/null; } 2>&1 | tail -1 )
  $BIN bench "$OUT/sphere-$n.toml" --modes reference,flat,exact --sizes 1024x1024 --min-piece-px "$FLOOR" --repeat "$REPEAT" --out "$OUT/bench-$n" >/dev/null 2>&1
  python3 - "$OUT" "$n" "$peak" "$FLOOR" <<'PY'
import csv, json, sys
out, n, peak, floor = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
seg = json.load(open(f"{out}/seg-{n}.json"))
rows = {r["mode"]: r for r in csv.DictReader(open(f"{out}/bench-{n}/bench.csv"))}
faces = seg.get("faces", "")
with open(f"{out}/mesh-scale.csv", "a") as f:
    f.write(",".join(str(x) for x in [n, faces, round(seg["total_ms"], 2), round(seg["bsp_ms"], 2), seg["leaf_pieces"],
        peak // 1024, rows["reference"]["time_ms_median"], rows["flat"]["time_ms_median"], rows["exact"]["time_ms_median"],
        rows["flat"]["traced"], rows["exact"]["traced"], seg["traced_leaves"], rows["exact"]["traced_share"],
        floor]) + "\n")
PY
  echo "sphere $n done"
done
cat "$OUT/mesh-scale.csv"

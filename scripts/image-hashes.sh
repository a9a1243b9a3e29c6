#!/usr/bin/env bash
# Proves that a change leaves every image bit for bit as it was: renders every shipped and
# stability scene in every mode at a small size and compares the SHA-256 of each PNG's decoded
# pixels (size and RGBA bytes, so that a change of encoder settings does not count) with the
# committed manifest (tests/image-hashes.txt). Needs python3 with Pillow to decode.
#
#   scripts/image-hashes.sh check [BEAMSEG]   # exit 1 and list the images that differ
#   scripts/image-hashes.sh write [BEAMSEG]   # rewrite the manifest (after an intended change)
#
# BEAMSEG defaults to target/release/beamseg (build it first). The hashes depend on the driver:
# the manifest is for Mesa lavapipe as installed by .ci/run; regenerate it with `write` on
# another device or driver version, from the commit before the change, then `check` after it.
set -euo pipefail
cd "$(dirname "$0")/.."
what=${1:-check}
bin=${2:-target/release/beamseg}
manifest=tests/image-hashes.txt
size=96x80
modes="reference flat regions interp exact exact-aa reference-aa"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
out="$tmp/hashes.txt"
pixel_hash() {
  python3 -c 'import hashlib, sys
from PIL import Image
im = Image.open(sys.argv[1]).convert("RGBA")
print(hashlib.sha256(("%dx%d:" % im.size).encode() + im.tobytes()).hexdigest())' "$1"
}
for scene in scenes/*.toml scenes/mesh/*.toml tests/scenes/*.toml; do
  for mode in $modes; do
    png="$tmp/img.png"
    "$bin" render "$scene" --mode "$mode" --size "$size" --out "$png" >/dev/null 2>"$tmp/err" || {
      echo "render failed: $scene $mode" >&2; cat "$tmp/err" >&2; exit 2; }
    printf '%s  %s %s\n' "$(pixel_hash "$png")" "$scene" "$mode" >>"$out"
  done
done
case "$what" in
  write) cp "$out" "$manifest"; echo "wrote $(wc -l <"$manifest") hashes to $manifest" ;;
  check)
    if diff <(sort -k2 "$manifest") <(sort -k2 "$out") >"$tmp/diff"; then
      echo "all $(wc -l <"$out") images are bit for bit the manifest's"
    else
      echo "images that differ from $manifest (< manifest, > now):"; cat "$tmp/diff"; exit 1
    fi ;;
  *) echo "usage: $0 check|write [BEAMSEG]" >&2; exit 2 ;;
esac

"""Plots OUT/mesh-scale.csv (from scripts/mesh-scale.sh) to docs/mesh-scale.png: segmentation time
and peak memory against the triangle count, and each mode's time at 1024x1024 beside the
reference's. Optional (matplotlib); not used by the tests or the build."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

src = sys.argv[1] if len(sys.argv) > 1 else "mesh-scale-out/mesh-scale.csv"
dst = sys.argv[2] if len(sys.argv) > 2 else "docs/mesh-scale.png"
rows = list(csv.DictReader(open(src)))
n = [int(r["triangles"]) for r in rows]
col = lambda k: [float(r[k]) for r in rows]
fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
a.loglog(n, col("segment_ms"), "o-", label="segmentation (ms)")
a.loglog(n, col("build_ms"), "s-", label="visibility structure build (ms)")
a.loglog(n, col("peak_mib"), "^--", label="peak memory of `segment` (MiB)")
a.set_xlabel("sphere triangles")
a.set_title("segmentation vs face count (level 3, one mirror)")
a.grid(True, which="both", alpha=0.3)
a.legend()
for mode, style in [("reference", "k-o"), ("flat", "b-s"), ("exact", "g-^")]:
    label = mode + (" (traced where marked x)" if mode != "reference" else "")
    b.loglog(n, col(f"{mode}_ms"), style, label=label)
    if mode != "reference":
        for x, y, t in zip(n, col(f"{mode}_ms"), [r[f"{mode}_traced"] for r in rows]):
            if t == "true":
                b.plot([x], [y], "rx", markersize=10)
b.set_xlabel("sphere triangles")
b.set_ylabel("ms at 1024x1024 (GPU passes + CPU work)")
b.set_title("modes vs face count, lavapipe")
b.grid(True, which="both", alpha=0.3)
b.legend()
fig.tight_layout()
fig.savefig(dst, dpi=110)
print("wrote", dst)

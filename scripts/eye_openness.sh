#!/bin/sh
# Eye openness (h_e / w_e, paper eq. 15, mean of both eyes) of the 22 points of each method on
# cap13_edit2.mp4, against the hand labels of data/annotations/cap13_edit2.labels.csv: the mean
# over the frames labelled closed and over those labelled open.
# Usage: scripts/eye_openness.sh [BUILD_DIR]   (writes out/eye_openness_*.csv)
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
video=$here/.cache/media/cap13_edit2.mp4
labels=$here/data/annotations/cap13_edit2.labels.csv
mkdir -p "$here/out"
for m in lem dlib ensemble; do
  "$build/bin/slface" annotate "$video" -o "$here/out/eye_openness_$m.eaf" --landmarks "$m" --states none --force --quiet >/dev/null
  awk -F, -v m="$m" '
    FNR == NR { if ($1 == "Eyes") for (f = $2; f <= $3; f++) lab[f] = $4; next }
    FNR == 1 { next }
    { f = FNR - 2; if (!(f in lab) || $5 == "NaN" || $6 == "NaN") next
      o = ($5 + $6) / 2; s[lab[f]] += o; n[lab[f]]++ }
    END { printf "%-9s", m; for (k in n) printf "  %s %.3f (%d frames)", k, s[k] / n[k], n[k]; printf "\n" }' \
    "$labels" "$here/out/eye_openness_${m}_timeseries.csv"
done

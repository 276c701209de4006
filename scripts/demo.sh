#!/usr/bin/env bash
# The main job on the sample video: set-up, then `slface annotate` on franck.mp4 with the
# shipped default models. Writes out/franck.eaf (open it in ELAN; with franck_timeseries.csv and
# franck_tsconf.xml beside it), out/franck.csv and out/franck_timeline.png.
#   scripts/demo.sh
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/scripts/setup.sh"
cd "$here"
mkdir -p out
video=".cache/media/franck.mp4"
# The demo owns out/: a previous demo's files are replaced (--force); nothing else is touched.
"${BUILD_DIR:-build}/bin/slface" annotate "$video" -o out/franck.eaf --csv out/franck.csv \
  --timeline out/franck_timeline.png --force --progress
"${BUILD_DIR:-build}/bin/slface" check-eaf out/franck.eaf
schema="$here/../shared/schemas/EAFv3.0.xsd"
if [ -f "$schema" ]; then xmllint --noout --schema "$schema" out/franck.eaf; fi
echo "outputs: $here/out/franck.eaf (ELAN), $here/out/franck.csv (one row per frame), $here/out/franck_timeline.png"

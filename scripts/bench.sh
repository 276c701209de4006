#!/usr/bin/env bash
# The speed and memory figures of docs/RESULTS.md ("Whole corpora"), on the sample video:
#   scripts/bench.sh [OUT_DIR] [BUILD_DIR]          (default .cache/bench and build)
# 1. franck.mp4 (360x288, 4800 frames) scaled with ffmpeg to 720x576 and 1920x1080 (H.264);
# 2. `slface bench` three times at each size (the baseline timed on every 4th frame at 720x576,
#    every 16th at 1920x1080: its cost per frame does not depend on the frames before),
#    the median of the speed-up over the naive baseline, of the share of decoding speed and of
#    the occlusion model's share of slface's time (slface with it against without it);
# 3. memory: franck.mp4 at 720x576 looped with ffmpeg -stream_loop to 5 and to 64 minutes
#    (BENCH_MEMORY_MINUTES, e.g. "5 64 640" for 11 hours too: 25 more minutes and 2.7 GB),
#    `slface annotate --csv` on each, peak RSS (/usr/bin/time -f %M) and its slope per frame;
# 4. start-up: 8 clips of 100 frames annotated by 8 `slface annotate` calls, then by one
#    `slface batch --jobs 1` and one `slface batch --jobs 2` (models loaded once).
# Installs ffmpeg (Debian) when it is missing. Takes about 25 minutes on 2 cores; run it on a
# quiet machine (everything is timed). Environment: BENCH_RUNS (default 3), BENCH_SIZES
# (default "360x288 720x576 1920x1080"), BENCH_STEPS (default "speed memory startup").
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$here/.cache/bench}"
build="${2:-$here/build}"
slface="$build/bin/slface"
media="$here/.cache/media"
runs="${BENCH_RUNS:-3}"
sizes="${BENCH_SIZES:-360x288 720x576 1920x1080}"
steps="${BENCH_STEPS:-speed memory startup}"
mkdir -p "$out"
[ -x "$slface" ] || { echo "bench: $slface is not built (scripts/setup.sh)" >&2; exit 1; }
if ! command -v ffmpeg >/dev/null 2>&1; then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends ffmpeg >/dev/null
fi

median() { sort -g | awk '{v[NR]=$1} END {print (NR%2 ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2)}'; }

# The sample video at WxH (the original itself at its own size).
video_at() {
  local size="$1" file="$out/franck_$1.mp4"
  if [ "$size" = "360x288" ]; then echo "$media/franck.mp4"; return; fi
  [ -f "$file" ] || ffmpeg -v error -y -i "$media/franck.mp4" -vf "scale=${size/x/:}" -c:v libx264 -preset veryfast \
    -crf 18 -pix_fmt yuv420p "$file"
  echo "$file"
}

if [[ " $steps " == *" speed "* ]]; then
  for size in $sizes; do
    video=$(video_at "$size")
    every=1
    [ "$size" = "720x576" ] && every=4
    [ "$size" = "1920x1080" ] && every=16
    for run in $(seq 1 "$runs"); do
      "$slface" bench "$video" --baseline-every "$every" >"$out/bench_${size}_$run.txt"
    done
    speedup=$(grep -h '^speed-up:' "$out"/bench_"${size}"_*.txt | awk '{print $2}' | tr -d x | median)
    decode=$(grep -h '^of decoding:' "$out"/bench_"${size}"_*.txt | awk '{print $3}' | tr -d % | median)
    occlusion=$(grep -h '^occlusion model:' "$out"/bench_"${size}"_*.txt | awk '{print $3}' | tr -d % | median)
    echo "bench $size: speed-up ${speedup}x the naive baseline, ${decode}% of decoding speed, the occlusion model" \
      "${occlusion}% of slface's time (median of $runs; $out/bench_${size}_*.txt)"
  done
fi

if [[ " $steps " == *" memory "* ]]; then
  base=$(video_at 720x576)
  lengths="${BENCH_MEMORY_MINUTES:-5 64}"
  for minutes in $lengths; do
    long="$out/franck_720x576_${minutes}min.mp4"
    [ -f "$long" ] || ffmpeg -v error -y -stream_loop -1 -i "$base" -t $((minutes * 60)) -c copy "$long"
    /usr/bin/time -f "%M" -o "$out/rss_${minutes}min.txt" "$slface" annotate "$long" -o "$out/long_${minutes}min.eaf" \
      --csv "$out/long_${minutes}min.csv" --force --quiet >/dev/null
    frames=$(($(wc -l <"$out/long_${minutes}min.csv") - 1))
    rm -f "$out/long_${minutes}min.csv" "$out/long_${minutes}min_timeseries.csv"  # hours of rows
    echo "memory ${minutes} min ($frames frames at 720x576): peak RSS $(cat "$out/rss_${minutes}min.txt") KB"
    echo "$frames $(cat "$out/rss_${minutes}min.txt")" >"$out/rss_${minutes}min.frames"
  done
  first=$(echo "$lengths" | awk '{print $1}')
  last=$(echo "$lengths" | awk '{print $NF}')
  read -r f1 r1 <"$out/rss_${first}min.frames"
  read -r f2 r2 <"$out/rss_${last}min.frames"
  awk -v f1="$f1" -v r1="$r1" -v f2="$f2" -v r2="$r2" -v a="$first" -v b="$last" \
    'BEGIN {printf "memory slope %s to %s min: %.0f bytes per frame (%.1f MB per hour at 25 fps); %s min peak is %.1f%% of the %s min one\n", a, b, (r2-r1)*1024/(f2-f1), (r2-r1)*1024/(f2-f1)*90000/1e6, b, 100*r2/r1, a}'
fi

if [[ " $steps " == *" startup "* ]]; then
  clips="$out/clips"
  mkdir -p "$clips"
  for k in $(seq 0 7); do
    [ -f "$clips/clip_$k.mp4" ] || "$build/bin/slface_to_ppm" --clip "$media/franck.mp4" "$clips/clip_$k.mp4" 100 $((k * 500))
  done
  t0=$(date +%s.%N)
  for k in $(seq 0 7); do "$slface" annotate "$clips/clip_$k.mp4" -o "$out/single_$k.eaf" --force --quiet >/dev/null; done
  t1=$(date +%s.%N)
  rm -rf "$out/batch1" "$out/batch2"
  "$slface" batch "$clips" --out-dir "$out/batch1" --jobs 1 --quiet >/dev/null
  t2=$(date +%s.%N)
  "$slface" batch "$clips" --out-dir "$out/batch2" --jobs 2 --quiet >/dev/null
  t3=$(date +%s.%N)
  awk -v a="$t0" -v b="$t1" -v c="$t2" -v d="$t3" 'BEGIN {printf "start-up: 8 clips of 100 frames: 8 annotate calls %.1f s, batch --jobs 1 %.1f s (%.2fx), batch --jobs 2 %.1f s (%.2fx)\n", b-a, c-b, (b-a)/(c-b), d-c, (b-a)/(d-c)}'
fi

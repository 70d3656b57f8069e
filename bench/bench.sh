#!/bin/sh
# make bench: the replay benchmark (../shared/bench/run.py over every shared
# log), then peak memory and instructions per scan on intel moderate.
# BENCH_LEVELS / BENCH_SEEDS narrow the run (defaults: all levels, seed 1).
# $BUILD picks the configuration (make passes it: make FIXED=1 bench).
set -eu
cd "$(dirname "$0")/.."
. bench/common.sh
need_shared run.py mkodo.py
work=${BENCH_WORK:-$build/bench}
mkdir -p "$work"
python3 "$shared/run.py" --levels "${BENCH_LEVELS:-mild,moderate,severe}" --seeds "${BENCH_SEEDS:-1}" \
    --replay "$replay" --work "$work" | tee "$work/table.txt"
# run.py's ms/scan is wall time over the whole process (log parsing and map
# export included); the core's own time per scan, corrections included, is
# stats.csv's time_us: its median and mean per run
python3 - "$work" <<'PY'
import csv, os, statistics, sys
work = sys.argv[1]
print("core time per scan (stats.csv time_us, corrections included): median / mean / p90 ms")
for d in sorted(os.listdir(work)):
    p = os.path.join(work, d, "stats.csv")
    if not os.path.isfile(p) or d in ("rss", "cg"):
        continue
    t = sorted(int(r["time_us"]) for r in csv.DictReader(open(p)))
    if t:
        print("  %-32s %6.2f %6.2f %6.1f" % (d, statistics.median(t) / 1e3, sum(t) / len(t) / 1e3,
                                             t[int(0.9 * len(t))] / 1e3))
PY

log="$work/intel-corrected-moderate-1.log"
[ -f "$log" ] || python3 "$shared/mkodo.py" ../shared/data/carmen/intel-corrected.log.gz moderate 1 "$log" "$work/intel.tum"
scans=$(grep -c '^FLASER' "$log")
if [ -x /usr/bin/time ]; then
    /usr/bin/time -v "$replay" "$log" -o "$work/rss" --quiet 2>"$work/time.txt" >/dev/null
    echo "peak resident memory (intel moderate): $(sed -n 's/.*Maximum resident set size (kbytes): //p' "$work/time.txt") KiB"
else
    echo "peak resident memory: /usr/bin/time not installed (apt-get install time)"
fi
if command -v valgrind >/dev/null 2>&1; then
    valgrind --tool=callgrind --callgrind-out-file="$work/callgrind.out" \
        "$replay" "$log" -o "$work/cg" --quiet >/dev/null 2>"$work/callgrind.txt"
    total=$(sed -n 's/.*Collected : //p' "$work/callgrind.txt")
    slam=$(callgrind_annotate --inclusive=yes "$work/callgrind.out" 2>/dev/null | grep -m1 'fgs_slam_update' | awk '{gsub(",","",$1); print $1}')
    echo "instructions (intel moderate, $scans scans): total $total, per scan $((total / scans)); in fgs_slam_update per scan $(( ${slam:-0} / scans ))"
else
    echo "instructions: valgrind not installed"
fi

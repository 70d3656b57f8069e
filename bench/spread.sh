#!/bin/sh
# make bench-spread: what one build does over many draws. Every shared log at
# every level, data seeds 1..SPREAD_DATA (mkodo's odometry noise, default 10)
# times the GA seeds in SPREAD_GA ("d" = the library's default seed; default
# "d 101 202"): 270 replays by default, two at a time (SPREAD_JOBS). Writes
# one row per replay to $work/runs.txt (a replay that fails or leaves no
# trajectory scores 99, a lost run) and prints bench/spread.py's summary.
# Compare builds with: python3 bench/spread.py A/runs.txt B/runs.txt
# SPREAD_LOGS: the corrected logs to replay (default every shared one).
# A single run.py row is one draw of a chaotic process; see docs/loops.md.
set -eu
cd "$(dirname "$0")/.."
. bench/common.sh
need_shared mkodo.py evalrel.py
work=${SPREAD_WORK:-$build/spread}
logs=${SPREAD_WORK_LOGS:-$work/logs}
data=${SPREAD_DATA:-10}
ga=${SPREAD_GA:-d 101 202}
jobs=${SPREAD_JOBS:-2}
mkdir -p "$work" "$logs"
rm -f "$work"/*/row # rows of an earlier run with other seeds
: >"$work/logs.txt"
for f in ${SPREAD_LOGS:-../shared/data/carmen/*-corrected.log.gz}; do
    name=$(basename "$f" .log.gz)
    for level in mild moderate severe; do
        s=1
        while [ "$s" -le "$data" ]; do
            out="$logs/$name-$level-$s.log"
            [ -f "$out" ] || python3 "$shared/mkodo.py" "$f" "$level" "$s" "$out" "$logs/$name.tum" >/dev/null
            echo "$out" >>"$work/logs.txt"
            s=$((s + 1))
        done
    done
done
for g in $ga; do
    while read -r f; do
        echo "$f $g"
    done <"$work/logs.txt"
done | xargs -P "$jobs" -L 1 sh -c '
    f=$0; g=$1; base=$(basename "$f" .log); name=${base%-*-*}; rest=${base#"$name"-}
    level=${rest%-*}; seed=${rest#*-}; d='"$work"'/$base-$g
    mkdir -p "$d"
    rm -f "$d/trajectory.tum"
    if [ "$g" = d ]; then set -- ; else set -- --seed "$g"; fi
    '"$replay"' "$f" -o "$d" --quiet "$@" >/dev/null 2>"$d/err" || true
    r=$(python3 '"$shared"'/evalrel.py '"$logs"'/$name.tum "$d/trajectory.tum" 2>/dev/null | tail -1)
    case "$r" in coverage*) ;; *) r="coverage 0 local 99 m 99 deg revisit 99 m 99 deg ate 99 m" ;; esac
    echo "${name%-corrected} $level $seed $g $r" >"$d/row"'
cat "$work"/*/row | awk 'NF >= 17 { print $1, $2, $3, $4, $8, $10, $13, $15, $18 }' | sort >"$work/runs.txt"
python3 bench/spread.py "$work/runs.txt"

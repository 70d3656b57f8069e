#!/bin/sh
# Kills fgslam-robot with SIGKILL in the middle of a run (fgslam-sim playing a
# real CARMEN log as the LMS200 and the Pioneer), KILL_ROBOT_ROUNDS times at
# random moments, and checks what it left behind:
#   - its raw log (OUT/robot.log, flushed per scan) holds every scan the
#     simulator had sent up to the kill but the last two (one in flight on
#     the line, one being registered), each as a whole line;
#   - fgslam-replay maps that log again (exit 0), every whole laser line
#     becoming a trajectory pose; a cut last line is named and skipped;
#   - a map the robot had saved (map.pgm, written then renamed) is a whole
#     PGM, and a map snapshot (OUT/*.fgsmap, when the robot writes one) loads.
#
# usage: tests/kill_robot.sh [BIN_DIR]       (run from the project root)
# env:   KILL_ROBOT_LOG (data/aces-corrected.log.gz), KILL_ROBOT_ROUNDS (3),
#        KILL_ROBOT_SPEED (4), KILL_ROBOT_SEED, KILL_ROBOT_KEEP=1 keeps the work dir
# Exit 0 when every round passed.
set -u
BIN=${1:-build/bin}
LOG=${KILL_ROBOT_LOG:-data/aces-corrected.log.gz}
ROUNDS=${KILL_ROBOT_ROUNDS:-3}
SPEED=${KILL_ROBOT_SPEED:-4}
SEED=${KILL_ROBOT_SEED:-$$}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/fgslam-killrobot.XXXXXX") || exit 1
SIM_PID=
ROBOT_PID=
FAILED=0

cleanup() {
    [ -n "$SIM_PID" ] && kill "$SIM_PID" 2>/dev/null
    [ -n "$ROBOT_PID" ] && kill -KILL "$ROBOT_PID" 2>/dev/null
    if [ "${KILL_ROBOT_KEEP:-0}" = 1 ]; then echo "kill_robot: work dir kept: $WORK"; else rm -rf "$WORK"; fi
}
trap cleanup EXIT INT TERM

for b in fgslam-sim fgslam-robot fgslam-replay; do
    [ -x "$BIN/$b" ] || { echo "kill_robot: $BIN/$b missing (make tools first)"; exit 1; }
done
[ -r "$LOG" ] || { echo "kill_robot: log $LOG not readable"; exit 1; }

bad() {
    echo "kill_robot: round $1: FAILED: $2"
    FAILED=1
}

# A whole binary PGM: "P5 W H MAX" then W*H bytes.
pgm_whole() {
    hdr=$(head -c 64 "$1" | tr '\n' ' ' | awk '{ print $1, $2, $3, $4 }')
    set -- "$1" $hdr
    [ "$2" = P5 ] || return 1
    size=$(wc -c < "$1")
    # header: the four fields, each followed by one whitespace byte
    head_len=$(( ${#2} + ${#3} + ${#4} + ${#5} + 4 ))
    [ "$size" -eq $(( head_len + $3 * $4 )) ]
}

round=1
while [ "$round" -le "$ROUNDS" ]; do
    dir="$WORK/r$round"
    mkdir -p "$dir"
    "$BIN/fgslam-sim" "$LOG" --speed "$SPEED" --lms-rate log --link-dir "$dir" --scan-log "$dir/scans.txt" \
        >"$dir/sim.out" 2>"$dir/sim.err" &
    SIM_PID=$!
    i=0
    while [ ! -e "$dir/lms" ] || [ ! -e "$dir/pioneer" ]; do
        i=$((i + 1))
        [ $i -gt 100 ] && { bad "$round" "simulator did not come up"; cat "$dir/sim.err"; exit 1; }
        sleep 0.05
    done
    "$BIN/fgslam-robot" --lms-port "$dir/lms" --pioneer-port "$dir/pioneer" --out "$dir/out" \
        --map-cells 1024 --lms-silence 3 --lms-resolution 1 --kf-distance 0 --kf-angle 0 --save-every 3 \
        2>"$dir/robot.err" &
    ROBOT_PID=$!
    # kill once the robot has logged some scans: between 8 and 30 of them
    want=$(awk -v s=$((SEED + round)) 'BEGIN { srand(s); print 8 + int(rand() * 23) }')
    i=0
    logged() { n=$(grep -c '^FLASER' "$dir/out/robot.log" 2>/dev/null); echo "${n:-0}"; }
    while [ "$(logged)" -lt "$want" ]; do
        i=$((i + 1))
        if [ $i -gt 1200 ] || ! kill -0 "$ROBOT_PID" 2>/dev/null; then
            bad "$round" "the robot logged fewer than $want scans in 60 s"
            cat "$dir/robot.err" | tail -n 5
            break
        fi
        sleep 0.05
    done
    # a random moment inside the next scan period
    sleep "$(awk -v s=$((SEED + 7 * round)) 'BEGIN { srand(s); printf "%.3f", rand() * 0.3 }')"
    kill_t=$(date +%s.%N)
    kill -KILL "$ROBOT_PID" 2>/dev/null
    wait "$ROBOT_PID" 2>/dev/null
    ROBOT_PID=
    kill "$SIM_PID" 2>/dev/null
    wait "$SIM_PID" 2>/dev/null
    SIM_PID=
    # scans on the line before the kill (the simulator's log, by wall time)
    sent=$(awk -v t="$kill_t" '$1 <= t' "$dir/scans.txt" | wc -l)
    cp "$dir/out/robot.log" "$dir/left.log"
    # whole laser lines: those ending in a newline
    whole=$(grep -c '^FLASER' "$dir/left.log")
    cut=0
    if [ -n "$(tail -c 1 "$dir/left.log")" ]; then
        cut=1
        tail -n 1 "$dir/left.log" | grep -q '^FLASER' && whole=$((whole - 1))
    fi
    if [ "$whole" -lt $((sent - 2)) ]; then
        bad "$round" "the simulator had sent $sent scans, the log holds $whole whole ones"
    fi
    if ! "$BIN/fgslam-replay" "$dir/left.log" -o "$dir/replay" --quiet 2>"$dir/replay.err"; then
        bad "$round" "fgslam-replay refused the log: $(tail -n 2 "$dir/replay.err")"
    else
        poses=$(wc -l < "$dir/replay/trajectory.tum")
        rejected=$(grep -c 'rejected' "$dir/replay.err" || true)
        [ "$poses" -eq $((whole - rejected)) ] ||
            bad "$round" "$whole whole laser lines, $rejected rejected, but $poses poses"
        if [ "$cut" -eq 1 ]; then
            grep -q 'truncated last line' "$dir/replay.err" || bad "$round" "the cut last line was not named"
        fi
    fi
    map="absent"
    if [ -e "$dir/out/map.pgm" ]; then
        if pgm_whole "$dir/out/map.pgm"; then map="whole"; else map="damaged"; bad "$round" "map.pgm is not a whole PGM"; fi
    fi
    snap="absent"
    for f in "$dir"/out/*.fgsmap; do
        [ -e "$f" ] || continue
        if "$BIN/fgslam-map" check "$f" 2>"$dir/snap.err"; then snap="loads"; else snap="refused"; bad "$round" "$(cat "$dir/snap.err")"; fi
    done
    echo "kill_robot: round $round: killed after $sent scans sent, log: $whole whole laser lines (last line cut: $cut), replay: ${poses:-?} poses, map.pgm $map, snapshot $snap"
    round=$((round + 1))
done
[ "$FAILED" -eq 0 ] && echo "kill_robot: passed ($ROUNDS rounds)"
exit "$FAILED"

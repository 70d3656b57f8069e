#!/bin/sh
# End-to-end test of the robot loop over real pseudo-terminals:
#   fgslam-sim plays the first E2E_SCANS scans of a real CARMEN log as an
#   LMS200 and a Pioneer; fgslam-robot maps them; its keyframe trajectory
#   must agree with fgslam-replay on the same scans. Then the same with
#   faults injected (corrupted and dropped bytes on both lines, both cables
#   pulled for 2 s, the laser stalled for 3 s): the loop must recover and the
#   map must survive.
#
# usage: tests/e2e_robot.sh [BIN_DIR]        (run from the project root)
# env:   E2E_LOG (default ../shared/data/carmen/intel-corrected.log.gz)
#        E2E_SCANS (40), E2E_SPEED (4), E2E_TOL_M (0.25), E2E_TOL_DEG (3),
#        E2E_FAULT_TOL_M (0.5), E2E_FAULT_TOL_DEG (6), E2E_KEEP=1 keeps the work dir
# Needs python3 for the comparison. Exit 0 when every check passed.
set -u
BIN=${1:-build/bin}
LOG=${E2E_LOG:-../shared/data/carmen/intel-corrected.log.gz}
SCANS=${E2E_SCANS:-40}
SPEED=${E2E_SPEED:-4}
TOL_M=${E2E_TOL_M:-0.25}
TOL_DEG=${E2E_TOL_DEG:-3}
FTOL_M=${E2E_FAULT_TOL_M:-0.5}
FTOL_DEG=${E2E_FAULT_TOL_DEG:-6}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/fgslam-e2e.XXXXXX") || exit 1
FAILED=0
SIM_PID=
ROBOT_PID=

cleanup() {
    [ -n "$SIM_PID" ] && kill "$SIM_PID" 2>/dev/null
    [ -n "$ROBOT_PID" ] && kill "$ROBOT_PID" 2>/dev/null
    if [ "${E2E_KEEP:-0}" = 1 ]; then echo "e2e: work dir kept: $WORK"; else rm -rf "$WORK"; fi
}
trap cleanup EXIT INT TERM

for b in fgslam-sim fgslam-robot fgslam-replay; do
    [ -x "$BIN/$b" ] || { echo "e2e: $BIN/$b missing (make tools first)"; exit 1; }
done
[ -r "$LOG" ] || { echo "e2e: log $LOG not readable"; exit 1; }
command -v python3 >/dev/null || { echo "e2e: python3 needed for the comparison"; exit 1; }

# The same scans for both: the log cut after its SCANS-th laser line.
case "$LOG" in
    *.gz) gzip -dc "$LOG" ;;
    *) cat "$LOG" ;;
esac | awk -v n="$SCANS" '{ print } $1 == "FLASER" || $1 == "ROBOTLASER1" { if (++k >= n) exit }' > "$WORK/short.log"

# The laser variant that matches the log's beams (the simulator resamples otherwise).
BEAMS=$(awk '$1 == "FLASER" { print $2; exit }' "$WORK/short.log")
case "$BEAMS" in
    360|361) RES=0.5 ;;
    *) RES=1 ;;
esac

echo "e2e: fgslam-replay on the first $SCANS scans of $LOG ($BEAMS beams: laser at $RES deg)"
"$BIN/fgslam-replay" "$WORK/short.log" -o "$WORK/replay" --quiet || { echo "e2e: replay failed"; exit 1; }

# run_case NAME "SIM OPTIONS" "ROBOT OPTIONS"
run_case() {
    name=$1
    dir="$WORK/$name"
    mkdir -p "$dir"
    "$BIN/fgslam-sim" "$WORK/short.log" --speed "$SPEED" --lms-rate log --link-dir "$dir" --scan-log "$dir/scans.txt" \
        --capture-lms "$dir/lms.cap" $2 > "$dir/sim.out" 2> "$dir/sim.err" &
    SIM_PID=$!
    i=0
    while [ ! -e "$dir/lms" ] || [ ! -e "$dir/pioneer" ]; do
        i=$((i + 1)); [ $i -gt 100 ] && { echo "e2e: $name: simulator did not come up"; cat "$dir/sim.err"; return 1; }
        sleep 0.05
    done
    "$BIN/fgslam-robot" --lms-port "$dir/lms" --pioneer-port "$dir/pioneer" --out "$dir/out" \
        --map-cells 1024 --lms-silence 3 --lms-resolution "$RES" $3 2> "$dir/robot.err" &
    ROBOT_PID=$!
    wait "$SIM_PID"; sim_rc=$?
    SIM_PID=
    sleep 0.5
    kill -INT "$ROBOT_PID" 2>/dev/null
    wait "$ROBOT_PID"; robot_rc=$?
    ROBOT_PID=
    echo "e2e: $name: simulator exit $sim_rc, robot exit $robot_rc"
    grep -E "^fgslam-sim: (lms|pioneer):" "$dir/sim.err" | sed 's/^/e2e:   /'
    grep -E "^fgslam-robot: .*(iterations|SIPs|keyframes)" "$dir/robot.err" | sed 's/^/e2e:   /'
    [ "$sim_rc" -eq 0 ] && [ "$robot_rc" -eq 0 ]
}

# compare NAME TOL_M TOL_DEG MIN_SHARE: each keyframe is the scan the simulator
# sent closest to its stamp (the scan log: wall time, log time); the replay
# pose of that log scan is the reference. Robust to playback pauses.
compare() {
    python3 - "$WORK/$1/scans.txt" "$WORK/$1/out/trajectory.tum" "$WORK/replay/trajectory.tum" "$2" "$3" "$4" \
        "$SCANS" "$1" <<'EOF'
import math, sys
sent, robot, replay, tol_m, tol_deg, min_share, scans, name = sys.argv[1:9]
tol_m, tol_deg, min_share, scans = float(tol_m), float(tol_deg), float(min_share), int(scans)
sent = [tuple(float(v) for v in l.split()[:2]) for l in open(sent) if l.strip()]
def load(p):
    rows = []
    for line in open(p):
        f = line.split()
        if len(f) == 8:
            t, x, y, qz, qw = float(f[0]), float(f[1]), float(f[2]), float(f[6]), float(f[7])
            rows.append((t, x, y, 2.0 * math.atan2(qz, qw)))
    return rows
rob, rep = load(robot), load(replay)
worst_m = worst_deg = sum_m = 0.0
matched = 0
q0 = None
def compose(a, b):
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2])
for t, x, y, th in rob:
    wall, logt = min(sent, key=lambda s: abs(s[0] - t))
    if abs(wall - t) > 0.3:
        continue  # not a scan the simulator sent (should not happen)
    ref = min(rep, key=lambda r: abs(r[0] - logt))
    if abs(ref[0] - logt) > 1e-3:
        continue
    if q0 is None:
        # the robot's map frame is its first registered scan, which a fault
        # may have made a later one than the replay's first
        q0 = ref[1:]
    x, y, th = compose(q0, (x, y, th))
    matched += 1
    dm = math.hypot(x - ref[1], y - ref[2])
    dd = abs(math.degrees(math.atan2(math.sin(th - ref[3]), math.cos(th - ref[3]))))
    sum_m += dm
    worst_m, worst_deg = max(worst_m, dm), max(worst_deg, dd)
share = matched / float(scans)
print("e2e: %s: %d keyframes, %d matched to replay poses (%.0f%% of %d scans); position error mean %.3f m, "
      "worst %.3f m; heading worst %.2f deg (tolerance %.2f m, %.1f deg)" % (name, len(rob), matched,
      100 * share, scans, sum_m / max(matched, 1), worst_m, worst_deg, tol_m, tol_deg))
sys.exit(0 if share >= min_share and worst_m <= tol_m and worst_deg <= tol_deg else 1)
EOF
}

check() {
    if "$@"; then :; else echo "e2e: FAILED: $*"; FAILED=1; fi
}

# ---- 1: clean lines, every scan registered: must agree with the replay ----
echo "e2e: case clean"
check run_case clean "" "--kf-distance 0 --kf-angle 0"
check compare clean "$TOL_M" "$TOL_DEG" 1.0
check test -s "$WORK/clean/out/map.pgm"
check test -s "$WORK/clean/out/map.yaml"
check test -s "$WORK/clean/out/robot.log"
# the robot's own log maps again on the host
check "$BIN/fgslam-replay" "$WORK/clean/out/robot.log" -o "$WORK/clean/rereplay" --quiet

# ---- 2: faults on both lines; the loop must recover and keep the map ----
echo "e2e: case faults"
check run_case faults "--corrupt-rate 0.0001 --drop-rate 0.00005 --disconnect-after 9 --disconnect-for 2 \
    --stall-after 20 --stall-for 3 --seed 7" "--kf-distance 0 --kf-angle 0"
check test -s "$WORK/faults/out/map.pgm"
check grep -q "handshaking again\|port .* open" "$WORK/faults/robot.err"
# the cable pull: both ports were reopened after it
check test "$(grep -c 'port .* open' "$WORK/faults/robot.err")" -ge 4
check compare faults "$FTOL_M" "$FTOL_DEG" 0.6

# ---- 3: the library's keyframe rule (0.5 m / 15 deg): fewer keyframes, same map ----
echo "e2e: case keyframes"
check run_case keyframes "" ""
check compare keyframes "$TOL_M" "$TOL_DEG" 0.2

if [ "$FAILED" -ne 0 ]; then
    echo "e2e: FAILED (work dir $WORK kept)"
    E2E_KEEP=1
    exit 1
fi
echo "e2e: all checks passed"
exit 0

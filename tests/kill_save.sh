#!/bin/sh
# Kills a process that does nothing but save map snapshots (fgs_snapio_save:
# write, fsync, rename) with SIGKILL at random moments, KILL_ROUNDS times,
# and checks after each kill that the snapshot on disk loads (fgslam-map
# check) and is the last save the process reported, or the one it was
# finishing: old or new, never damaged, never missing. Stale temporary
# files the kills leave are counted and removed by the next saver.
#
# usage: tests/kill_save.sh [BUILD_DIR]      (run from the project root; default build)
# env:   KILL_ROUNDS (200), KILL_MAX_MS (150: longest wait before a kill),
#        KILL_CELLS (1024: map side; with the field, 1.6 MB a save), KILL_SEED,
#        KILL_NAIVE=1: the control experiment, a saver that overwrites the
#        file in place (fopen "wb"): this test must then fail
# Exit 0 when every round passed.
set -u
BUILD=${1:-build}
ROUNDS=${KILL_ROUNDS:-200}
MAX_MS=${KILL_MAX_MS:-150}
CELLS=${KILL_CELLS:-1024}
SEED=${KILL_SEED:-$$}
MAP="$BUILD/bin/fgslam-map"
WORK=$(mktemp -d "${TMPDIR:-/tmp}/fgslam-killsave.XXXXXX") || exit 1
trap 'rm -rf "$WORK"' EXIT

[ -x "$MAP" ] || { echo "kill_save: $MAP missing (make first)"; exit 1; }

# The saver: seq = argv[2], argv[2] + 1, ... (once: argv[3] = 1), each save
# reported on stdout after fgs_snapio_save returned.
cat >"$WORK/saver.c" <<'EOF'
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "snapshot_io.h"

int main(int argc, char **argv)
{
    int32_t cells = (int32_t)atol(getenv("KILL_CELLS") != NULL ? getenv("KILL_CELLS") : "1024");
    size_t n = fgs_grid_bytes_needed(cells, cells);
    uint8_t *mem = malloc(n);
    unsigned long seq = strtoul(argv[2], NULL, 10);
    int once = argc > 3;
    fgs_grid g;
    fgs_pose origin = {FGS_R(-25.6), FGS_R(-25.6), 0};
    char err[256];
    unsigned stale = 0;
    if (mem == NULL || fgs_grid_init(&g, mem, n, cells, cells, FGS_R(0.05), &origin) != FGS_OK) {
        return 1;
    }
    fgs_snapio_remove_stale(argv[1], &stale);
    if (stale > 0) {
        fprintf(stderr, "stale %u\n", stale);
    }
    for (;;) {
        fgs_snapshot_meta m;
        int32_t i;
        /* a different map each time: a diagonal of walls moved by seq */
        for (i = 0; i < cells; i++) {
            fgs_grid_set(&g, i, (int32_t)((i + (int32_t)seq) % cells), (uint8_t)(1 + (seq + (unsigned long)i) % 15));
        }
        m.stamp_us = (int64_t)seq * 1000;
        m.seq = (uint32_t)seq;
        m.flags = FGS_SNAPSHOT_FIELD;
        if (getenv("KILL_NAIVE") != NULL) {
            /* the control experiment: overwrite in place, as a naive saver would */
            uint8_t hdr[FGS_SNAPSHOT_HEADER_BYTES], chunk[4096];
            FILE *f = fopen(argv[1], "wb");
            size_t at, total = fgs_snapshot_bytes(&g, m.flags) - sizeof hdr;
            fgs_snapshot_header(&g, &m, hdr);
            fwrite(hdr, 1, sizeof hdr, f);
            for (at = 0; at < total; at += sizeof chunk) {
                size_t k = total - at < sizeof chunk ? total - at : sizeof chunk;
                fgs_snapshot_payload(&g, m.flags, at, chunk, k);
                fwrite(chunk, 1, k, f);
            }
            fclose(f);
        } else if (fgs_snapio_save(&g, &m, argv[1], err, sizeof err) != FGS_OK) {
            fprintf(stderr, "%s\n", err);
            return 1;
        }
        printf("saved %lu\n", seq);
        fflush(stdout);
        if (once) {
            return 0;
        }
        seq++;
    }
}
EOF
CC=${CC:-cc}
if ! $CC -std=c99 -O2 -D_POSIX_C_SOURCE=200809L -Iinclude -Itools/lib "$WORK/saver.c" "$BUILD/libfgstools.a" \
    "$BUILD/libfgslam.a" ${FGS_SAN:-} -lm -o "$WORK/saver"; then
    echo "kill_save: cannot build the saver"
    exit 1
fi

SNAP="$WORK/map.fgsmap"
export KILL_CELLS="$CELLS"
"$WORK/saver" "$SNAP" 0 once >/dev/null || { echo "kill_save: first save failed"; exit 1; }
last=0 # the newest seq known to be on disk
fail=0
inside=0
awk_rand() { awk -v s="$1" -v m="$MAX_MS" 'BEGIN { srand(s); printf "%.3f", (1 + rand() * m) / 1000 }'; }
round=1
while [ "$round" -le "$ROUNDS" ]; do
    start=$((last + 1))
    "$WORK/saver" "$SNAP" "$start" >"$WORK/out.txt" 2>"$WORK/err.txt" &
    pid=$!
    sleep "$(awk_rand $((SEED + round)))"
    kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
    reported=$(sed -n 's/^saved //p' "$WORK/out.txt" | tail -n 1)
    [ -n "$reported" ] || reported=$last
    if ls "$WORK" | grep -q '^map.fgsmap.tmp.'; then
        inside=$((inside + 1)) # killed between open and rename
    fi
    if ! "$MAP" check "$SNAP" 2>"$WORK/check.txt"; then
        echo "round $round: snapshot refused after the kill: $(cat "$WORK/check.txt")"
        fail=$((fail + 1))
        break
    fi
    seq=$("$MAP" info "$SNAP" | sed -n 's/^seq //p')
    if [ "$seq" != "$reported" ] && [ "$seq" != "$((reported + 1))" ]; then
        echo "round $round: snapshot holds seq $seq, the saver last reported $reported"
        fail=$((fail + 1))
    fi
    if [ "$seq" -lt "$last" ]; then
        echo "round $round: snapshot went back from seq $last to $seq"
        fail=$((fail + 1))
    fi
    last=$seq
    round=$((round + 1))
done
left=$(ls "$WORK" | grep -c '^map.fgsmap.tmp.' || true)
echo "kill_save: $ROUNDS kills, $inside inside a save (temporary file left), last seq $last, $left stale temporaries at the end, $fail failures"
[ "$fail" -eq 0 ]

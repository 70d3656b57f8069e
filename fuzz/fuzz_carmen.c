/* libFuzzer harness: the CARMEN log line parser (tools/lib/carmen.c,
 * fgs_carmen_parse_line), lines fed one by one to one reader so PARAM lines
 * change how later lines are read; every laser record is traced into a
 * small grid at its own odometry pose.
 *
 * Input: text; each '\n'-terminated piece is one line (a NUL ends it early,
 * as it would for a C string). Checked: records carry what the header
 * promises (beam counts, no-return rules, finite stamps), errors come with
 * a message, and a failed line leaves the caller's record untouched. */
#include <math.h>
#include <string.h>

#include "carmen.h"
#include "fgslam/grid.h"
#include "fuzz.h"

static fgs_carmen_record rec, before;
static fgs_grid grid;
static uint8_t grid_mem[1u << 16], grid_before[1u << 16];

static void check_laser(const fgs_carmen_reader *r)
{
    uint16_t i, returns = 0;
    double max_m;
    FUZZ_CHECK(rec.scan.count >= 1 && rec.scan.count <= FGS_MAX_BEAMS);
    FUZZ_CHECK(!fgs_is_bad(rec.scan.angle_step_rad) && rec.scan.angle_step_rad != 0);
    FUZZ_CHECK(isfinite(rec.timestamp) && fabs(rec.timestamp) <= 9.0e12);
    max_m = FGS_TO_DOUBLE(rec.scan.range_max_m);
    for (i = 0; i < rec.scan.count; i++) {
        uint16_t mm = rec.scan.range_mm[i];
        if (mm != FGS_RANGE_NONE) {
            returns++;
            FUZZ_CHECK(mm <= 65534);
            FUZZ_CHECK((double)mm < max_m * 1000.0 + 1.0);
            FUZZ_CHECK(fabs((double)rec.range_m[i] * 1000.0 - (double)mm) <= 1.0 + 1e-4 * mm);
        }
    }
    FUZZ_CHECK(returns == rec.returns);
    (void)r;
    /* odometry of any size: the grid must clip, never write outside (the
     * positions kept below 1000 km, as the SLAM step's jump check would) */
    if (fabs(rec.odom.x) < 1e6 && fabs(rec.odom.y) < 1e6 && fabs(FGS_TO_DOUBLE(rec.scan.mount.x)) < 1e6 &&
        fabs(FGS_TO_DOUBLE(rec.scan.mount.y)) < 1e6 && !fgs_is_bad(rec.scan.mount.theta)) {
        fgs_pose p;
        fgs_grid_update_stats st;
        fgs_result e;
        p.x = FGS_FROM_DOUBLE(rec.odom.x);
        p.y = FGS_FROM_DOUBLE(rec.odom.y);
        p.theta = FGS_FROM_DOUBLE(rec.odom.theta);
        memcpy(grid_before, grid_mem, fgs_grid_bytes_needed(64, 64));
        e = fgs_grid_add_scan(&grid, &p, &rec.scan, &st);
        if (e != FGS_OK) {
            /* refused (a heading beyond float, a laser mounted > 100 m
             * away): then nothing may have changed */
            FUZZ_CHECK(e == FGS_ERR_ARG);
            FUZZ_CHECK(fgs_is_bad(p.theta) || fabs(FGS_TO_DOUBLE(rec.scan.mount.x)) > 100.0 ||
                       fabs(FGS_TO_DOUBLE(rec.scan.mount.y)) > 100.0);
            FUZZ_CHECK(memcmp(grid_before, grid_mem, fgs_grid_bytes_needed(64, 64)) == 0);
        } else {
            FUZZ_CHECK(st.beams_used + st.beams_none <= rec.scan.count);
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fgs_carmen_reader *r = NULL;
    fgs_pose origin = {FGS_R(-3.2), FGS_R(-3.2), 0};
    size_t pos = 0;
    if (fgs_carmen_create(&r, NULL) != FGS_OK) {
        abort();
    }
    /* init once (the kernel table costs more than a parse), cleared per input */
    if (grid.mem == NULL && fgs_grid_init(&grid, grid_mem, sizeof grid_mem, 64, 64, FGS_R(0.1), &origin) != FGS_OK) {
        abort();
    }
    fgs_grid_clear(&grid);
    memset(&rec, 0xA7, sizeof rec);
    while (pos < size) {
        const uint8_t *nl = memchr(data + pos, '\n', size - pos);
        size_t len = nl != NULL ? (size_t)(nl - (data + pos)) + 1u : size - pos;
        char *line = malloc(len + 1); /* exact size: ASan sees any overread */
        bool handled = false;
        fgs_result e;
        if (line == NULL) {
            abort();
        }
        memcpy(line, data + pos, len);
        line[len] = '\0';
        memcpy(&before, &rec, sizeof rec);
        e = fgs_carmen_parse_line(r, line, &rec, &handled);
        if (e != FGS_OK) {
            const char *msg = fgs_carmen_error(r);
            FUZZ_CHECK(msg != NULL && msg[0] != '\0' && strlen(msg) < FGS_CARMEN_ERROR_CHARS);
            FUZZ_CHECK(e == FGS_ERR_PROTO || e == FGS_ERR_FULL);
            FUZZ_CHECK(memcmp(&before, &rec, sizeof rec) == 0);
        } else if (handled && rec.type == FGS_CARMEN_LASER) {
            check_laser(r);
        } else if (handled && rec.type == FGS_CARMEN_PARAM) {
            FUZZ_CHECK(strlen(rec.param_name) < FGS_CARMEN_PARAM_CHARS);
            FUZZ_CHECK(fgs_carmen_max_range(r) > 0.0);
        }
        free(line);
        pos += len;
    }
    fgs_carmen_close(r);
    return 0;
}

/*
 * fgslam-truthcheck: does a log's own pose history agree with its scans?
 *
 *   fgslam-truthcheck LOG [--degrees D] [--scale S] [--quiet]
 *
 * For "corrected" logs whose poses serve as ground truth: every scan k is
 * scored against the map built from scans 0..k-1 at their logged poses, at
 * its own logged pose and on a grid around it (+-15 deg in 1 deg steps,
 * +-0.3 m in 5 cm steps). A scan whose best pose is D deg (default 5) or more
 * away in heading and matches the map clearly better there (match share
 * +0.1) is listed: its logged pose disagrees with the poses before it, and an
 * evaluation against it measures the truth's error as well as the
 * estimate's. Prints one line per flagged scan (index, matches, offset) and a
 * summary with the mean match and fitness at the logged poses. --scale S
 * multiplies every logged position first (about the log's origin): how well
 * the scans fit a truth S times larger, a check of the truth's own scale.
 * Exit codes: 0 ok (flagged or not), 1 usage, 2 input error.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "carmen.h"
#include "fgslam/fitness.h"
#include "fgslam/grid.h"

#define MARGIN_M 40.0
#define RES_M 0.05
#define SEARCH_DEG 15
#define SEARCH_CELLS 6 /* +- 6 x 5 cm */

typedef struct entry {
    fgs_pose pose;
    fgs_scan scan;
} entry;

static fgs_grid grid;
static fgs_fitness fit;

static void usage(FILE *f) { fprintf(f, "usage: fgslam-truthcheck LOG [--degrees D] [--scale S] [--quiet]\n"); }

int main(int argc, char **argv)
{
    const char *path = NULL;
    double degrees = 5.0, scale = 1.0, minx = 1e30, miny = 1e30, maxx = -1e30, maxy = -1e30;
    double sum_match = 0, sum_fitness = 0; /* at the logged poses */
    bool quiet = false;
    entry *e = NULL;
    fgs_carmen_record *rec = malloc(sizeof *rec);
    fgs_carmen_reader *r = NULL;
    char err[256];
    size_t n = 0, cap = 0, k, flagged = 0;
    double x, y;
    void *mem;
    int i, w, h;
    fgs_pose origin = {0, 0, 0};
    if (rec == NULL) {
        fprintf(stderr, "fgslam-truthcheck: out of memory\n");
        return 2;
    }
    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--quiet") == 0) {
            quiet = true;
        } else if (strcmp(argv[i], "--degrees") == 0 && i + 1 < argc) {
            char *end;
            degrees = strtod(argv[++i], &end);
            if (*end != '\0' || !(degrees > 0 && degrees <= SEARCH_DEG)) {
                fprintf(stderr, "fgslam-truthcheck: --degrees takes 0..%d\n", SEARCH_DEG);
                return 1;
            }
        } else if (strcmp(argv[i], "--scale") == 0 && i + 1 < argc) {
            char *end;
            scale = strtod(argv[++i], &end);
            if (*end != '\0' || !(scale >= 0.5 && scale <= 2.0)) {
                fprintf(stderr, "fgslam-truthcheck: --scale takes 0.5..2\n");
                return 1;
            }
        } else if (argv[i][0] == '-' || path != NULL) {
            usage(stderr);
            return 1;
        } else {
            path = argv[i];
        }
    }
    if (path == NULL) {
        usage(stderr);
        return 1;
    }
    if (fgs_carmen_open(&r, path, NULL, err, sizeof err) != FGS_OK) {
        fprintf(stderr, "fgslam-truthcheck: %s\n", err);
        return 2;
    }
    for (;;) {
        fgs_result rc = fgs_carmen_next(r, rec);
        if (rc != FGS_OK) {
            fprintf(stderr, "fgslam-truthcheck: %s (skipped)\n", fgs_carmen_error(r));
            continue;
        }
        if (rec->type == FGS_CARMEN_END) break;
        if (rec->type != FGS_CARMEN_LASER) continue;
        if (n == cap) {
            size_t ncap = cap != 0 ? 2 * cap : 512;
            entry *bigger = realloc(e, ncap * sizeof *e);
            if (bigger == NULL) {
                fprintf(stderr, "fgslam-truthcheck: out of memory after %lu scans; the rest are not checked\n",
                        (unsigned long)n);
                break;
            }
            e = bigger;
            cap = ncap;
        }
        x = rec->odom.x * scale;
        y = rec->odom.y * scale;
        e[n].pose.x = FGS_FROM_DOUBLE(x);
        e[n].pose.y = FGS_FROM_DOUBLE(y);
        e[n].pose.theta = FGS_FROM_DOUBLE(rec->odom.theta);
        e[n].scan = rec->scan;
        if (x < minx) minx = x;
        if (y < miny) miny = y;
        if (x > maxx) maxx = x;
        if (y > maxy) maxy = y;
        n++;
    }
    fgs_carmen_close(r);
    free(rec);
    if (n < 2) {
        fprintf(stderr, "fgslam-truthcheck: %s: fewer than 2 scans\n", path);
        free(e);
        return 2;
    }
    w = (int)((maxx - minx + 2 * MARGIN_M) / RES_M) + 1;
    h = (int)((maxy - miny + 2 * MARGIN_M) / RES_M) + 1;
    if (w > FGS_GRID_MAX_SIDE || h > FGS_GRID_MAX_SIDE) {
        fprintf(stderr, "fgslam-truthcheck: the log spans more than a map holds (%d x %d cells)\n", w, h);
        free(e);
        return 2;
    }
    origin.x = FGS_FROM_DOUBLE(minx - MARGIN_M);
    origin.y = FGS_FROM_DOUBLE(miny - MARGIN_M);
    mem = calloc(1, fgs_grid_bytes_needed(w, h));
    if (mem == NULL ||
        fgs_grid_init_zeroed(&grid, mem, fgs_grid_bytes_needed(w, h), w, h, FGS_R(RES_M), &origin) != FGS_OK) {
        fprintf(stderr, "fgslam-truthcheck: cannot make a %d x %d map\n", w, h);
        free(mem);
        free(e);
        return 2;
    }
    fgs_grid_add_scan(&grid, &e[0].pose, &e[0].scan, NULL);
    for (k = 1; k < n; k++) {
        fgs_pose best = e[k].pose;
        int32_t best_f = INT32_MIN;
        double m0, mb, dth;
        int a, ix, iy;
        fgs_fitness_prepare(&fit, &grid, &e[k].scan, 1);
        for (a = -SEARCH_DEG; a <= SEARCH_DEG; a++) {
            for (ix = -SEARCH_CELLS; ix <= SEARCH_CELLS; ix++) {
                for (iy = -SEARCH_CELLS; iy <= SEARCH_CELLS; iy++) {
                    fgs_pose p = e[k].pose;
                    int32_t f;
                    p.x += FGS_FROM_DOUBLE(ix * RES_M);
                    p.y += FGS_FROM_DOUBLE(iy * RES_M);
                    p.theta = fgs_angle_wrap(p.theta + FGS_DEG((double)a));
                    f = fgs_fitness_eval(&fit, &p);
                    if (f > best_f) {
                        best_f = f;
                        best = p;
                    }
                }
            }
        }
        m0 = FGS_TO_DOUBLE(fgs_fitness_match(&fit, &e[k].pose));
        sum_match += m0;
        sum_fitness += (double)fgs_fitness_eval(&fit, &e[k].pose);
        mb = FGS_TO_DOUBLE(fgs_fitness_match(&fit, &best));
        dth = FGS_TO_DOUBLE(fgs_angle_wrap(best.theta - e[k].pose.theta)) * 57.29577951308232;
        if (fabs(dth) >= degrees && mb >= m0 + 0.1) {
            flagged++;
            if (!quiet) {
                printf("scan %lu: match %.3f at its pose, %.3f at %+.1f deg %+.2f %+.2f m\n", (unsigned long)k, m0, mb,
                       dth, FGS_TO_DOUBLE(best.x - e[k].pose.x), FGS_TO_DOUBLE(best.y - e[k].pose.y));
            }
        }
        fgs_grid_add_scan(&grid, &e[k].pose, &e[k].scan, NULL);
    }
    printf("%s: %lu of %lu scans fit the map of the scans before them better %.0f deg or more away from their pose\n",
           path, (unsigned long)flagged, (unsigned long)(n - 1), degrees);
    printf("at the logged poses (scale %.4f): mean match %.4f, mean fitness %.1f\n", scale,
           sum_match / (double)(n - 1), sum_fitness / (double)(n - 1));
    free(mem);
    free(e);
    return 0;
}

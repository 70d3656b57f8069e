/* Replay of a real excerpt (ACES, data/): real ranges, simulated wheel
 * odometry, registration must stay close to the corrected poses. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "carmen.h"
#include "fgslam/slam.h"
#include "loopdiag.h"
#include "slam_internal.h"

#define SCANS 150
#define LOOP_SCANS 275 /* ACES: back at the start after ~250 scans */
#define LOG "data/aces-corrected.log.gz"

static fgs_carmen_record rec;
static fgs_slam slam;
static double truth[LOOP_SCANS][3], est[LOOP_SCANS][3];
static uint32_t anchor[LOOP_SCANS];
static fgs_pose anchor_rel[LOOP_SCANS];

static double wrap(double a) { return atan2(sin(a), cos(a)); }

/* Odometry with 3 % scale error, a heading drift of 0.02 rad/m and noise
 * (seeded): the kind of error the predictor is built for. */
static void corrupt(const double *prev_t, const double *cur_t, double *odom, fgs_rng *rng)
{
    double c = cos(prev_t[2]), s = sin(prev_t[2]);
    double dx = cur_t[0] - prev_t[0], dy = cur_t[1] - prev_t[1];
    double fx = c * dx + s * dy, fy = -s * dx + c * dy, dth = wrap(cur_t[2] - prev_t[2]);
    double d = hypot(fx, fy);
    double n1 = FGS_TO_DOUBLE(fgs_rng_sym(rng)), n2 = FGS_TO_DOUBLE(fgs_rng_sym(rng));
    double ofx = fx * 1.03 + 0.03 * d * n1, ofy = fy * 1.03, odth = dth * 1.03 + 0.02 * d + 0.02 * n2;
    double oc = cos(odom[2]), os = sin(odom[2]);
    odom[0] += oc * ofx - os * ofy;
    odom[1] += os * ofx + oc * ofy;
    odom[2] = wrap(odom[2] + odth);
}

/* Mean error of consecutive relative motions (the bench's "local" figure). */
static void local_error(double (*a)[3], double (*b)[3], int n, double *m, double *deg)
{
    int i;
    *m = 0;
    *deg = 0;
    for (i = 0; i + 1 < n; i++) {
        double ct = cos(a[i][2]), st = sin(a[i][2]), ce = cos(b[i][2]), se = sin(b[i][2]);
        double tx = ct * (a[i + 1][0] - a[i][0]) + st * (a[i + 1][1] - a[i][1]);
        double ty = -st * (a[i + 1][0] - a[i][0]) + ct * (a[i + 1][1] - a[i][1]);
        double ex = ce * (b[i + 1][0] - b[i][0]) + se * (b[i + 1][1] - b[i][1]);
        double ey = -se * (b[i + 1][0] - b[i][0]) + ce * (b[i + 1][1] - b[i][1]);
        *m += hypot(tx - ex, ty - ey);
        *deg += fabs(wrap((a[i + 1][2] - a[i][2]) - (b[i + 1][2] - b[i][2]))) * 57.29578;
    }
    *m /= n - 1;
    *deg /= n - 1;
}

static uint32_t ga_seed = 1;
static bool snaps_on = true; /* registration jumps onto old keyframes' map spread as loops (the default) */
static unsigned snapped;     /* how many, the last run */
static int snap_scan;        /* the first one's scan, -1 if none */

static int cmp_double(const void *a, const void *b)
{
    double d = *(const double *)a - *(const double *)b;
    return d < 0 ? -1 : (d > 0 ? 1 : 0);
}

/* The final map holds every keyframe: at its final pose, the share of a
 * keyframe's end points that land on an occupied cell or next to one
 * (mean over the keyframes, and the worst one). */
static double kf_share_mean, kf_share_worst;
static void map_holds_keyframes(double *mean, double *worst)
{
    static fgs_scan ks;
    const fgs_grid *g = fgs_slam_map(&slam);
    uint32_t k, n = fgs_slam_keyframe_count(&slam);
    *mean = 0;
    *worst = 1;
    for (k = 0; k < n; k++) {
        const fgs_keyframe *kf = fgs_slam_keyframe(&slam, k);
        int i, hit = 0, all = 0;
        double c = cos(FGS_TO_DOUBLE(kf->pose.theta)), sn = sin(FGS_TO_DOUBLE(kf->pose.theta)), share;
        fgs_kf_scan(kf, &ks);
        for (i = 0; i < ks.count; i++) {
            double a, r, lx, ly;
            int32_t ix, iy;
            if (ks.range_mm[i] == FGS_RANGE_NONE) continue;
            a = FGS_TO_DOUBLE(ks.mount.theta + ks.angle_min_rad) + i * FGS_TO_DOUBLE(ks.angle_step_rad);
            r = ks.range_mm[i] / 1000.0;
            lx = FGS_TO_DOUBLE(ks.mount.x) + r * cos(a);
            ly = FGS_TO_DOUBLE(ks.mount.y) + r * sin(a);
            if (!fgs_grid_world_to_cell(g, FGS_FROM_DOUBLE(FGS_TO_DOUBLE(kf->pose.x) + c * lx - sn * ly),
                                        FGS_FROM_DOUBLE(FGS_TO_DOUBLE(kf->pose.y) + sn * lx + c * ly), &ix, &iy)) {
                continue;
            }
            all++;
            {
                /* on the wall: its cell or a neighbour occupied (a wall is
                 * about a cell thick, and the beams that pass one graze it) */
                int dx, dy, on = 0;
                for (dy = -1; dy <= 1 && !on; dy++)
                    for (dx = -1; dx <= 1 && !on; dx++) on = fgs_grid_state(g, ix + dx, iy + dy) == FGS_CELL_OCCUPIED;
                hit += on;
            }
        }
        share = all > 0 ? (double)hit / all : 1.0;
        *mean += share / n;
        if (share < *worst) *worst = share;
    }
}

static int run_n(int scans, bool odometry_only, bool loops, double *m, double *deg)
{
    fgs_carmen_reader *r = NULL;
    fgs_slam_config cfg;
    fgs_rng rng;
    double odom[3] = {3.0, -2.0, 0.5};
    void *mem;
    size_t bytes;
    int n = 0;
    unsigned long clipped = 0, used = 0;
    char err[160];
    fgs_slam_config_default(&cfg);
    /* ACES spans 43 m from the start, which is the map's centre: at 1600
     * cells (40 m a side from it) scans near the far end were cut at the
     * map edge and the excerpt drifted metres before its loop */
    cfg.map_width = cfg.map_height = 2048;
    cfg.keyframes = (uint32_t)scans;
    cfg.odometry_only = odometry_only;
    cfg.seed = ga_seed;
    cfg.loop.enabled = loops;
    if (!snaps_on) cfg.loop.snap_m = 0;
    snapped = 0;
    snap_scan = -1;
    bytes = fgs_slam_bytes_needed(&cfg);
    mem = malloc(bytes);
    assert_non_null(mem);
    assert_int_equal(fgs_slam_init(&slam, &cfg, mem, bytes), FGS_OK);
    assert_int_equal(fgs_carmen_open(&r, LOG, NULL, err, sizeof err), FGS_OK);
    fgs_rng_seed(&rng, 7);
    while (n < scans && fgs_carmen_next(r, &rec) == FGS_OK && rec.type != FGS_CARMEN_END) {
        fgs_pose o, out;
        if (rec.type != FGS_CARMEN_LASER) continue;
        truth[n][0] = rec.odom.x; /* corrected log: odometry fields are the truth */
        truth[n][1] = rec.odom.y;
        truth[n][2] = rec.odom.theta;
        if (n > 0) corrupt(truth[n - 1], truth[n], odom, &rng);
        o.x = FGS_FROM_DOUBLE(odom[0]);
        o.y = FGS_FROM_DOUBLE(odom[1]);
        o.theta = FGS_FROM_DOUBLE(odom[2]);
        assert_int_equal(fgs_slam_update(&slam, &o, &rec.scan, &out), FGS_OK);
        {
            const fgs_loop_event *e = loopdiag_event(&slam);
            if (e != NULL && e->verdict == FGS_LOOP_SNAPPED && snapped++ == 0) snap_scan = (int)e->scan_id;
        }
        clipped += fgs_slam_last_step(&slam)->map.beams_clipped;
        used += fgs_slam_last_step(&slam)->map.beams_used;
        anchor[n] = fgs_slam_last_step(&slam)->anchor_id;
        anchor_rel[n] = fgs_slam_last_step(&slam)->anchor_rel;
        est[n][0] = FGS_TO_DOUBLE(out.x);
        est[n][1] = FGS_TO_DOUBLE(out.y);
        est[n][2] = FGS_TO_DOUBLE(out.theta);
        n++;
    }
    fgs_carmen_close(r);
    fgs_slam_finish(&slam);
    {
        /* the final (possibly corrected) poses: each scan's keyframe's
         * composed with the scan's pose relative to it */
        int i;
        for (i = 0; i < n; i++) {
            fgs_pose p;
            assert_int_equal(fgs_slam_scan_pose(&slam, anchor[i], &anchor_rel[i], &p), FGS_OK);
            est[i][0] = FGS_TO_DOUBLE(p.x);
            est[i][1] = FGS_TO_DOUBLE(p.y);
            est[i][2] = FGS_TO_DOUBLE(p.theta);
        }
    }
    map_holds_keyframes(&kf_share_mean, &kf_share_worst);
    free(mem);
    if (!odometry_only) {
        assert_true(clipped * 1000 <= used); /* the map holds the excerpt (odometry's skewed long beams may not) */
    }
    local_error(truth, est, n, m, deg);
    print_message("%s: %d scans, local error %.4f m %.3f deg\n", odometry_only ? "odometry" : "fgslam", n, *m,
                  *deg);
    return n;
}

static int run(bool odometry_only, double *m, double *deg) { return run_n(SCANS, odometry_only, false, m, deg); }

/* Mean error of relative poses between scans at least 30 apart that see the
 * same place (truth within 2 m and 30 deg): the bench's "revisit" figure. */
static double revisit_error(int n)
{
    double sum = 0;
    int i, j, pairs = 0;
    for (i = 0; i < n; i++) {
        for (j = i + 30; j < n; j++) {
            double dx = truth[j][0] - truth[i][0], dy = truth[j][1] - truth[i][1];
            double dth = wrap(truth[j][2] - truth[i][2]);
            double ct = cos(truth[i][2]), st = sin(truth[i][2]), ce = cos(est[i][2]), se = sin(est[i][2]);
            double ex = est[j][0] - est[i][0], ey = est[j][1] - est[i][1];
            if (hypot(dx, dy) > 2.0 || fabs(dth) > 0.5236) continue;
            sum += hypot((ct * dx + st * dy) - (ce * ex + se * ey), (-st * dx + ct * dy) - (-se * ex + ce * ey));
            pairs++;
        }
    }
    assert_true(pairs > 0);
    if (getenv("FGS_TEST_VERBOSE")) {
        FILE *a = fopen("/tmp/rr_truth.tum", "w"), *b = fopen("/tmp/rr_est.tum", "w");
        for (i = 0; i < n; i++) {
            fprintf(a, "%d 0 %f %f 0 0 0 %f %f\n", i, truth[i][0], truth[i][1], sin(truth[i][2] / 2), cos(truth[i][2] / 2));
            fprintf(b, "%d 0 %f %f 0 0 0 %f %f\n", i, est[i][0], est[i][1], sin(est[i][2] / 2), cos(est[i][2] / 2));
        }
        fclose(a);
        fclose(b);
    }
    return sum / pairs;
}

/* Position error of the step into scan k (relative motion, final poses). */
static double step_error(int k)
{
    double ct = cos(truth[k - 1][2]), st = sin(truth[k - 1][2]), ce = cos(est[k - 1][2]), se = sin(est[k - 1][2]);
    double tx = truth[k][0] - truth[k - 1][0], ty = truth[k][1] - truth[k - 1][1];
    double ex = est[k][0] - est[k - 1][0], ey = est[k][1] - est[k - 1][1];
    return hypot((ct * tx + st * ty) - (ce * ex + se * ey), (-st * tx + ct * ty) - (-se * ex + ce * ey));
}

#define LOOP_SEEDS 5

/* The median over GA seeds (FGS_TEST_SEED moves the window): one run is a
 * draw of the GA, the loop accepted at one seed and missed at another. */
static void test_loop_closure_on_the_real_aces_loop(void **state)
{
    double m, deg, with[LOOP_SEEDS], local[LOOP_SEEDS], without[LOOP_SEEDS], snap_with = 0, snap_without = 0;
    unsigned snap_runs = 0;
    uint32_t first = loopdiag_first_seed();
    int i;
    (void)state;
    if (getenv("FGS_TEST_SKIP") != NULL && strstr(getenv("FGS_TEST_SKIP"), "test_loop_closure_on_the_real_aces_loop")) {
        skip(); /* CI under an emulator, where this costs minutes and is not counted */
    }
    for (i = 0; i < LOOP_SEEDS; i++) {
        ga_seed = first + (uint32_t)i;
        assert_int_equal(run_n(LOOP_SCANS, false, false, &m, &deg), LOOP_SCANS);
        without[i] = revisit_error(LOOP_SCANS);
        assert_int_equal(run_n(LOOP_SCANS, false, true, &local[i], &deg), LOOP_SCANS);
        with[i] = revisit_error(LOOP_SCANS);
        print_message("ACES seed %u: final map holds the keyframes: %.3f of their end points on occupied cells, "
                      "worst keyframe %.3f\n",
                      (unsigned)ga_seed, kf_share_mean, kf_share_worst);
        assert_true(kf_share_mean >= 0.9);
        assert_true(kf_share_worst >= 0.5);
        print_message("ACES %d scans, seed %u: revisit error %.4f m with loops (%u loops accepted, %u snaps), %.4f m "
                      "without\n",
                      LOOP_SCANS, (unsigned)ga_seed, with[i], (unsigned)slam_stats(&slam).loop.accepted, snapped, without[i]);
        if (snapped > 0) {
            /* the same run with the jump left in the chain: a kink there */
            int k = snap_scan;
            double spread = step_error(k), kink;
            snaps_on = false;
            assert_int_equal(run_n(LOOP_SCANS, false, true, &m, &deg), LOOP_SCANS);
            snaps_on = true;
            kink = step_error(k);
            print_message("ACES seed %u: the registration jumped onto the old map at scan %d: step error there %.3f m "
                          "spread along the loop, %.3f m left in the chain\n",
                          (unsigned)ga_seed, k, spread, kink);
            snap_runs++;
            snap_with += spread;
            snap_without += kink;
        }
    }
    ga_seed = 1;
    {
        double mw = 0, mo = 0;
        for (i = 0; i < LOOP_SEEDS; i++) {
            mw += with[i] / LOOP_SEEDS;
            mo += without[i] / LOOP_SEEDS;
        }
        qsort(with, LOOP_SEEDS, sizeof with[0], cmp_double);
        qsort(local, LOOP_SEEDS, sizeof local[0], cmp_double);
        qsort(without, LOOP_SEEDS, sizeof without[0], cmp_double);
        print_message("ACES %d scans: revisit error with loops median %.4f m, worst %.4f m, mean %.4f m; without "
                      "median %.4f m, worst %.4f m, mean %.4f m\n",
                      LOOP_SCANS, with[LOOP_SEEDS / 2], with[LOOP_SEEDS - 1], mw, without[LOOP_SEEDS / 2],
                      without[LOOP_SEEDS - 1], mo);
        /* Without loops some seeds drift 0.3-1 m along the corridors (3 %
         * odometry scale the scans cannot see there); the loop must pull
         * every run back, and never cost the runs that did not drift. */
        assert_true(with[LOOP_SEEDS / 2] < 0.07); /* float 0.042, fixed 0.053 m */
        assert_true(with[LOOP_SEEDS - 1] < 0.25);
        assert_true(without[LOOP_SEEDS / 2] > 0.1); /* the excerpt needs its loop closed: 0.40 / 0.80 m */
        assert_true(mw <= mo + 0.015);
        assert_true(local[LOOP_SEEDS / 2] < 0.045); /* and the local error stays low */
    }
    if (snap_runs > 0) {
        /* a jump spread along the loop leaves no kink at its scan */
        assert_true(snap_with < 0.5 * snap_without);
    }
}

static void test_registration_stays_close_to_corrected_poses(void **state)
{
    double m, deg;
    (void)state;
    assert_int_equal(run(false, &m, &deg), SCANS);
    /* the position bound alone would not tell it from the odometry (0.019 m
     * both: the corrupted steps are mostly turns); the heading does */
    assert_true(m < 0.025);  /* float 0.0181, fixed 0.0187 m */
    assert_true(deg < 0.4);  /* 0.249 / 0.263 deg; odometry alone 1.09 */
}

static void test_the_bound_is_one_odometry_alone_misses(void **state)
{
    double m, deg;
    (void)state;
    assert_int_equal(run(true, &m, &deg), SCANS);
    assert_true(deg > 0.4); /* misses the registration's heading bound above */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_registration_stays_close_to_corrected_poses),
        cmocka_unit_test(test_the_bound_is_one_odometry_alone_misses),
        cmocka_unit_test(test_loop_closure_on_the_real_aces_loop),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

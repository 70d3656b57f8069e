/* (issue 18) The backstops of registration and loop closure, each on a
 * synthetic world where that one safeguard decides the outcome: switched
 * off (bench/mutations.txt), the test fails. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

#include "fgslam/slam.h"
#include "loopdiag.h"
#include "synth.h"

#define PI 3.14159265358979323846

static fgs_slam slam;
static fgs_scan scan;
static synth_world world;
static uint8_t *mem;

static bool verbose(void) { return getenv("FGS_TEST_VERBOSE") != NULL; }

/* A slam on a map of `cells` x `cells` at 5 cm with the defaults, then
 * whatever tune() changes. */
static void start(int32_t cells, uint32_t seed, void (*tune)(fgs_slam_config *))
{
    fgs_slam_config cfg;
    size_t n;
    fgs_slam_config_default(&cfg);
    cfg.map_width = cfg.map_height = cells;
    cfg.keyframes = 1024;
    cfg.seed = seed;
    if (tune != NULL) tune(&cfg);
    n = fgs_slam_bytes_needed(&cfg);
    free(mem);
    mem = calloc(1, n);
    assert_non_null(mem);
    cfg.zeroed_buffer = true;
    assert_int_equal(fgs_slam_init(&slam, &cfg, mem, n), FGS_OK);
}

static int teardown(void **state)
{
    (void)state;
    free(mem);
    mem = NULL;
    return 0;
}

/* The robot's true pose and its odometry (any frame). */
typedef struct walker {
    double tx, ty, tt, ox, oy, ot;
    int steps;
    double range_m, noise_m;
} walker;

/* One scan at the true pose, registered with the odometry as it is. */
static const fgs_slam_step_info *feed(walker *w)
{
    fgs_pose odom;
    odom.x = FGS_FROM_DOUBLE(w->ox);
    odom.y = FGS_FROM_DOUBLE(w->oy);
    odom.theta = FGS_FROM_DOUBLE(w->ot);
    synth_scan(&world, w->tx, w->ty, w->tt, 181, w->range_m, w->noise_m, (uint32_t)w->steps + 1, &scan);
    scan.stamp_us = (int64_t)(w->steps + 1) * 1000000;
    assert_int_equal(fgs_slam_update(&slam, &odom, &scan, NULL), FGS_OK);
    w->steps++;
    return fgs_slam_last_step(&slam);
}

/* Moves ds along the heading then turns dth; the odometry sees ds * scale
 * and dth + drift_per_m * ds. */
static void move(walker *w, double ds, double dth, double scale, double drift_per_m)
{
    double ods = ds * scale, odth = dth + drift_per_m * ds;
    w->tx += ds * cos(w->tt + dth / 2);
    w->ty += ds * sin(w->tt + dth / 2);
    w->tt += dth;
    w->ox += ods * cos(w->ot + odth / 2);
    w->oy += ods * sin(w->ot + odth / 2);
    w->ot += odth;
}

static double pos_err(const walker *w, const fgs_pose *p, double x0, double y0)
{
    return hypot(FGS_TO_DOUBLE(p->x) - (w->tx - x0), FGS_TO_DOUBLE(p->y) - (w->ty - y0));
}

static int cmp_double(const void *a, const void *b)
{
    double d = *(const double *)a - *(const double *)b;
    return d < 0 ? -1 : (d > 0 ? 1 : 0);
}

static double median_of(double *v, int n)
{
    qsort(v, (size_t)n, sizeof v[0], cmp_double);
    return v[n / 2];
}

/* ---- the near-heading re-sweep (src/slam.c, recover) --------------------
 * A corridor that is point-symmetric about a point C: turned round about C,
 * it is the same corridor. The robot walks up it and is pushed (the
 * odometry sees none of it) so that the pose the odometry predicts is the
 * true pose turned round about C: the all-round sweep of the recovery finds
 * the corridor as well there, facing back, as where the robot is (the
 * scan's match is 0.97 there, 0.91-0.97 at the truth: FGS_TEST_VERBOSE),
 * and the GA takes the turned-round pose in about a third of the runs. A
 * push cannot turn the robot round: the re-sweep within 90 deg of the last
 * heading finds the true pose, matching about as well, and takes it. */
#define SYM_C 0.0
#define SYM_PUSH_M 0.8 /* along the corridor; and 0.6 m across it */

static void sym_corridor(void)
{
    static const double at[] = {0.7, 1.9, 3.4, 4.3, 6.1, 7.0, 8.8, 10.2};
    size_t k;
    synth_clear(&world);
    synth_segment(&world, -14, -1, 14, -1);
    synth_segment(&world, -14, 1, 14, 1);
    synth_segment(&world, -14, -1, -14, 1);
    synth_segment(&world, 14, -1, 14, 1);
    for (k = 0; k < sizeof at / sizeof at[0]; k++) {
        /* a fin at (C + a, +1) and its twin at (C - a, -1) */
        synth_segment(&world, SYM_C + at[k], 1.0, SYM_C + at[k], 0.7);
        synth_segment(&world, SYM_C - at[k], -1.0, SYM_C - at[k], -0.7);
    }
}


/* A quarter turn (dir +1 left, -1 right) in three steps on the spot. */
static void quarter(walker *w, int dir)
{
    int i;
    for (i = 0; i < 3; i++) {
        move(w, 0.0, dir * PI / 6, 1.0, 0);
        feed(w);
    }
}

/* n steps of 0.2 m along the heading. */
static void ahead(walker *w, int n)
{
    int i;
    for (i = 0; i < n; i++) {
        move(w, 0.2, 0, 1.0, 0);
        feed(w);
    }
}

/* Turns round to the right onto the line 0.6 m to the right. */
static void turn_over(walker *w)
{
    quarter(w, -1);
    ahead(w, 3);
    quarter(w, -1);
}

/* One run: the map is drawn by a pass up the corridor 0.3 m left of its
 * centre line and one back 0.3 m right of it, from C - L to C + L (the
 * passes are each other's image turned round about C); then up again on
 * the first line, and the push, 0.6 m to the right and SYM_PUSH_M on. Returns
 * the position error on the push's scan and the worst of the scans after
 * it; *recovered: the recovery's pose taken. */
static void sym_run(uint32_t seed, double *at_push, double *after, bool *recovered)
{
    enum { L_STEPS = 40 }; /* 8 m */
    walker w;
    int i;
    double x0, y0;
    const fgs_slam_step_info *si;
    sym_corridor();
    start(800, seed, NULL);
    w.tx = w.ox = SYM_C - 0.2 * L_STEPS;
    w.ty = w.oy = 0.3;
    w.tt = w.ot = 0;
    w.steps = 0;
    w.range_m = 6.0;
    w.noise_m = 0.01;
    x0 = w.tx;
    y0 = w.ty;
    feed(&w);
    ahead(&w, 2 * L_STEPS);
    turn_over(&w);
    ahead(&w, 2 * L_STEPS);
    turn_over(&w);
    /* the push lands at C + (SYM_PUSH_M / 2, -0.3), the odometry's
     * prediction at C - (SYM_PUSH_M / 2, -0.3): there, turned round, is the
     * same corridor */
    while (w.tx < SYM_C - SYM_PUSH_M / 2 - 0.25) ahead(&w, 1);
    w.ty -= 0.6;
    move(&w, 0.2, 0, 1.0, 0);
    w.tx += SYM_PUSH_M;
    if (verbose()) {
        static fgs_fitness f;
        fgs_pose t, tw;
        t.x = FGS_FROM_DOUBLE(w.tx - x0);
        t.y = FGS_FROM_DOUBLE(w.ty - y0);
        t.theta = 0;
        tw.x = FGS_FROM_DOUBLE(2 * SYM_C - w.tx - x0);
        tw.y = FGS_FROM_DOUBLE(-w.ty - y0);
        tw.theta = FGS_FROM_DOUBLE(PI);
        synth_scan(&world, w.tx, w.ty, w.tt, 181, w.range_m, w.noise_m, 999, &scan);
        fgs_fitness_prepare(&f, fgs_slam_map(&slam), &scan, 1);
        print_message("match at the truth %.3f, at its twin %.3f\n", FGS_TO_DOUBLE(fgs_fitness_match(&f, &t)),
                      FGS_TO_DOUBLE(fgs_fitness_match(&f, &tw)));
    }
    si = feed(&w);
    *recovered = si->recovered;
    *at_push = pos_err(&w, &si->pose, x0, y0);
    if (verbose()) {
        print_message("push: truth %.2f %.2f, registered %.2f %.2f %.1f deg, match %.2f, recovery %d/%d\n",
                      w.tx - x0, w.ty - y0, FGS_TO_DOUBLE(si->pose.x), FGS_TO_DOUBLE(si->pose.y),
                      FGS_TO_DOUBLE(si->pose.theta) * 180 / PI, FGS_TO_DOUBLE(si->match), (int)si->recovery_tried,
                      (int)si->recovered);
    }
    *after = 0;
    for (i = 0; i < 5; i++) {
        double e;
        move(&w, 0.2, 0, 1.0, 0);
        si = feed(&w);
        e = pos_err(&w, &si->pose, x0, y0);
        if (e > *after) *after = e;
    }
}

static void test_a_push_into_a_corridor_seen_turned_round_is_recovered(void **state)
{
    enum { RUNS = 9 };
    double at_push[RUNS], after[RUNS];
    int i, taken = 0;
    (void)state;
    for (i = 0; i < RUNS; i++) {
        bool rec;
        sym_run(loopdiag_first_seed() + (uint32_t)i, &at_push[i], &after[i], &rec);
        taken += rec;
        print_message("turned-round corridor, seed %u: error %.3f m on the push's scan, worst %.3f m after; "
                      "recovery %s\n",
                      (unsigned)(loopdiag_first_seed() + (uint32_t)i), at_push[i], after[i], rec ? "taken" : "not taken");
    }
    /* every run (90 of 90 over seeds 1-90); with the re-sweep off, the
     * all-round search's turned-round pose is refused and the push stays
     * unrecovered in 1-6 runs of every 9 (seeds 1-90) */
    assert_int_equal(taken, RUNS);
    assert_true(median_of(at_push, RUNS) < 0.15);
    assert_true(median_of(after, RUNS) < 0.15);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_a_push_into_a_corridor_seen_turned_round_is_recovered, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* Loop closure on synthetic worlds: a square corridor loop, a figure eight,
 * and a featureless corridor that must not close falsely. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <cmocka.h>

#include "fgslam/slam.h"
#include "loopdiag.h"
#include "slam_internal.h"
#include "synth.h"

#define MAX_STEPS 700
static fgs_slam slam;
static fgs_scan scan;
static synth_world world;
static uint8_t *mem;
static double truth[MAX_STEPS][3];
static fgs_pose est[MAX_STEPS];
static uint32_t anchor[MAX_STEPS];
static fgs_pose anchor_rel[MAX_STEPS];
static fgs_pose registered[MAX_STEPS];
static int steps;
static uint32_t accepted_match[16]; /* matched keyframe of each accepted loop this run */
static int accepted_n;
static int blind; /* scans after the first registered with a match of 0 (an empty map) */
static double range_m = 25;
static int32_t map_cells = 800; /* 40 m, centred on the first pose */
static uint32_t run_seed = 1;
static uint32_t store_capacity = MAX_STEPS; /* keyframe store */

/* One run's figures, for the median over GA seeds: a single run is one
 * draw of the GA (a loop accepted at one seed is missed at another). */
typedef struct outcome {
    double mean_m, mean_deg, worst_m, worst_deg;
    unsigned accepted, corrections, blind;
    bool inner, outer; /* figure eight: a loop accepted against the first pass of the shared corridor / the start */
} outcome;

#define SEEDS 9

static int cmp_double(const void *a, const void *b)
{
    double d = *(const double *)a - *(const double *)b;
    return d < 0 ? -1 : (d > 0 ? 1 : 0);
}

typedef enum field { MEAN_M, WORST_M, WORST_DEG } field;

static double pick(const outcome *o, field f)
{
    return f == MEAN_M ? o->mean_m : (f == WORST_M ? o->worst_m : o->worst_deg);
}

/* Median of one field over the runs. */
static double median(const outcome *o, field f)
{
    double v[SEEDS];
    int i;
    for (i = 0; i < SEEDS; i++) v[i] = pick(&o[i], f);
    qsort(v, SEEDS, sizeof v[0], cmp_double);
    return v[SEEDS / 2];
}


typedef struct walker {
    double tx, ty, tt, ox, oy, ot;
} walker;

static void start(bool loops)
{
    fgs_slam_config cfg;
    size_t n;
    fgs_slam_config_default(&cfg);
    cfg.map_width = cfg.map_height = map_cells;
    cfg.keyframes = store_capacity;
    cfg.seed = run_seed;
    accepted_n = 0;
    blind = 0;
    cfg.loop.enabled = loops && getenv("FGS_TEST_NO_LOOPS") == NULL; /* diagnostics: the same walk without */
    cfg.loop.min_path_m = FGS_R(10.0);
    cfg.fitness_beams = 45; /* a weaker registration: it drifts, the loop must fix it */
    n = fgs_slam_bytes_needed(&cfg);
    free(mem);
    mem = calloc(1, n);
    cfg.zeroed_buffer = true;
    assert_int_equal(fgs_slam_init(&slam, &cfg, mem, n), FGS_OK);
    steps = 0;
}

static int teardown(void **state)
{
    (void)state;
    free(mem);
    mem = NULL;
    return 0;
}

/* Odometry: 4 % scale error and 0.02 rad of heading drift per metre. */
static void move(walker *w, double ds, double dth)
{
    double ods = ds * 1.04, odth = dth + 0.02 * ds;
    fgs_pose odom;
    const fgs_loop_event *e;
    assert_true(steps < MAX_STEPS);
    w->tx += ds * cos(w->tt + dth / 2);
    w->ty += ds * sin(w->tt + dth / 2);
    w->tt += dth;
    w->ox += ods * cos(w->ot + odth / 2);
    w->oy += ods * sin(w->ot + odth / 2);
    w->ot += odth;
    odom.x = FGS_FROM_DOUBLE(w->ox);
    odom.y = FGS_FROM_DOUBLE(w->oy);
    odom.theta = FGS_FROM_DOUBLE(w->ot);
    synth_scan(&world, w->tx, w->ty, w->tt, 181, range_m, 0.03, (uint32_t)steps + 1, &scan);
    scan.stamp_us = (int64_t)(steps + 1) * 1000000;
    assert_int_equal(fgs_slam_update(&slam, &odom, &scan, NULL), FGS_OK);
    if (steps > 0 && fgs_slam_last_step(&slam)->match == 0) {
        blind++; /* every synthetic scan sees walls the map holds */
        if (getenv("FGS_TEST_VERBOSE")) print_message("blind scan %d, phase %d\n", steps, (int)slam_loop_phase(&slam));
    }
    e = loopdiag_event(&slam);
    if (e != NULL && e->verdict == FGS_LOOP_ACCEPTED && accepted_n < 16) {
        accepted_match[accepted_n++] = e->matched_id;
    }
    if (e != NULL && e->verdict != FGS_LOOP_ACCEPTED && e->matched_id < (uint32_t)steps && getenv("FGS_TEST_VERBOSE")) {
        /* what the correction should have been: the old keyframe's pose (+)
         * the true relative motion (after an acceptance the poses move) */
        fgs_pose o = fgs_slam_keyframe(&slam, fgs_kf_find(slam_kf_store(&slam), e->matched_id))->pose;
        fgs_pose now = fgs_slam_keyframe(&slam, fgs_kf_find(slam_kf_store(&slam), e->scan_id))->pose, rel, want, corr;
        const double *t = truth[e->matched_id];
        double dx = w->tx - t[0], dy = w->ty - t[1], c0 = cos(t[2]), s0 = sin(t[2]);
        rel.x = FGS_FROM_DOUBLE(c0 * dx + s0 * dy);
        rel.y = FGS_FROM_DOUBLE(-s0 * dx + c0 * dy);
        rel.theta = FGS_FROM_DOUBLE(w->tt - t[2]);
        fgs_pose_compose(&o, &rel, &want);
        fgs_pose_between(&now, &want, &corr);
        print_message("      true correction %.3f %.3f %.2f deg\n", FGS_TO_DOUBLE(corr.x), FGS_TO_DOUBLE(corr.y),
                      FGS_TO_DOUBLE(corr.theta) * 57.3);
    }
    anchor[steps] = fgs_slam_last_step(&slam)->anchor_id;
    anchor_rel[steps] = fgs_slam_last_step(&slam)->anchor_rel;
    registered[steps] = fgs_slam_last_step(&slam)->pose;
    truth[steps][0] = w->tx;
    truth[steps][1] = w->ty;
    truth[steps][2] = w->tt;
    steps++;
}

/* Straight run of n steps of ds metres, then a quarter turn (sign) in three steps. */
static void run(walker *w, int n, double ds, int turn)
{
    int i;
    for (i = 0; i < n; i++) move(w, ds, 0.0);
    for (i = 0; i < 3 && turn != 0; i++) move(w, 0.1, turn * 3.14159265358979 / 6);
}

/* Worst error of relative poses between scans that see the same place
 * (truth within 1.5 m and 30 deg) but are at least `gap` scans apart. */
static double mean_m, mean_deg;

static void revisit_error(int gap, double *worst_m, double *worst_deg, int *pairs)
{
    int i, j;
    *worst_m = *worst_deg = 0;
    *pairs = 0;
    mean_m = mean_deg = 0;
    assert_true(fgs_slam_keyframe_count(&slam) < (uint32_t)steps); /* keyframes by motion */
    for (i = 0; i < steps; i++) {
        if (fgs_slam_scan_pose(&slam, anchor[i], &anchor_rel[i], &est[i]) != FGS_OK) {
            /* its keyframe was thinned: follow the scan before, as registered */
            fgs_pose rel;
            assert_true(i > 0 && store_capacity < MAX_STEPS);
            fgs_pose_between(&registered[i - 1], &registered[i], &rel);
            fgs_pose_compose(&est[i - 1], &rel, &est[i]);
        }
    }
    for (i = 0; i < steps; i++) {
        for (j = i + gap; j < steps; j++) {
            double dx = truth[j][0] - truth[i][0], dy = truth[j][1] - truth[i][1];
            double dt = atan2(sin(truth[j][2] - truth[i][2]), cos(truth[j][2] - truth[i][2]));
            double c = cos(truth[i][2]), s = sin(truth[i][2]);
            double tx = c * dx + s * dy, ty = -s * dx + c * dy;
            fgs_pose r;
            double e, ea;
            if (hypot(dx, dy) > 1.5 || fabs(dt) > 0.52) continue;
            fgs_pose_between(&est[i], &est[j], &r);
            e = hypot(FGS_TO_DOUBLE(r.x) - tx, FGS_TO_DOUBLE(r.y) - ty);
            ea = fabs(atan2(sin(FGS_TO_DOUBLE(r.theta) - dt), cos(FGS_TO_DOUBLE(r.theta) - dt))) * 57.29578;
            if (e > *worst_m) *worst_m = e;
            mean_m += e;
            mean_deg += ea;
            if (ea > *worst_deg) *worst_deg = ea;
            (*pairs)++;
        }
    }
    if (*pairs > 0) {
        mean_m /= *pairs;
        mean_deg /= *pairs;
    }
}

/* Square corridor loop: 14 m centre line, 2 m wide, notches so that the
 * position along a side can be told. */
static void square_world(void)
{
    int k;
    synth_clear(&world);
    synth_box(&world, -8, -8, 8, 8);
    synth_box(&world, -6, -6, 6, 6);
    /* pillars on the outer walls, irregularly spaced: a period within the
     * loop's search reach would alias */
    static const double at[] = {-5.0, -2.6, 0.9, 3.1, 5.2};
    for (k = 0; k < 5; k++) {
        synth_box(&world, at[k], -8, at[k] + 0.4, -7.7);
        synth_box(&world, 7.7, at[(k + 1) % 5] * 0.9, 8, at[(k + 1) % 5] * 0.9 + 0.4);
        synth_box(&world, -at[(k + 2) % 5], 7.7, -at[(k + 2) % 5] + 0.4, 8);
        synth_box(&world, -8, -at[(k + 3) % 5] * 0.8, -7.7, -at[(k + 3) % 5] * 0.8 + 0.4);
    }
}

/* Turns on the spot (30 deg steps, 5 cm each) to face (x, y), then walks
 * there in 0.4 m steps. */
static void go_to(walker *w, double x, double y)
{
    double d;
    for (;;) {
        double want = atan2(y - w->ty, x - w->tx);
        double turn = atan2(sin(want - w->tt), cos(want - w->tt));
        if (fabs(turn) < 0.02) break;
        move(w, 0.05, fabs(turn) > 0.52 ? (turn > 0 ? 0.52 : -0.52) : turn);
    }
    while ((d = hypot(x - w->tx, y - w->ty)) > 0.1) {
        double want = atan2(y - w->ty, x - w->tx);
        move(w, d > 0.4 ? 0.4 : d, atan2(sin(want - w->tt), cos(want - w->tt)));
    }
}

static void lap(walker *w, int sides)
{
    int s;
    for (s = 0; s < sides; s++) run(w, 34, 0.4, +1);
}

/* Ends a run: finish, score the revisits, print. */
static void finish_run(const char *name, outcome *o)
{
    int pairs;
    fgs_slam_finish(&slam);
    revisit_error(60, &o->worst_m, &o->worst_deg, &pairs);
    o->mean_m = mean_m;
    o->mean_deg = mean_deg;
    o->accepted = (unsigned)slam_stats(&slam).loop.accepted;
    o->corrections = (unsigned)slam_stats(&slam).loop.corrections;
    o->blind = (unsigned)blind;
    print_message("%s, seed %u: %d revisit pairs, mean %.3f m %.2f deg, worst %.3f m %.2f deg; loops accepted %u, "
                  "corrections %u\n",
                  name, (unsigned)run_seed, pairs, mean_m, mean_deg, o->worst_m, o->worst_deg, o->accepted,
                  (unsigned)slam_stats(&slam).loop.corrections);
    assert_true(pairs > 0);
}

static void square_run(outcome *o)
{
    walker w = {-7, -7, 0, 3, 4, 0.5};
    square_world();
    start(true);
    move(&w, 0, 0);
    lap(&w, 5); /* once round and along the first side again */
    finish_run("square loop", o);
}

static void test_square_loop_closes(void **state)
{
    outcome o[SEEDS];
    unsigned corrections = 0;
    int i;
    (void)state;
    for (i = 0; i < SEEDS; i++) {
        run_seed = loopdiag_first_seed() + (uint32_t)i;
        square_run(&o[i]);
        assert_true(o[i].accepted >= 1); /* every run finds the loop */
        corrections += o[i].corrections;
        /* a correction clears the map to rebuild it: the scan after must
         * still find the keyframes around it there */
        assert_int_equal(o[i].blind, 0);
    }
    assert_true(corrections >= 1); /* the check above saw a rebuild */
    /* Medians over GA seeds 1-9 with keyframes by motion: mean revisit
     * error 0.040 m (float), 0.049 m (fixed), 0.088 m (PC104 x87: seeds 1-5
     * all 0.07-0.11, seeds 6-20 median 0.052); worst 0.10 / 0.11 / 0.19 m.
     * Without loop closure (FGS_TEST_NO_LOOPS=1): median 0.154 m. */
    assert_true(median(o, MEAN_M) < 0.10);
    assert_true(median(o, WORST_M) < 0.25);
    assert_true(median(o, WORST_DEG) < 2.0);
}

/* Share of the first keyframe's end points on or next to an occupied cell
 * of the final map, at its final pose: is the first room still mapped? */
static double first_room_share(void)
{
    static fgs_scan ks;
    const fgs_keyframe *k = fgs_slam_keyframe(&slam, 0);
    const fgs_grid *g = fgs_slam_map(&slam);
    double c = cos(FGS_TO_DOUBLE(k->pose.theta)), sn = sin(FGS_TO_DOUBLE(k->pose.theta));
    int i, hit = 0, all = 0;
    fgs_kf_scan(k, &ks);
    for (i = 0; i < ks.count; i++) {
        double a = FGS_TO_DOUBLE(ks.angle_min_rad) + i * FGS_TO_DOUBLE(ks.angle_step_rad), r = ks.range_mm[i] / 1000.0;
        int32_t ix, iy;
        int dx, dy, on = 0;
        if (ks.range_mm[i] == FGS_RANGE_NONE) continue;
        if (!fgs_grid_world_to_cell(g, FGS_FROM_DOUBLE(FGS_TO_DOUBLE(k->pose.x) + r * (c * cos(a) - sn * sin(a))),
                                    FGS_FROM_DOUBLE(FGS_TO_DOUBLE(k->pose.y) + r * (sn * cos(a) + c * sin(a))), &ix,
                                    &iy)) {
            continue;
        }
        for (dy = -1; dy <= 1 && !on; dy++)
            for (dx = -1; dx <= 1 && !on; dx++) on = fgs_grid_state(g, ix + dx, iy + dy) == FGS_CELL_OCCUPIED;
        hit += on;
        all++;
    }
    return all > 0 ? (double)hit / all : 0;
}

/* The square loop with a keyframe store of 80 where the walk makes about
 * 150 keyframes: the store is thinned (never overwritten), the first
 * room is still in the final map, and the loop back to it still closes. */
static int cmp_share(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int reset_store(void **state)
{
    store_capacity = MAX_STEPS;
    return teardown(state);
}

static void test_small_store_keeps_the_first_room_and_closes(void **state)
{
    outcome o[SEEDS];
    double shares[SEEDS];
    int i;
    (void)state;
    store_capacity = 80;
    for (i = 0; i < SEEDS; i++) {
        double share;
        run_seed = loopdiag_first_seed() + (uint32_t)i;
        square_run(&o[i]);
        share = first_room_share();
        print_message("small store, seed %u: %u keyframes kept, %u thinned, %u refused; first room %.3f mapped\n",
                      (unsigned)run_seed, (unsigned)fgs_slam_keyframe_count(&slam), (unsigned)slam_stats(&slam).keyframes_thinned,
                      (unsigned)slam_stats(&slam).keyframes_refused, share);
        assert_true(slam_stats(&slam).keyframes_thinned > 0);
        assert_true(fgs_slam_keyframe_count(&slam) <= 80);
        assert_int_equal(fgs_slam_keyframe(&slam, 0)->id, 0);
        assert_true(share >= 0.4); /* the room is there: a run whose loop closed late leaves it shifted */
        assert_true(o[i].accepted >= 1);
        shares[i] = share;
    }
    store_capacity = MAX_STEPS;
    /* median share 0.934 (float), 0.934 (fixed), 0.818 (x87) over seeds 1-9;
     * a ring of 80 keyframes would have overwritten the first room (its
     * first keyframe's id is checked above) */
    qsort(shares, SEEDS, sizeof shares[0], cmp_share);
    assert_true(shares[SEEDS / 2] >= 0.75);
    assert_true(median(o, MEAN_M) < 0.10);
}

static void eight_run(outcome *o)
{
    /* two square loops side by side sharing the middle corridor x in [-1, 1] */
    walker w = {0, -7, 0, -2, 1, 0.2};
    int middle_from, middle_to, i;
    synth_clear(&world);
    synth_box(&world, -15, -8, 15, 8);
    synth_box(&world, -13, -6, -1, 6);
    synth_box(&world, 1, -6, 13, 6);
    {
        /* pillars 1.7-3.1 m apart on the outer walls and in the shared
         * corridor, so a corridor's length can be told; irregular, since a
         * period within the loop's search reach would alias (that is the
         * corridor test's subject, not this one's) */
        static const double gap[] = {1.9, 2.8, 2.2, 3.1, 1.7, 2.6, 2.0, 2.9, 2.4};
        double k;
        int i;
        for (k = -13.5, i = 0; k <= 13.5; k += gap[i % 9], i++) {
            synth_box(&world, k, 7.7, k + 0.3, 8);
            synth_box(&world, -k + 1.2, -8, -k + 1.5, -7.7);
        }
        for (k = -5.5, i = 3; k <= 5.5; k += gap[i % 9], i++) {
            synth_box(&world, -15, k, -14.7, k + 0.3);
            synth_box(&world, 14.7, -k + 1.2, 15, -k + 1.5);
            synth_box(&world, -1, k + 0.6, -0.8, k + 0.9); /* the shared corridor */
        }
    }
    start(true);
    move(&w, 0, 0);
    /* right loop counter-clockwise, down the middle, left loop clockwise,
     * down the middle again: two loops through one shared corridor */
    go_to(&w, 14, -7);
    go_to(&w, 14, 7);
    go_to(&w, 0, 7);
    middle_from = steps;
    go_to(&w, 0, -7);
    middle_to = steps;
    go_to(&w, -14, -7);
    go_to(&w, -14, 7);
    go_to(&w, 0, 7);
    go_to(&w, 0, -3);
    finish_run("figure eight", o);
    o->inner = o->outer = false;
    for (i = 0; i < accepted_n; i++) {
        o->inner = o->inner || (accepted_match[i] >= (uint32_t)middle_from && accepted_match[i] < (uint32_t)middle_to);
        o->outer = o->outer || accepted_match[i] < 20u;
    }
}

/* The figure eight's second loop shares the middle corridor with the first
 * (the nested loop the thesis' heading detector misses): coming down the
 * middle again, the scans must close onto the first pass down it. The
 * outer loop's own closure, back at the start through the T junction, is
 * counted and printed, not asserted: its old keyframes saw the junction
 * only from the east, and a 2 m shift (one corridor wall for the other)
 * fits about as well, so verification rejects it (weak or ambiguous) in
 * every seed tried; closing the inner loop straightens the eight anyway. */
static void test_figure_eight_closes_the_nested_loop(void **state)
{
    outcome o[SEEDS];
    int i, inner = 0, outer = 0;
    (void)state;
    for (i = 0; i < SEEDS; i++) {
        run_seed = loopdiag_first_seed() + (uint32_t)i;
        eight_run(&o[i]);
        inner += o[i].inner;
        outer += o[i].outer;
        assert_int_equal(o[i].blind, 0); /* nor after the eight's corrections */
    }
    print_message("figure eight: nested loop closed in %d of %d runs, outer loop at the start in %d\n", inner, SEEDS,
                  outer);
    assert_true(inner >= SEEDS - 1); /* (one run of 60 missed it: seed 53) */
    /* without loop closure, seeds 1-30: mean 0.073-1.02 m (median 0.45),
     * worst 0.92-8.2 deg (median 4.7) */
    assert_true(median(o, MEAN_M) < 0.08);
    assert_true(median(o, WORST_M) < 0.2);
    assert_true(median(o, WORST_DEG) < 2.0);
}

static void test_featureless_corridor_does_not_close_falsely(void **state)
{
    /* 80 m corridor, 2 m wide, nothing along it, the laser reaching 12 m:
     * walking 24 m of it there and back, the end walls are never seen, so
     * any along-track "loop correction" would be invented */
    walker w = {-12, 0, 0, 0, 0, 0};
    uint32_t i;
    (void)state;
    synth_clear(&world);
    synth_box(&world, -40, -1, 40, 1);
    range_m = 12;
    map_cells = 1200; /* 60 m: the walk goes 24 m from its start (on 40 m it left the map) */
    start(true);
    move(&w, 0, 0);
    run(&w, 60, 0.4, +1);
    run(&w, 0, 0.4, +1);
    run(&w, 60, 0.4, 0);
    fgs_slam_finish(&slam);
    print_message("corridor: candidates %u, accepted %u, corrections %u, ambiguous %u, weak %u\n",
                  (unsigned)slam_stats(&slam).loop.candidates, (unsigned)slam_stats(&slam).loop.accepted,
                  (unsigned)slam_stats(&slam).loop.corrections, (unsigned)slam_stats(&slam).loop.rejected_ambiguous,
                  (unsigned)slam_stats(&slam).loop.rejected_weak);
    range_m = 25;
    map_cells = 800;
    assert_int_equal(blind, 0);
    assert_int_equal(slam_stats(&slam).loop.corrections, 0);
    for (i = 0; i < slam_loop_graph(&slam)->count; i++) {
        /* an accepted edge may only confirm the poses as they are: what it
         * says of its two keyframes is what their final poses say */
        const fgs_graph_edge *e = &slam_loop_graph(&slam)->edge[i];
        uint32_t ia = fgs_kf_find(slam_kf_store(&slam), e->a), ib = fgs_kf_find(slam_kf_store(&slam), e->b);
        fgs_pose rel;
        if (ia == FGS_KF_NONE || ib == FGS_KF_NONE) continue;
        fgs_pose_between(&fgs_slam_keyframe(&slam, ia)->pose, &fgs_slam_keyframe(&slam, ib)->pose, &rel);
        assert_true(hypot(FGS_TO_DOUBLE(rel.x - e->z.x), FGS_TO_DOUBLE(rel.y - e->z.y)) < 0.1);
        assert_true(fabs(FGS_TO_DOUBLE(fgs_angle_wrap(rel.theta - e->z.theta))) < 0.035);
    }
}

/* (issue 18) The self-constraint check on the featureless corridor: a scan
 * that slides along its walls cannot place a loop, so every candidate there
 * is refused as ambiguous at once: no correction found along the corridor
 * is ever pending, judged weak or disagreeing, or accepted. */
static int corridor_searched;
static void corridor_move(walker *w, double ds, double dth)
{
    const fgs_loop_event *e;
    move(w, ds, dth);
    e = loopdiag_event(&slam);
    if (e != NULL && e->verdict != FGS_LOOP_REJECT_AMBIGUOUS) corridor_searched++;
}

static void test_corridor_candidates_are_refused_before_the_search(void **state)
{
    walker w = {-12, 0, 0, 0, 0, 0};
    int i, k;
    (void)state;
    synth_clear(&world);
    synth_box(&world, -40, -1, 40, 1);
    range_m = 12;
    map_cells = 1200;
    start(true);
    corridor_searched = 0;
    corridor_move(&w, 0, 0);
    for (k = 0; k < 3; k++) {
        /* 24 m up, turn round (two quarter turns), 24 m back */
        for (i = 0; i < (k == 1 ? 0 : 60); i++) corridor_move(&w, 0.4, 0.0);
        for (i = 0; i < 3 && k < 2; i++) corridor_move(&w, 0.1, 3.14159265358979 / 6);
    }
    fgs_slam_finish(&slam);
    range_m = 25;
    map_cells = 800;
    print_message("corridor: %u candidates, %u refused as ambiguous, %d other verdicts\n",
                  (unsigned)slam_stats(&slam).loop.candidates, (unsigned)slam_stats(&slam).loop.rejected_ambiguous,
                  corridor_searched);
    assert_true(slam_stats(&slam).loop.candidates >= 3);
    assert_int_equal(corridor_searched, 0);
    assert_int_equal(slam_stats(&slam).loop.rejected_ambiguous, slam_stats(&slam).loop.candidates);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_square_loop_closes, teardown),
        cmocka_unit_test_teardown(test_small_store_keeps_the_first_room_and_closes, reset_store),
        cmocka_unit_test_teardown(test_figure_eight_closes_the_nested_loop, teardown),
        cmocka_unit_test_teardown(test_featureless_corridor_does_not_close_falsely, teardown),
        cmocka_unit_test_teardown(test_corridor_candidates_are_refused_before_the_search, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

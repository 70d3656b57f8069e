/* SLAM step: drifting odometry in a synthetic room, rejected input, keyframes, beam counts. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "fgslam/slam.h"
#include "slam_internal.h"
#include "synth.h"

static fgs_slam slam;
static fgs_scan scan;
static synth_world world;
static uint8_t *mem;
static size_t mem_bytes;

static void start(int keyframes)
{
    fgs_slam_config cfg;
    fgs_slam_config_default(&cfg);
    cfg.map_width = cfg.map_height = 400;
    cfg.keyframes = (uint32_t)keyframes;
    mem_bytes = fgs_slam_bytes_needed(&cfg);
    free(mem);
    mem = malloc(mem_bytes);
    assert_non_null(mem);
    assert_int_equal(fgs_slam_init(&slam, &cfg, mem, mem_bytes), FGS_OK);
}

static int teardown(void **state)
{
    (void)state;
    free(mem);
    mem = NULL;
    return 0;
}

/* A walk around the room; odometry with 5 % scale error and 0.04 rad/m drift. */
typedef struct walk {
    double tx, ty, tt; /* truth */
    double ox, oy, ot; /* odometry */
} walk;

static void step(walk *w, double ds, double dth)
{
    double ods = ds * 1.05, odth = dth * 1.03 + 0.04 * ds;
    w->tx += ds * cos(w->tt + dth / 2);
    w->ty += ds * sin(w->tt + dth / 2);
    w->tt += dth;
    w->ox += ods * cos(w->ot + odth / 2);
    w->oy += ods * sin(w->ot + odth / 2);
    w->ot += odth;
}

static fgs_result feed(const walk *w, int beams, int64_t t_us)
{
    fgs_pose odom;
    odom.x = FGS_FROM_DOUBLE(w->ox);
    odom.y = FGS_FROM_DOUBLE(w->oy);
    odom.theta = FGS_FROM_DOUBLE(w->ot);
    synth_scan(&world, w->tx, w->ty, w->tt, beams, 30, 0.01, (uint32_t)t_us, &scan);
    scan.stamp_us = t_us;
    return fgs_slam_update(&slam, &odom, &scan, NULL);
}

static double wrap_deg(double a)
{
    return fabs(atan2(sin(a), cos(a))) * 57.29578;
}

/* A loop around the inside of the room: 0.3-m steps along a 4.5 x 2.4 m
 * rectangle, turning 90 deg in three steps at each corner. */
static void run_walk(int beams, double *max_pos_err, double *max_ang_err_deg, double *odo_err)
{
    walk w = {-2.4, -1.3, 0.0, 5.0, 7.0, 1.0}; /* odometry frame differs from the map frame */
    int side, i, n = 0;
    int64_t t = 1000000;
    *max_pos_err = 0;
    *max_ang_err_deg = 0;
    synth_clear(&world);
    synth_room(&world, 8.0, 6.0);
    start(128);
    assert_int_equal(feed(&w, beams, t), FGS_OK);
    for (side = 0; side < 4; side++) {
        int straight = (side % 2 == 0) ? 15 : 8;
        for (i = 0; i < straight + 3; i++) {
            const fgs_slam_step_info *si;
            double ex, ey, ea;
            if (i < straight) {
                step(&w, 0.3, 0.0);
            } else {
                step(&w, 0.05, 3.14159265358979 / 6);
            }
            t += 1000000;
            assert_int_equal(feed(&w, beams, t), FGS_OK);
            si = fgs_slam_last_step(&slam);
            /* map frame = first truth pose (-2.4, -1.3, 0) */
            ex = w.tx + 2.4 - FGS_TO_DOUBLE(si->pose.x);
            ey = w.ty + 1.3 - FGS_TO_DOUBLE(si->pose.y);
            ea = wrap_deg(w.tt - FGS_TO_DOUBLE(si->pose.theta));
            if (getenv("FGS_TEST_VERBOSE"))
                print_message("step %d err %.3f m %.2f deg match %.2f r_s %.3f r_t %.3f n %d\n", n, hypot(ex, ey),
                              ea, FGS_TO_DOUBLE(si->match), FGS_TO_DOUBLE(si->prediction.r_s_m),
                              FGS_TO_DOUBLE(si->prediction.r_theta_rad), si->samples);
            if (hypot(ex, ey) > *max_pos_err) *max_pos_err = hypot(ex, ey);
            if (ea > *max_ang_err_deg) *max_ang_err_deg = ea;
            n++;
        }
    }
    {
        /* the odometry's end pose in the map frame: its frame starts at
         * (5, 7, 1.0 rad) where the truth's starts at (-2.4, -1.3, 0) */
        double dx = w.ox - 5.0, dy = w.oy - 7.0, c = cos(-1.0), s = sin(-1.0);
        *odo_err = hypot(c * dx - s * dy - (w.tx + 2.4), s * dx + c * dy - (w.ty + 1.3));
    }
}

static void test_registration_beats_drifting_odometry(void **state)
{
    double pe, ae, oe;
    (void)state;
    run_walk(181, &pe, &ae, &oe);
    print_message("worst registration error %.3f m %.2f deg; odometry's at the end %.3f m\n", pe, ae, oe);
    assert_true(pe < 0.06);
    assert_true(ae < 1.0);
    assert_true(oe > 10 * pe); /* the walk's odometry drifts: what the registration beats */
    assert_int_equal(slam_stats(&slam).scans, 1 + 2 * (15 + 3) + 2 * (8 + 3));
    /* 0.3 m steps: a keyframe every other step or so (0.5 m / 15 deg) */
    assert_true(fgs_slam_keyframe_count(&slam) >= 20 && fgs_slam_keyframe_count(&slam) <= 40);
}

/* Thesis test 1: the robot is pushed (0.5 m aside, turned 30 deg) and the
 * encoders see none of it; in the second case the odometry also reports a
 * turn of 150 deg it never made (a push reverses the direction of travel
 * the odometry integrates). The registration must find the robot again. */
static void push_run(double odo_turn, double *worst_m, double *worst_deg, bool *recovered)
{
    walk w = {-2.0, -1.0, 0.0, 5.0, 7.0, 1.0};
    int i;
    int64_t t = 1000000;
    *worst_m = *worst_deg = 0;
    *recovered = false;
    synth_clear(&world);
    synth_room(&world, 8.0, 6.0);
    synth_box(&world, 1.0, 1.2, 1.6, 1.6); /* the room is symmetric without it */
    synth_box(&world, -3.2, -2.0, -2.9, -1.5);
    start(128);
    assert_int_equal(feed(&w, 181, t), FGS_OK);
    for (i = 0; i < 16; i++) {
        const fgs_slam_step_info *si;
        double ex, ey;
        step(&w, 0.2, 0.0);
        if (i == 8) {
            w.tx += 0.5 * cos(w.tt + 1.5708);
            w.ty += 0.5 * sin(w.tt + 1.5708);
            w.tt += 0.5236;
            w.ot += odo_turn;
        }
        t += 1000000;
        assert_int_equal(feed(&w, 181, t), FGS_OK);
        si = fgs_slam_last_step(&slam);
        if (i >= 8) {
            ex = w.tx + 2.0 - FGS_TO_DOUBLE(si->pose.x);
            ey = w.ty + 1.0 - FGS_TO_DOUBLE(si->pose.y);
            if (hypot(ex, ey) > *worst_m) *worst_m = hypot(ex, ey);
            if (wrap_deg(w.tt - FGS_TO_DOUBLE(si->pose.theta)) > *worst_deg) {
                *worst_deg = wrap_deg(w.tt - FGS_TO_DOUBLE(si->pose.theta));
            }
            if (i == 8) *recovered = si->recovered;
        }
    }
}

static void test_a_push_the_encoders_missed_is_recovered(void **state)
{
    double m, deg;
    bool rec;
    (void)state;
    push_run(0.0, &m, &deg, &rec);
    print_message("push: worst error from the push on %.3f m %.2f deg, recovery %s\n", m, deg, rec ? "taken" : "not taken");
    assert_true(rec);
    assert_true(m < 0.1);
    assert_true(deg < 2.0);
    push_run(2.618, &m, &deg, &rec);
    print_message("push with a 150 deg odometry turn: worst %.3f m %.2f deg, recovery %s\n", m, deg,
                  rec ? "taken" : "not taken");
    assert_true(rec);
    assert_true(m < 0.1);
    assert_true(deg < 2.0);
}

/* A 6 m wide hall from x = -5 to x = far_end, walls only. */
static double hall_end;

static void hall(double far_end)
{
    hall_end = far_end;
    synth_clear(&world);
    synth_segment(&world, -5.0, -3.0, far_end, -3.0);
    synth_segment(&world, -5.0, 3.0, far_end, 3.0);
    synth_segment(&world, -5.0, -3.0, -5.0, 3.0);
    synth_segment(&world, far_end, -3.0, far_end, 3.0);
}

/* A step with the wheels right (what is off here is the map). The far wall
 * returns the beam only from within 4.25 m (a dark surface): it comes into view
 * in one step, while the side walls are seen to their ends all along. */
static const fgs_slam_step_info *hall_step(walk *w, double ds, double dth, int64_t *t)
{
    fgs_pose odom;
    uint16_t i;
    step(w, ds, dth);
    *t += 1000000;
    odom.x = FGS_FROM_DOUBLE(w->tx);
    odom.y = FGS_FROM_DOUBLE(w->ty);
    odom.theta = FGS_FROM_DOUBLE(w->tt);
    synth_scan(&world, w->tx, w->ty, w->tt, 181, 30.0, 0.01, (uint32_t)*t, &scan);
    for (i = 0; i < scan.count; i++) {
        double a = w->tt + FGS_TO_DOUBLE(scan.angle_min_rad) + i * FGS_TO_DOUBLE(scan.angle_step_rad);
        double r = scan.range_mm[i] / 1000.0;
        if (scan.range_mm[i] > 0 && r > 4.25 && w->tx + r * cos(a) > hall_end - 0.05) {
            fgs_scan_set_range_mm(&scan, i, 0, NULL);
        }
    }
    scan.stamp_us = *t;
    assert_int_equal(fgs_slam_update(&slam, &odom, &scan, NULL), FGS_OK);
    return fgs_slam_last_step(&slam);
}

/* The robot walks up a hall and back, turns, and walks up it again; on the
 * second pass the far wall stands 1 m further than the map has it, as an
 * earlier pass that drifted leaves the map. When the wall comes into view
 * the registration holds the odometry's pose and a second opinion finds the
 * pose that fits the old wall, 1 m back. The scans before it saw only the side
 * walls and fit the two about equally: the jump comes from the older map
 * (the loop closure's to correct), not from a push. Returns the worst
 * position error of the second pass. */
static double hall_return(double recent_margin, int *taken)
{
    fgs_slam_config cfg;
    walk w = {0, 0, 0, 0, 0, 0};
    int64_t t = 0;
    int i;
    double worst = 0;
    fgs_slam_config_default(&cfg);
    cfg.map_width = cfg.map_height = 400;
    cfg.keyframes = 64;
    cfg.loop.enabled = false;
    cfg.shift_recent_margin = FGS_FROM_DOUBLE(recent_margin);
    free(mem);
    mem_bytes = fgs_slam_bytes_needed(&cfg);
    mem = malloc(mem_bytes);
    assert_non_null(mem);
    assert_int_equal(fgs_slam_init(&slam, &cfg, mem, mem_bytes), FGS_OK);
    hall(7.0);
    (void)hall_step(&w, 0.0, 0.0, &t);
    for (i = 0; i < 10 + 6 + 10 + 6; i++) {
        /* 5 m up the hall, round, back to the start, round */
        bool turning = (i >= 10 && i < 16) || i >= 26;
        (void)hall_step(&w, turning ? 0.0 : 0.5, turning ? 3.14159265358979 / 6 : 0.0, &t);
    }
    hall(8.0);
    *taken = 0;
    for (i = 0; i < 10; i++) {
        const fgs_slam_step_info *si = hall_step(&w, 0.5, 0.0, &t);
        double e = hypot(FGS_TO_DOUBLE(si->pose.x) - w.tx, FGS_TO_DOUBLE(si->pose.y) - w.ty);
        *taken += si->recovered;
        if (getenv("FGS_TEST_VERBOSE")) {
            print_message("hall: x %.2f registered %.3f (match %.2f%s)\n", w.tx, FGS_TO_DOUBLE(si->pose.x),
                          FGS_TO_DOUBLE(si->match), si->recovered ? ", second opinion taken" : "");
        }
        if (e > worst) worst = e;
    }
    return worst;
}

static void test_a_jump_onto_older_map_is_not_taken_for_a_push(void **state)
{
    fgs_slam_config d;
    double with, without;
    int taken_with, taken_without;
    (void)state;
    fgs_slam_config_default(&d);
    with = hall_return(FGS_TO_DOUBLE(d.shift_recent_margin), &taken_with);
    without = hall_return(0.0, &taken_without);
    print_message("hall: worst error of the second pass %.3f m (margin %.2f, %d second opinions taken), %.3f m "
                  "(margin 0, %d taken)\n",
                  with, FGS_TO_DOUBLE(d.shift_recent_margin), taken_with, without, taken_without);
    assert_true(with < 0.15);
    assert_true(without > 0.5); /* the scenario does make the second opinion jump */
}

static void test_scan_geometry_comes_from_the_scan(void **state)
{
    static const int counts[] = {180, 181, 361, 682};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof counts / sizeof counts[0]; i++) {
        double pe, ae, oe;
        run_walk(counts[i], &pe, &ae, &oe);
        assert_true(pe < 0.06);
        assert_true(ae < 1.0);
        assert_int_equal(fgs_slam_keyframe(&slam, 0)->count, counts[i]);
    }
}

static void test_absurd_odometry_is_rejected_and_map_kept(void **state)
{
    walk w = {0, 0, 0, 0, 0, 0};
    uint8_t *copy;
    fgs_pose jump = {FGS_R(5000.0), 0, 0};
    size_t gbytes = fgs_grid_bytes_needed(400, 400);
    (void)state;
    synth_clear(&world);
    synth_room(&world, 8.0, 6.0);
    start(8);
    assert_int_equal(feed(&w, 181, 1000), FGS_OK);
    step(&w, 0.3, 0.1);
    assert_int_equal(feed(&w, 181, 2000000), FGS_OK);
    copy = malloc(gbytes);
    memcpy(copy, fgs_slam_map(&slam)->mem, gbytes);
    synth_scan(&world, 0, 0, 0, 181, 30, 0, 1, &scan);
    assert_int_equal(fgs_slam_update(&slam, &jump, &scan, NULL), FGS_ERR_RANGE);
    jump.x = FGS_FROM_DOUBLE(NAN);
    assert_int_equal(fgs_slam_update(&slam, &jump, &scan, NULL), FGS_ERR_RANGE);
    assert_memory_equal(copy, fgs_slam_map(&slam)->mem, gbytes);
    assert_int_equal(slam_stats(&slam).scans, 2);
    free(copy);
    /* a spike: the next reading near the old odometry goes on from it */
    step(&w, 0.3, 0.1);
    assert_int_equal(feed(&w, 181, 3000000), FGS_OK);
    assert_int_equal(slam_stats(&slam).scans, 3);
    /* a reset: two readings near the jumped value; the second re-anchors */
    w.ox += 4000.0;
    step(&w, 0.2, 0.0);
    assert_int_equal(feed(&w, 181, 4000000), FGS_ERR_RANGE);
    step(&w, 0.2, 0.0);
    assert_int_equal(feed(&w, 181, 5000000), FGS_OK);
    assert_int_equal(slam_stats(&slam).scans, 4);
    assert_int_equal(slam_stats(&slam).rejected, 3);
}

/* Keyframes by motion: 0.1 m steps make a keyframe about every fifth scan;
 * every scan's pose, kept relative to its keyframe, is the pose returned. */
static void test_keyframes_by_motion_and_every_pose_kept(void **state)
{
    walk w = {0, 0, 0, 0, 0, 0};
    int i;
    uint32_t k, kf;
    (void)state;
    synth_clear(&world);
    synth_room(&world, 8.0, 6.0);
    start(64);
    for (i = 0; i < 21; i++) {
        fgs_pose got, out;
        const fgs_slam_step_info *si;
        assert_int_equal(feed(&w, 181, 1000000 * (i + 1)), FGS_OK);
        si = fgs_slam_last_step(&slam);
        assert_int_equal(si->keyframe, fgs_slam_keyframe(&slam, fgs_slam_keyframe_count(&slam) - 1)->id ==
                                           (uint32_t)i);
        out = si->pose;
        assert_int_equal(fgs_slam_scan_pose(&slam, si->anchor_id, &si->anchor_rel, &got), FGS_OK);
        assert_float_equal(FGS_TO_DOUBLE(got.x), FGS_TO_DOUBLE(out.x), 1e-4);
        assert_float_equal(FGS_TO_DOUBLE(got.y), FGS_TO_DOUBLE(out.y), 1e-4);
        step(&w, 0.1, 0.0);
    }
    kf = fgs_slam_keyframe_count(&slam);
    print_message("21 scans 0.1 m apart: %u keyframes\n", (unsigned)kf);
    assert_true(kf >= 4 && kf <= 7);
    for (k = 1; k < kf; k++) {
        assert_true(fgs_slam_keyframe(&slam, k)->id > fgs_slam_keyframe(&slam, k - 1)->id);
    }
    assert_null(fgs_slam_keyframe(&slam, kf));
}

/* A full store is thinned where keyframes cover each other, never
 * overwritten: the first keyframe stays, the newest is the last scan's. */
static void test_full_store_thins_and_never_overwrites(void **state)
{
    walk w = {0, 0, 0, 0, 0, 0};
    int i;
    uint32_t n;
    (void)state;
    synth_clear(&world);
    synth_room(&world, 8.0, 6.0);
    start(16);
    /* back and forth over the same 2 m: 0.6 m steps, each a keyframe */
    for (i = 0; i < 60; i++) {
        assert_int_equal(feed(&w, 181, 1000000 * (i + 1)), FGS_OK);
        step(&w, (i / 3) % 2 ? -0.6 : 0.6, 0.0);
    }
    n = fgs_slam_keyframe_count(&slam);
    print_message("60 scans, store of 16: %u keyframes, %u thinned, %u refused\n", (unsigned)n,
                  (unsigned)slam_stats(&slam).keyframes_thinned, (unsigned)slam_stats(&slam).keyframes_refused);
    assert_true(n <= 16);
    assert_true(slam_stats(&slam).keyframes_thinned > 0);
    assert_int_equal(fgs_slam_keyframe(&slam, 0)->id, 0);
    assert_int_equal(fgs_slam_keyframe(&slam, n - 1)->id, slam_last_kf_id(&slam));
    assert_true(slam_last_kf_id(&slam) >= 50); /* keyframes went on being added */
}

static void test_init_checks_buffer_and_config(void **state)
{
    fgs_slam_config cfg;
    static uint8_t small[100];
    (void)state;
    fgs_slam_config_default(&cfg);
    assert_int_equal(fgs_slam_init(&slam, &cfg, small, sizeof small), FGS_ERR_SIZE);
    cfg.keyframes = 0;
    assert_int_equal(fgs_slam_bytes_needed(&cfg), 0);
    assert_int_equal(fgs_slam_init(&slam, &cfg, small, sizeof small), FGS_ERR_ARG);
}

static void test_odometry_only_maps_at_odometry(void **state)
{
    fgs_slam_config cfg;
    fgs_pose o1 = {FGS_R(1.0), FGS_R(2.0), FGS_R(0.5)}, o2 = {FGS_R(1.5), FGS_R(2.0), FGS_R(0.5)}, out;
    (void)state;
    fgs_slam_config_default(&cfg);
    cfg.map_width = cfg.map_height = 200;
    cfg.keyframes = 4;
    cfg.odometry_only = true;
    free(mem);
    mem_bytes = fgs_slam_bytes_needed(&cfg);
    mem = malloc(mem_bytes);
    assert_int_equal(fgs_slam_init(&slam, &cfg, mem, mem_bytes), FGS_OK);
    synth_clear(&world);
    synth_room(&world, 8.0, 6.0);
    synth_scan(&world, 0, 0, 0, 181, 30, 0, 1, &scan);
    assert_int_equal(fgs_slam_update(&slam, &o1, &scan, &out), FGS_OK);
    assert_int_equal(fgs_slam_update(&slam, &o2, &scan, &out), FGS_OK);
    /* 0.5 m along the odometry heading 0.5 rad, expressed in the first pose's frame: straight ahead */
    assert_float_equal(FGS_TO_DOUBLE(out.x), 0.5 * cos(0.5), 1e-4);
    assert_float_equal(FGS_TO_DOUBLE(out.y), -0.5 * sin(0.5), 1e-4);
}

/* (issue 18) The write-to-map skip: a scan that still contradicts the map
 * where it was put (here a box 0.6 m round the robot that is not there, in
 * the middle of a room mapped free) is not written into the map, and the
 * next ordinary scans still register. */
static uint32_t map_digest(void)
{
    const fgs_grid *g = fgs_slam_map(&slam);
    uint32_t h = 2166136261u;
    int32_t x, y;
    for (y = 0; y < g->height; y++) {
        for (x = 0; x < g->width; x++) {
            h = (h ^ (uint32_t)fgs_grid_state(g, x, y)) * 16777619u;
        }
    }
    return h;
}

static void test_a_contradicted_scan_is_not_written_into_the_map(void **state)
{
    walk w = {-2.0, -1.0, 0.0, 5.0, 7.0, 1.0};
    synth_world bogus;
    fgs_pose odom;
    uint32_t before, kf;
    int64_t t = 1000000;
    int i;
    const fgs_slam_step_info *si;
    (void)state;
    synth_clear(&world);
    synth_room(&world, 8.0, 6.0);
    synth_box(&world, 1.0, 1.2, 1.6, 1.6);
    start(128);
    assert_int_equal(feed(&w, 181, t), FGS_OK);
    for (i = 0; i < 4; i++) {
        step(&w, 0.3, 0.0);
        t += 1000000;
        assert_int_equal(feed(&w, 181, t), FGS_OK);
    }
    before = map_digest();
    kf = fgs_slam_keyframe_count(&slam);
    /* 0.6 m on (a keyframe is due), and a scan of a box that is not there */
    step(&w, 0.6, 0.0);
    t += 1000000;
    synth_clear(&bogus);
    synth_box(&bogus, w.tx - 0.6, w.ty - 0.6, w.tx + 0.6, w.ty + 0.6);
    synth_scan(&bogus, w.tx, w.ty, w.tt, 181, 30, 0.01, 77, &scan);
    scan.stamp_us = t;
    odom.x = FGS_FROM_DOUBLE(w.ox);
    odom.y = FGS_FROM_DOUBLE(w.oy);
    odom.theta = FGS_FROM_DOUBLE(w.ot);
    assert_int_equal(fgs_slam_update(&slam, &odom, &scan, NULL), FGS_OK);
    si = fgs_slam_last_step(&slam);
    print_message("contradicted scan: match %.2f, keyframe %d, map skipped %d\n", FGS_TO_DOUBLE(si->match),
                  (int)si->keyframe, (int)si->map_skipped);
    assert_int_equal(map_digest(), before);
    assert_int_equal(fgs_slam_keyframe_count(&slam), kf);
    /* and the walk goes on registering against the unspoilt map */
    for (i = 0; i < 3; i++) {
        step(&w, 0.3, 0.0);
        t += 1000000;
        assert_int_equal(feed(&w, 181, t), FGS_OK);
    }
    si = fgs_slam_last_step(&slam);
    assert_true(FGS_TO_DOUBLE(si->match) > 0.8);
}

/* (issue 18) The heading check: turning on the spot is where wheel odometry
 * errs most. The second scan of a run (no recovery yet: it needs two
 * registered scans) comes after a 35 deg turn the odometry did not see; the
 * heading scan +-45 deg finds it, the GA's cloud (a few degrees wide) does
 * not reach it. */
static void test_a_turn_the_odometry_missed_is_found_by_the_heading_check(void **state)
{
    fgs_pose odom = {0, 0, 0}, out;
    double err;
    (void)state;
    synth_clear(&world);
    synth_room(&world, 8.0, 6.0);
    synth_box(&world, 1.0, 1.2, 1.6, 1.6);
    start(16);
    synth_scan(&world, -1.0, -0.5, 0.0, 181, 30, 0.01, 1, &scan);
    scan.stamp_us = 1000000;
    assert_int_equal(fgs_slam_update(&slam, &odom, &scan, &out), FGS_OK);
    synth_scan(&world, -1.0, -0.5, 0.61, 181, 30, 0.01, 2, &scan);
    scan.stamp_us = 2000000;
    assert_int_equal(fgs_slam_update(&slam, &odom, &scan, &out), FGS_OK);
    err = fabs(FGS_TO_DOUBLE(out.theta) - 0.61) * 57.29578;
    print_message("missed turn: heading %.2f deg (truth 34.95), match %.2f\n", FGS_TO_DOUBLE(out.theta) * 57.29578,
                  FGS_TO_DOUBLE(fgs_slam_last_step(&slam)->match));
    assert_true(err < 1.0);
    assert_true(hypot(FGS_TO_DOUBLE(out.x), FGS_TO_DOUBLE(out.y)) < 0.05);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_registration_beats_drifting_odometry, teardown),
        cmocka_unit_test_teardown(test_a_push_the_encoders_missed_is_recovered, teardown),
        cmocka_unit_test_teardown(test_a_jump_onto_older_map_is_not_taken_for_a_push, teardown),
        cmocka_unit_test_teardown(test_scan_geometry_comes_from_the_scan, teardown),
        cmocka_unit_test_teardown(test_absurd_odometry_is_rejected_and_map_kept, teardown),
        cmocka_unit_test_teardown(test_keyframes_by_motion_and_every_pose_kept, teardown),
        cmocka_unit_test_teardown(test_full_store_thins_and_never_overwrites, teardown),
        cmocka_unit_test_teardown(test_init_checks_buffer_and_config, teardown),
        cmocka_unit_test_teardown(test_odometry_only_maps_at_odometry, teardown),
        cmocka_unit_test_teardown(test_a_contradicted_scan_is_not_written_into_the_map, teardown),
        cmocka_unit_test_teardown(test_a_turn_the_odometry_missed_is_found_by_the_heading_check, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* The bad-input table (README "Bad input", docs/badinput.md): one test per
 * row. Each proves the input gets a clear error code or message, nothing
 * crashes, and the map built so far is byte for byte what it was (rejected
 * input) or still consistent (input taken with a warning). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>
#include <cmocka.h>

#include "carmen.h"
#include "fgslam/lms200.h"
#include "fgslam/p2os.h"
#include "fgslam/slam.h"
#include "fgslam/snapshot.h"
#include "synth.h"

#define GUARD 256
#define GUARD_BYTE 0xC3

static fgs_slam slam;
static fgs_scan scan;
static synth_world world;
static uint8_t *buf; /* GUARD + slam memory + GUARD */
static size_t buf_bytes;

/* ---- fixtures ---------------------------------------------------------------- */
static void start(int32_t cells, bool odometry_only)
{
    fgs_slam_config cfg;
    size_t need;
    fgs_slam_config_default(&cfg);
    cfg.map_width = cfg.map_height = cells;
    cfg.keyframes = 64;
    cfg.odometry_only = odometry_only;
    need = fgs_slam_bytes_needed(&cfg);
    assert_true(need > 0);
    free(buf);
    buf_bytes = need + 2u * GUARD;
    buf = malloc(buf_bytes);
    assert_non_null(buf);
    memset(buf, GUARD_BYTE, buf_bytes);
    assert_int_equal(fgs_slam_init(&slam, &cfg, buf + GUARD, need), FGS_OK);
    synth_clear(&world);
    synth_room(&world, 8.0, 6.0);
}

static int teardown(void **state)
{
    (void)state;
    free(buf);
    buf = NULL;
    return 0;
}

static void guards_intact(void)
{
    size_t i;
    for (i = 0; i < GUARD; i++) {
        assert_int_equal(buf[i], GUARD_BYTE);
        assert_int_equal(buf[buf_bytes - 1 - i], GUARD_BYTE);
    }
}

/* A scan of the room from truth (x, y, th) with odometry equal to the truth
 * seen from a frame at (5, 7, 1) (the robot's counters have their own origin). */
static void odom_of(double x, double y, double th, fgs_pose *o)
{
    o->x = FGS_FROM_DOUBLE(5.0 + cos(1.0) * x - sin(1.0) * y);
    o->y = FGS_FROM_DOUBLE(7.0 + sin(1.0) * x + cos(1.0) * y);
    o->theta = FGS_FROM_DOUBLE(1.0 + th);
}

static fgs_result feed_odom(double x, double y, double th, const fgs_pose *odom, int64_t t_us)
{
    synth_scan(&world, x, y, th, 181, 30, 0.005, (uint32_t)(t_us / 1000), &scan);
    scan.stamp_us = t_us;
    return fgs_slam_update(&slam, odom, &scan, NULL);
}

static fgs_result feed(double x, double y, double th, int64_t t_us)
{
    fgs_pose o;
    odom_of(x, y, th, &o);
    return feed_odom(x, y, th, &o, t_us);
}

/* Distance of the last registered pose from truth; the map frame is the
 * first truth pose (x0, y0, 0). */
static double pose_error(double x0, double y0, double x, double y)
{
    const fgs_slam_step_info *si = fgs_slam_last_step(&slam);
    return hypot(x - x0 - FGS_TO_DOUBLE(si->pose.x), y - y0 - FGS_TO_DOUBLE(si->pose.y));
}

/* A copy of everything a grid holds: its memory and its counters. */
typedef struct grid_copy {
    uint8_t *bytes;
    size_t n;
    fgs_grid head;
} grid_copy;

static void grid_keep(const fgs_grid *g, grid_copy *c)
{
    c->n = g->mem_bytes;
    c->bytes = malloc(c->n);
    assert_non_null(c->bytes);
    memcpy(c->bytes, g->mem, c->n);
    c->head = *g;
}

static void grid_unchanged(const fgs_grid *g, grid_copy *c)
{
    assert_memory_equal(g->mem, c->bytes, c->n);
    assert_int_equal(g->occupied, c->head.occupied);
    assert_int_equal(g->seen_min_x, c->head.seen_min_x);
    assert_int_equal(g->seen_max_x, c->head.seen_max_x);
    assert_int_equal(g->seen_min_y, c->head.seen_min_y);
    assert_int_equal(g->seen_max_y, c->head.seen_max_y);
    free(c->bytes);
    c->bytes = NULL;
}

/* Five good scans along x from (-2, -1): a map to protect. */
static void build_some_map(void)
{
    int i;
    for (i = 0; i < 5; i++) {
        assert_int_equal(feed(-2.0 + 0.1 * i, -1.0, 0.0, 1000000 + 200000 * (int64_t)i), FGS_OK);
    }
    assert_true(fgs_slam_map(&slam)->occupied > 100);
}

static int run(const char *cmd)
{
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static const char *bin_dir(void)
{
    const char *b = getenv("FGS_BIN_DIR");
    return b != NULL ? b : "build/bin";
}

/* ---- row: NaN, infinite, negative or absurd ranges ------------------------------- */
static void test_nan_infinite_negative_and_absurd_ranges_are_no_return(void **state)
{
    fgs_carmen_reader *r;
    fgs_carmen_record *rec = malloc(sizeof *rec);
    bool handled = false, ok = true;
    grid_copy c;
    fgs_pose odom;
    uint16_t i;
    (void)state;
    assert_non_null(rec);
    assert_int_equal(fgs_carmen_create(&r, NULL), FGS_OK);
    assert_int_equal(fgs_carmen_parse_line(r, "FLASER 8 nan inf -inf -1.5 0 1e300 70.0 2.5 0 0 0 0 0 0 1.0 h 1.0",
                                           rec, &handled),
                     FGS_OK);
    assert_true(handled);
    assert_int_equal(rec->returns, 1);
    for (i = 0; i < 7; i++) {
        assert_int_equal(rec->scan.range_mm[i], FGS_RANGE_NONE);
    }
    assert_int_equal(rec->scan.range_mm[7], 2500);
    assert_true(isnan(rec->range_m[0])); /* the raw value stays visible */
    fgs_carmen_close(r);
    /* the core's own entry point: integer millimetres */
    assert_int_equal(fgs_scan_init(&scan, 4, 0, FGS_R(0.1), FGS_R(30.0)), FGS_OK);
    assert_int_equal(fgs_scan_set_range_mm(&scan, 0, -5, &ok), FGS_OK);
    assert_false(ok);
    assert_int_equal(fgs_scan_set_range_mm(&scan, 1, INT32_MAX, &ok), FGS_OK);
    assert_false(ok);
    assert_int_equal(fgs_scan_set_range_mm(&scan, 2, 30000, &ok), FGS_OK); /* at the maximum: no return */
    assert_false(ok);
    assert_int_equal(fgs_scan_set_range_mm(&scan, 4, 1000, &ok), FGS_ERR_ARG);
    /* a scan of nothing but such values changes no cell */
    start(200, false);
    build_some_map();
    grid_keep(fgs_slam_map(&slam), &c);
    fgs_scan_init(&scan, 181, FGS_R(-1.5707963), FGS_DEG(1.0), FGS_R(30.0));
    scan.stamp_us = 3000000;
    odom_of(-1.5, -1.0, 0.0, &odom);
    assert_int_equal(fgs_slam_update(&slam, &odom, &scan, NULL), FGS_OK);
    grid_unchanged(fgs_slam_map(&slam), &c);
    free(rec);
}

/* Regression (found while fuzzing the CARMEN reader): a maximum range of
 * 1e10 m (PARAM robot_front_laser_max, ROBOTLASER1's field) reached
 * fgs_scan_set_range_mm, whose float -> int32 conversion of it is undefined
 * (UBSan: src/common.c, "1e+10 is outside the range of representable values
 * of type 'int'"); from about 2147 km up the millimetre product overflows.
 * Refusing the maximum or storing the 5 m range are both fine. */
static void test_absurd_maximum_range_is_refused_or_harmless(void **state)
{
    static const double maxima[] = {1e10, 3.0e6, 1e38};
    fgs_carmen_reader *r;
    fgs_carmen_record *rec = malloc(sizeof *rec);
    bool handled = false, ok = false;
    size_t i;
    (void)state;
    assert_non_null(rec);
    for (i = 0; i < sizeof maxima / sizeof maxima[0]; i++) {
        if (fgs_scan_init(&scan, 3, 0, FGS_R(0.1), FGS_FROM_DOUBLE(maxima[i])) == FGS_OK) {
            assert_int_equal(fgs_scan_set_range_mm(&scan, 0, 5000, &ok), FGS_OK);
            assert_true(ok);
            assert_int_equal(scan.range_mm[0], 5000);
        }
    }
    assert_int_equal(fgs_carmen_create(&r, NULL), FGS_OK);
    assert_int_equal(fgs_carmen_parse_line(r, "PARAM robot_front_laser_max 1e10 nohost 0", rec, &handled), FGS_OK);
    if (fgs_carmen_parse_line(r, "FLASER 1 5.0 0 0 0 0 0 0 1.0 h 1.0", rec, &handled) == FGS_OK) {
        assert_int_equal(rec->scan.range_mm[0], 5000);
    }
    fgs_carmen_close(r);
    free(rec);
}

/* Regression: fgs_grid_add_scan checks the robot pose but not the scan's
 * own geometry; a NaN mount or angle reached FGS_TO_INT (UBSan: src/grid.c,
 * "nan is outside the range of representable values of type 'int'") and
 * garbage cells. fgs_slam_update refuses such scans first; the grid's public
 * entry point must too. */
static void test_grid_refuses_nan_scan_geometry_and_keeps_map(void **state)
{
    fgs_grid g;
    fgs_pose at = {0, 0, 0};
    grid_copy c;
    uint8_t *mem = synth_mapped_room(&world, &g, 400, &scan);
    int which;
    (void)state;
    assert_non_null(mem);
    for (which = 0; which < 3; which++) {
        synth_scan(&world, 0, 0, 0, 181, 30, 0, 1, &scan);
        if (which == 0) scan.mount.x = FGS_FROM_DOUBLE(NAN);
        if (which == 1) scan.angle_step_rad = FGS_FROM_DOUBLE(NAN);
        if (which == 2) scan.angle_min_rad = FGS_FROM_DOUBLE(INFINITY);
        grid_keep(&g, &c);
        assert_int_equal(fgs_grid_add_scan(&g, &at, &scan, NULL), FGS_ERR_ARG);
        grid_unchanged(&g, &c);
    }
    free(mem);
}

static void test_nan_scan_geometry_is_rejected_by_slam_and_map_kept(void **state)
{
    grid_copy c;
    fgs_pose odom;
    int which;
    (void)state;
    start(200, false);
    build_some_map();
    for (which = 0; which < 4; which++) {
        synth_scan(&world, -1.5, -1.0, 0.0, 181, 30, 0, 9, &scan);
        scan.stamp_us = 3000000;
        if (which == 0) scan.angle_min_rad = FGS_FROM_DOUBLE(NAN);
        if (which == 1) scan.angle_step_rad = FGS_FROM_DOUBLE(INFINITY);
        if (which == 2) scan.mount.theta = FGS_FROM_DOUBLE(NAN);
        if (which == 3) scan.mount.y = FGS_FROM_DOUBLE(-INFINITY);
        odom_of(-1.5, -1.0, 0.0, &odom);
        grid_keep(fgs_slam_map(&slam), &c);
        assert_int_equal(fgs_slam_update(&slam, &odom, &scan, NULL), FGS_ERR_RANGE);
        grid_unchanged(fgs_slam_map(&slam), &c);
    }
    assert_int_equal(feed(-1.5, -1.0, 0.0, 3000000), FGS_OK);
    assert_true(pose_error(-2.0, -1.0, -1.5, -1.0) < 0.1);
}

/* Regression (found by fuzz/fuzz_carmen.c: "PARAM robot_frontlaser_offset
 * 300" then a FLASER line): the grid refuses a laser mounted more than
 * 100 m from the robot, but fgs_slam_update let such a scan through and
 * dropped the grid's refusal: FGS_OK, a keyframe and a new pose for a scan
 * the map never got. The SLAM step must refuse it like any bad geometry. */
static void test_absurd_laser_mount_is_rejected_by_slam_and_map_kept(void **state)
{
    grid_copy c;
    fgs_pose odom;
    uint16_t kf;
    (void)state;
    start(200, false);
    build_some_map();
    kf = fgs_slam_keyframe_count(&slam);
    synth_scan(&world, -1.5, -1.0, 0.0, 181, 30, 0, 9, &scan);
    scan.stamp_us = 3000000;
    scan.mount.x = FGS_R(300.0);
    odom_of(-1.5, -1.0, 0.0, &odom);
    grid_keep(fgs_slam_map(&slam), &c);
    assert_int_equal(fgs_grid_add_scan((fgs_grid *)fgs_slam_map(&slam), &fgs_slam_last_step(&slam)->pose, &scan, NULL),
                     FGS_ERR_ARG);
    assert_int_equal(fgs_slam_update(&slam, &odom, &scan, NULL), FGS_ERR_RANGE);
    grid_unchanged(fgs_slam_map(&slam), &c);
    assert_int_equal(fgs_slam_keyframe_count(&slam), kf);
}

/* ---- row: a scan with zero or too many beams --------------------------------------- */
static void test_zero_or_too_many_beams_are_refused_everywhere(void **state)
{
    fgs_carmen_reader *r;
    fgs_carmen_record *rec = malloc(sizeof *rec);
    bool handled;
    grid_copy c;
    fgs_pose odom;
    char *line;
    size_t n = 0;
    int i;
    uint8_t tx[FGS_LMS_MAX_TELEGRAM];
    uint8_t data[2] = {0, 0};
    size_t len, used;
    fgs_lms_parser p;
    fgs_lms_event ev;
    fgs_lms_setup setup;
    (void)state;
    assert_non_null(rec);
    /* CARMEN */
    assert_int_equal(fgs_carmen_create(&r, NULL), FGS_OK);
    assert_int_equal(fgs_carmen_parse_line(r, "FLASER 0 0 0 0 0 0 0 1.0 h 1.0", rec, &handled), FGS_ERR_PROTO);
    assert_non_null(strstr(fgs_carmen_error(r), "no beams"));
    line = malloc(16 * (FGS_MAX_BEAMS + 1) + 64);
    assert_non_null(line);
    n += (size_t)sprintf(line, "FLASER %d", FGS_MAX_BEAMS + 1);
    for (i = 0; i <= FGS_MAX_BEAMS; i++) {
        n += (size_t)sprintf(line + n, " 1.0");
    }
    sprintf(line + n, " 0 0 0 0 0 0 1.0 h 1.0");
    assert_int_equal(fgs_carmen_parse_line(r, line, rec, &handled), FGS_ERR_FULL);
    assert_non_null(strstr(fgs_carmen_error(r), "more than FGS_MAX_BEAMS"));
    fgs_carmen_close(r);
    free(line);
    /* LMS200: a B0 reply with no values */
    assert_int_equal(fgs_lms_frame_reply(0, FGS_LMS_REPLY_VALUES, data, 2, 0x10, tx, sizeof tx, &len), FGS_OK);
    fgs_lms_parser_init(&p, FGS_LMS_FROM_DEVICE);
    assert_int_equal(fgs_lms_parser_feed(&p, tx, len, &used, &ev), FGS_OK);
    assert_int_equal(ev.kind, FGS_LMS_EV_TELEGRAM);
    fgs_lms_setup_default(&setup);
    assert_int_equal(fgs_lms_decode_values(&ev.telegram, &setup, &scan, NULL), FGS_ERR_PROTO);
    /* the core */
    assert_int_equal(fgs_scan_init(&scan, 0, 0, FGS_R(0.1), FGS_R(30.0)), FGS_ERR_ARG);
    assert_int_equal(fgs_scan_init(&scan, FGS_MAX_BEAMS + 1, 0, FGS_R(0.1), FGS_R(30.0)), FGS_ERR_ARG);
    start(200, false);
    build_some_map();
    odom_of(-1.5, -1.0, 0.0, &odom);
    for (i = 0; i < 2; i++) {
        synth_scan(&world, -1.5, -1.0, 0.0, 181, 30, 0, 9, &scan);
        scan.count = i == 0 ? 0 : FGS_MAX_BEAMS + 1;
        grid_keep(fgs_slam_map(&slam), &c);
        assert_int_equal(fgs_slam_update(&slam, &odom, &scan, NULL), FGS_ERR_RANGE);
        grid_unchanged(fgs_slam_map(&slam), &c);
    }
    free(rec);
}

/* ---- row: timestamps that go backwards or jump ---------------------------------------- */
static void test_timestamps_backwards_repeated_or_jumping_keep_the_estimate(void **state)
{
    static const int64_t stamps[] = {4000000, 3500000, 3500000, INT64_C(36004000000), INT64_C(36004200000), 100};
    size_t i;
    (void)state;
    start(200, false);
    build_some_map(); /* ends at x = -1.6, t = 1.8 s */
    for (i = 0; i < sizeof stamps / sizeof stamps[0]; i++) {
        double x = -1.5 + 0.1 * (double)i;
        assert_int_equal(feed(x, -1.0, 0.0, stamps[i]), FGS_OK);
        if (pose_error(-2.0, -1.0, x, -1.0) > 0.1) {
            fail_msg("stamp %lld: pose %.3f m off", (long long)stamps[i], pose_error(-2.0, -1.0, x, -1.0));
        }
    }
    assert_true(fgs_slam_map(&slam)->occupied > 100);
}

/* One FLASER line of the room seen from (x, 0) at time t. */
static void flaser(FILE *f, double x, double t)
{
    int b;
    synth_scan(&world, x, 0, 0, 181, 30, 0, 1, &scan);
    fprintf(f, "FLASER 181");
    for (b = 0; b < 181; b++) {
        fprintf(f, " %.3f", scan.range_mm[b] == 0 ? 50.0 : scan.range_mm[b] / 1000.0);
    }
    fprintf(f, " %.3f 0 0 %.3f 0 0 %.6f host %.6f\n", x, x, t, t);
}

static void test_replay_names_scans_whose_time_runs_backwards(void **state)
{
    char dir[] = "/tmp/fgs_badinput_XXXXXX", cmd[512], path[64];
    FILE *f;
    (void)state;
    assert_non_null(mkdtemp(dir));
    synth_clear(&world);
    synth_room(&world, 8.0, 6.0);
    snprintf(path, sizeof path, "%s/t.log", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    flaser(f, -1.0, 10.0);
    flaser(f, -0.9, 9.0); /* backwards */
    flaser(f, -0.8, 9.0); /* repeated */
    flaser(f, -0.7, 50000.0); /* a jump of hours */
    fclose(f);
    snprintf(cmd, sizeof cmd, "%s/fgslam-replay %s -o %s/out --quiet 2>%s/err.txt", bin_dir(), path, dir, dir);
    assert_int_equal(run(cmd), 0);
    snprintf(cmd, sizeof cmd, "grep -q '2 scans have a timestamp not after the previous one' %s/err.txt", dir);
    assert_int_equal(run(cmd), 0);
    snprintf(cmd, sizeof cmd, "test $(wc -l < %s/out/trajectory.tum) -eq 4", dir);
    assert_int_equal(run(cmd), 0);
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    assert_int_equal(run(cmd), 0);
}

/* ---- row: odometry that jumps kilometres ------------------------------------------------- */
static void test_odometry_spike_of_kilometres_is_rejected_and_passes(void **state)
{
    grid_copy c;
    fgs_pose odom, before;
    (void)state;
    start(200, false);
    build_some_map();
    before = fgs_slam_last_step(&slam)->pose;
    odom_of(-1.5, -1.0, 0.0, &odom);
    odom.x += FGS_R(5000.0); /* one bad packet: 5 km */
    grid_keep(fgs_slam_map(&slam), &c);
    synth_scan(&world, -1.5, -1.0, 0.0, 181, 30, 0, 9, &scan);
    scan.stamp_us = 2000000;
    assert_int_equal(fgs_slam_update(&slam, &odom, &scan, NULL), FGS_ERR_RANGE);
    grid_unchanged(fgs_slam_map(&slam), &c);
    assert_memory_equal(&fgs_slam_last_step(&slam)->pose, &before, sizeof before);
    /* NaN odometry: the same */
    odom.x = FGS_FROM_DOUBLE(NAN);
    grid_keep(fgs_slam_map(&slam), &c);
    assert_int_equal(fgs_slam_update(&slam, &odom, &scan, NULL), FGS_ERR_RANGE);
    grid_unchanged(fgs_slam_map(&slam), &c);
    /* the next sane reading continues from the old odometry */
    assert_int_equal(feed(-1.4, -1.0, 0.0, 2200000), FGS_OK);
    assert_true(pose_error(-2.0, -1.0, -1.4, -1.0) < 0.1);
}

static void test_odometry_reset_of_kilometres_is_followed_after_one_rejection(void **state)
{
    fgs_pose odom;
    grid_copy c;
    int i;
    (void)state;
    start(200, false);
    build_some_map();
    /* the robot's counters restart 3 km away and stay there */
    for (i = 0; i < 4; i++) {
        double x = -1.5 + 0.1 * i;
        fgs_result r;
        odom_of(x, -1.0, 0.0, &odom);
        odom.x += FGS_R(3000.0);
        odom.y -= FGS_R(2000.0);
        if (i == 0) {
            grid_keep(fgs_slam_map(&slam), &c);
        }
        r = feed_odom(x, -1.0, 0.0, &odom, 2000000 + 200000 * i);
        if (i == 0) {
            assert_int_equal(r, FGS_ERR_RANGE);
            grid_unchanged(fgs_slam_map(&slam), &c);
        } else {
            assert_int_equal(r, FGS_OK);
            if (pose_error(-2.0, -1.0, x, -1.0) > 0.15) {
                fail_msg("after the reset, scan %d is %.3f m off", i, pose_error(-2.0, -1.0, x, -1.0));
            }
        }
    }
}

/* ---- row: a log cut mid-line ----------------------------------------------------------------- */
static void test_log_cut_mid_line_keeps_the_lines_before_and_says_so(void **state)
{
    char dir[] = "/tmp/fgs_badinput_XXXXXX", path[64], cmd[512], err[256];
    fgs_carmen_reader *r;
    fgs_carmen_record *rec = malloc(sizeof *rec);
    FILE *f;
    long size;
    gzFile gz;
    (void)state;
    assert_non_null(rec);
    assert_non_null(mkdtemp(dir));
    synth_clear(&world);
    synth_room(&world, 8.0, 6.0);
    snprintf(path, sizeof path, "%s/cut.log", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    flaser(f, -1.0, 10.0);
    flaser(f, -0.9, 10.2);
    flaser(f, -0.8, 10.4);
    size = ftell(f);
    fclose(f);
    assert_int_equal(truncate(path, size - 700), 0); /* the third line loses its end */
    assert_int_equal(fgs_carmen_open(&r, path, NULL, err, sizeof err), FGS_OK);
    assert_int_equal(fgs_carmen_next(r, rec), FGS_OK);
    assert_int_equal(rec->type, FGS_CARMEN_LASER);
    assert_int_equal(fgs_carmen_next(r, rec), FGS_OK);
    assert_int_equal(rec->type, FGS_CARMEN_LASER);
    assert_int_equal(fgs_carmen_next(r, rec), FGS_ERR_TRUNC);
    assert_non_null(strstr(fgs_carmen_error(r), "line 3: truncated last line (no newline)"));
    assert_int_equal(fgs_carmen_next(r, rec), FGS_OK);
    assert_int_equal(rec->type, FGS_CARMEN_END);
    fgs_carmen_close(r);
    /* the replay maps the two whole scans and names the cut line */
    snprintf(cmd, sizeof cmd, "%s/fgslam-replay %s -o %s/out --quiet 2>%s/err.txt", bin_dir(), path, dir, dir);
    assert_int_equal(run(cmd), 0);
    snprintf(cmd, sizeof cmd, "grep -q 'line 3: truncated last line' %s/err.txt && test $(wc -l < %s/out/trajectory.tum) -eq 2",
             dir, dir);
    assert_int_equal(run(cmd), 0);
    /* a gzip log cut short */
    snprintf(path, sizeof path, "%s/cut.log.gz", dir);
    gz = gzopen(path, "wb");
    assert_non_null(gz);
    {
        int i;
        for (i = 0; i < 200; i++) {
            gzprintf(gz, "ODOM %d 0 0 0 0 0 %d.5 host %d.5\n", i, i, i);
        }
    }
    gzclose(gz);
    f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    size = ftell(f);
    fclose(f);
    assert_int_equal(truncate(path, size / 2), 0);
    assert_int_equal(fgs_carmen_open(&r, path, NULL, err, sizeof err), FGS_OK);
    {
        fgs_result e;
        int odoms = 0;
        while ((e = fgs_carmen_next(r, rec)) == FGS_OK && rec->type != FGS_CARMEN_END) {
            odoms++;
        }
        assert_int_equal(e, FGS_ERR_TRUNC);
        assert_non_null(strstr(fgs_carmen_error(r), "compressed log ends early"));
        assert_true(odoms > 0 && odoms < 200);
    }
    fgs_carmen_close(r);
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    assert_int_equal(run(cmd), 0);
    free(rec);
}

/* ---- row: a telegram with a wrong CRC or length ------------------------------------------------- */
static void test_telegrams_with_wrong_crc_or_length_are_dropped_and_counted(void **state)
{
    uint16_t values[181];
    uint8_t stream[4 * FGS_LMS_MAX_TELEGRAM], tx[FGS_LMS_MAX_TELEGRAM];
    size_t len, n = 0, pos = 0, used, i;
    fgs_lms_values_meta meta;
    fgs_lms_parser p;
    fgs_lms_setup setup;
    int good = 0;
    (void)state;
    for (i = 0; i < 181; i++) {
        values[i] = (uint16_t)(100 + 3 * i); /* cm */
    }
    memset(&meta, 0, sizeof meta);
    assert_int_equal(fgs_lms_build_values(0, values, 181, &meta, tx, sizeof tx, &len), FGS_OK);
    memcpy(stream + n, tx, len); /* good */
    n += len;
    memcpy(stream + n, tx, len); /* CRC wrong */
    stream[n + len - 1] ^= 0x5A;
    n += len;
    memcpy(stream + n, tx, len); /* LEN wrong: contradicts the value count */
    stream[n + 2] = (uint8_t)(stream[n + 2] + 2);
    n += len;
    memcpy(stream + n, tx, len); /* good */
    n += len;
    fgs_lms_parser_init(&p, FGS_LMS_FROM_DEVICE);
    fgs_lms_setup_default(&setup);
    setup.res_cdeg = 100;
    while (pos < n) {
        fgs_lms_event ev;
        assert_int_equal(fgs_lms_parser_feed(&p, stream + pos, n - pos, &used, &ev), FGS_OK);
        pos += used;
        if (ev.kind == FGS_LMS_EV_TELEGRAM) {
            assert_int_equal(fgs_lms_decode_values(&ev.telegram, &setup, &scan, NULL), FGS_OK);
            for (i = 0; i < 181; i++) {
                assert_int_equal(scan.range_mm[i], 10 * values[i]);
            }
            good++;
        }
    }
    assert_int_equal(good, 2);
    assert_int_equal(p.stats.bad_crc, 1);
    assert_true(p.stats.bad_length >= 1);
    /* every byte of the two bad ones is dropped, or, where a value byte
     * happens to be 0x06 / 0x15 between telegrams, read as a bare ACK/NAK */
    assert_int_equal(p.stats.dropped + p.stats.acks + p.stats.naks, 2 * len);
    /* P2OS: a SIP with a bad checksum between two good ones */
    {
        fgs_p2os_parser pp;
        fgs_p2os_sip sip;
        fgs_p2os_packet pk;
        uint8_t ps[3 * FGS_P2OS_MAX_PACKET];
        size_t pn = 0, ppos = 0;
        int packets = 0;
        memset(&sip, 0, sizeof sip);
        sip.type = FGS_P2OS_SIP_MOVING;
        sip.xpos = 1234;
        assert_int_equal(fgs_p2os_build_sip(&sip, tx, sizeof tx, &len), FGS_OK);
        memcpy(ps, tx, len);
        memcpy(ps + len, tx, len);
        ps[2 * len - 1] ^= 1;
        memcpy(ps + 2 * len, tx, len);
        pn = 3 * len;
        fgs_p2os_parser_init(&pp);
        while (ppos < pn) {
            assert_int_equal(fgs_p2os_parser_feed(&pp, ps + ppos, pn - ppos, &used, &pk), FGS_OK);
            ppos += used;
            if (pk.len > 0) {
                assert_int_equal(fgs_p2os_decode_sip(&pk, &sip), FGS_OK);
                assert_int_equal(sip.xpos, 1234);
                packets++;
            }
        }
        assert_int_equal(packets, 2);
        assert_int_equal(pp.stats.bad_checksum, 1);
    }
}

/* ---- row: a Pioneer position wrap ---------------------------------------------------------------- */
static void test_pioneer_position_wrap_is_continuous_motion(void **state)
{
    fgs_p2os_odometry o;
    fgs_p2os_parser p;
    int i, last_x = 0;
    (void)state;
    fgs_p2os_parser_init(&p);
    fgs_p2os_odometry_init(&o, NULL);
    start(200, true); /* the unwrapping under test, not the registration */
    /* 40 mm a SIP along x through the 15-bit wrap (32767 -> 0); bit 15 on
     * the wire is noise the decoder masks */
    for (i = 0; i < 30; i++) {
        fgs_p2os_sip sip;
        fgs_p2os_odom od;
        fgs_p2os_packet pk;
        uint8_t tx[FGS_P2OS_MAX_PACKET];
        size_t len, used;
        fgs_pose odom;
        double x = -2.4 + 0.04 * i;
        memset(&sip, 0, sizeof sip);
        sip.type = FGS_P2OS_SIP_MOVING;
        sip.xpos = (uint16_t)((32300 + 40 * i) & 0x7FFF);
        sip.ypos = 100;
        assert_int_equal(fgs_p2os_build_sip(&sip, tx, sizeof tx, &len), FGS_OK);
        tx[5] |= 0x80; /* XPOS high byte */
        assert_int_equal(fgs_p2os_frame(tx + 3, len - 5, tx, sizeof tx, &len), FGS_OK);
        assert_int_equal(fgs_p2os_parser_feed(&p, tx, len, &used, &pk), FGS_OK);
        assert_true(pk.len > 0);
        assert_int_equal(fgs_p2os_decode_sip(&pk, &sip), FGS_OK);
        assert_int_equal(fgs_p2os_odometry_update(&o, &sip, &od), FGS_OK);
        if (i > 0) {
            assert_int_equal(od.x_mm - last_x, 40);
        }
        last_x = od.x_mm;
        /* into the SLAM step: no 32 m jump, nothing rejected */
        odom.x = FGS_FROM_DOUBLE(od.x_mm / 1000.0);
        odom.y = FGS_FROM_DOUBLE(od.y_mm / 1000.0);
        odom.theta = FGS_FROM_DOUBLE(od.theta_urad / 1e6);
        assert_int_equal(feed_odom(x, -1.0, 0.0, &odom, 1000000 + 100000 * (int64_t)i), FGS_OK);
    }
    assert_int_equal(last_x, 32300 + 40 * 29 - 32768); /* started as signed -468, ended past the wrap */
    assert_true(pose_error(-2.4, -1.0, -2.4 + 0.04 * 29, -1.0) < 0.001);
}

/* ---- row: a map full to its edge -------------------------------------------------------------------- */
static void test_map_full_to_its_edge_clips_and_never_writes_outside(void **state)
{
    const fgs_grid *g;
    int i;
    fgs_pose far = {FGS_R(500.0), FGS_R(-300.0), FGS_R(2.0)};
    fgs_grid_update_stats st;
    grid_copy c;
    uint8_t *snap;
    size_t cap, len;
    fgs_snapshot_meta m = {0, 1, 0};
    int keyframes = 0;
    (void)state;
    /* a 3 m square map in an 8 x 6 m room: every scan reaches past the edge,
     * and the robot drives out of the map, turning round once */
    start(60, false);
    for (i = 0; i < 40; i++) {
        double x = -2.0 + 0.1 * i;
        assert_int_equal(feed(x, -1.0, 0.157 * i, 1000000 + 200000 * (int64_t)i), FGS_OK);
        /* only keyframes go into the map; each of them reaches past its edge */
        assert_true(!fgs_slam_last_step(&slam)->keyframe || fgs_slam_last_step(&slam)->map.beams_clipped > 0);
        keyframes += fgs_slam_last_step(&slam)->keyframe;
        guards_intact();
    }
    assert_true(keyframes >= 10); /* turning 9 deg a step: a keyframe every second step */
    g = fgs_slam_map(&slam);
    assert_int_equal(g->seen_min_x, 0);
    assert_int_equal(g->seen_min_y, 0);
    assert_int_equal(g->seen_max_x, g->width - 1);
    assert_int_equal(g->seen_max_y, g->height - 1);
    assert_false(fgs_is_bad(fgs_slam_last_step(&slam)->pose.x));
    /* a laser entirely outside: the grid is left as it is */
    grid_keep(g, &c);
    synth_scan(&world, 0, 0, 0, 181, 30, 0, 1, &scan);
    assert_int_equal(fgs_grid_add_scan((fgs_grid *)g, &far, &scan, &st), FGS_OK);
    assert_int_equal(st.beams_used, 0);
    grid_unchanged(g, &c);
    guards_intact();
    /* and the full map saves and loads */
    cap = fgs_snapshot_bytes(g, 0);
    snap = malloc(cap);
    assert_non_null(snap);
    assert_int_equal(fgs_snapshot_write(g, &m, snap, cap, &len), FGS_OK);
    grid_keep(g, &c);
    assert_int_equal(fgs_snapshot_restore(snap, len, (fgs_grid *)g, NULL), FGS_OK);
    {
        /* the same cells (in tiles of other slots, maybe): the copy read as a grid */
        fgs_grid v = c.head;
        int32_t x, y;
        v.mem = c.bytes;
        v.dir = (uint16_t *)(void *)(c.bytes + ((uint8_t *)g->dir - g->mem));
        v.pool = c.bytes + (g->pool - g->mem);
        for (y = 0; y < g->height; y++) {
            for (x = 0; x < g->width; x++) {
                assert_int_equal(fgs_grid_get(g, x, y), fgs_grid_get(&v, x, y));
            }
        }
    }
    free(c.bytes);
    free(snap);
    guards_intact();
}

/* ---- row: a damaged or truncated map snapshot ------------------------------------------------------ */
static void test_damaged_or_truncated_snapshot_is_refused_and_map_kept(void **state)
{
    fgs_grid g;
    uint8_t *mem = synth_mapped_room(&world, &g, 400, &scan), *snap;
    size_t cap = fgs_snapshot_bytes(&g, 0), len;
    fgs_snapshot_meta m = {0, 1, 0};
    grid_copy c;
    (void)state;
    assert_non_null(mem);
    snap = malloc(cap);
    assert_non_null(snap);
    assert_int_equal(fgs_snapshot_write(&g, &m, snap, cap, &len), FGS_OK);
    fgs_grid_set(&g, 10, 10, 15); /* the live map moved on */
    grid_keep(&g, &c);
    assert_int_equal(fgs_snapshot_restore(snap, len - 1, &g, NULL), FGS_ERR_TRUNC);
    snap[len / 2] ^= 0x10;
    assert_int_equal(fgs_snapshot_restore(snap, len, &g, NULL), FGS_ERR_CRC);
    assert_string_equal(fgs_snapshot_describe(snap, len), "payload damaged (CRC mismatch)");
    grid_unchanged(&g, &c);
    free(snap);
    free(mem);
}

/* ---- row: a configuration file with bad values ---------------------------------------------------- */
/* fgslam-robot refuses the file before it opens any port, naming the key and
 * the line. Regression (found by fuzz/fuzz_robot_cfg.c): a refused numeric
 * value was still cast into its field, from an uninitialised or
 * out-of-range double (UBSan: "500000 is outside the range of representable
 * values of type 'unsigned short'", file
 * fuzz/corpus/robot_cfg/regress_rejected_value_cast.cfg); the sanitized
 * build of this test catches it when the stack holds such a value. */
static void test_robot_config_with_bad_values_is_refused_naming_key_and_line(void **state)
{
    static const struct {
        const char *text, *message;
    } bad[] = {
        {"lms_baud=500000\nlms_angle=500000\n", "bad value for lms_angle: 500000"},
        {"lms_baud=fast\n", "bad value for lms_baud: fast"},
        {"map_cells=1e300\n", "bad value for map_cells: 1e300"},
        {"seed=-5\n", "bad value for seed: -5"},
        {"resolution=nan\n", "bad value for resolution: nan"},
        {"# ok\nwarp_drive=1\n", "unknown key warp_drive"},
        {"lms_port /dev/ttyS0\n", "cfg:1: expected KEY=VALUE"},
    };
    char dir[] = "/tmp/fgs_badinput_XXXXXX", path[64], cmd[512];
    size_t i;
    (void)state;
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/robot.cfg", dir);
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        FILE *f = fopen(path, "w");
        assert_non_null(f);
        fputs(bad[i].text, f);
        fclose(f);
        snprintf(cmd, sizeof cmd, "%s/fgslam-robot -c %s > %s/out.txt 2>&1", bin_dir(), path, dir);
        if (run(cmd) != 1) {
            fail_msg("config %lu: exit code is not 1", (unsigned long)i);
        }
        snprintf(cmd, sizeof cmd, "grep -qF '%s' %s/out.txt", bad[i].message, dir);
        if (run(cmd) != 0) {
            fail_msg("config %lu: no message '%s'", (unsigned long)i, bad[i].message);
        }
    }
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    assert_int_equal(run(cmd), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_nan_infinite_negative_and_absurd_ranges_are_no_return, teardown),
        cmocka_unit_test(test_absurd_maximum_range_is_refused_or_harmless),
        cmocka_unit_test(test_grid_refuses_nan_scan_geometry_and_keeps_map),
        cmocka_unit_test_teardown(test_nan_scan_geometry_is_rejected_by_slam_and_map_kept, teardown),
        cmocka_unit_test_teardown(test_absurd_laser_mount_is_rejected_by_slam_and_map_kept, teardown),
        cmocka_unit_test_teardown(test_zero_or_too_many_beams_are_refused_everywhere, teardown),
        cmocka_unit_test_teardown(test_timestamps_backwards_repeated_or_jumping_keep_the_estimate, teardown),
        cmocka_unit_test(test_replay_names_scans_whose_time_runs_backwards),
        cmocka_unit_test_teardown(test_odometry_spike_of_kilometres_is_rejected_and_passes, teardown),
        cmocka_unit_test_teardown(test_odometry_reset_of_kilometres_is_followed_after_one_rejection, teardown),
        cmocka_unit_test(test_log_cut_mid_line_keeps_the_lines_before_and_says_so),
        cmocka_unit_test(test_telegrams_with_wrong_crc_or_length_are_dropped_and_counted),
        cmocka_unit_test_teardown(test_pioneer_position_wrap_is_continuous_motion, teardown),
        cmocka_unit_test_teardown(test_map_full_to_its_edge_clips_and_never_writes_outside, teardown),
        cmocka_unit_test(test_damaged_or_truncated_snapshot_is_refused_and_map_kept),
        cmocka_unit_test(test_robot_config_with_bad_values_is_refused_naming_key_and_line),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

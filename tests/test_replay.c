/* fgslam-replay as a program: outputs, formats, options, exit codes.
 * Runs build/bin/fgslam-replay (or $FGS_BIN_DIR/fgslam-replay) on a
 * synthetic log: a robot driving through a 6 m x 4 m box room. */
#include <dirent.h>
#include <math.h>
#include <setjmp.h>
#include <stdbool.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "snapshot_io.h"

#define SCANS 30
#define BEAMS 181
#define DEG 0.0174532925199432958

typedef struct fixture {
    char dir[64];
    char log[96];
    char out[96];
    char bin[256];
} fixture;

/* Distance from (x, y) along angle a to the walls of [-3,3] x [-2,2]. */
static double room_range(double x, double y, double a)
{
    double c = cos(a), s = sin(a), t = 1e9;
    if (c > 1e-9) t = fmin(t, (3.0 - x) / c);
    if (c < -1e-9) t = fmin(t, (-3.0 - x) / c);
    if (s > 1e-9) t = fmin(t, (2.0 - y) / s);
    if (s < -1e-9) t = fmin(t, (-2.0 - y) / s);
    return t;
}

/* Truth: x = -1 + 0.1 i, y = 0.02 i, heading 0.01 i. Odometry: the truth
 * seen from a frame at (10, -5, 1). bad_line: a malformed line after scan 9. */
static void write_log(const char *path, bool bad_line)
{
    FILE *f = fopen(path, "w");
    int i, b;
    assert_non_null(f);
    fprintf(f, "# synthetic\nPARAM robot_frontlaser_offset 0.0 nohost 0\n");
    for (i = 0; i < SCANS; i++) {
        double x = -1.0 + 0.1 * i, y = 0.02 * i, th = 0.01 * i;
        double ox = 10.0 + cos(1.0) * x - sin(1.0) * y, oy = -5.0 + sin(1.0) * x + cos(1.0) * y, oth = 1.0 + th;
        fprintf(f, "FLASER %d", BEAMS);
        for (b = 0; b < BEAMS; b++) {
            fprintf(f, " %.3f", room_range(x, y, th + (b - 90) * DEG));
        }
        fprintf(f, " %.6f %.6f %.6f %.6f %.6f %.6f %.6f test %.6f\n", ox, oy, oth, ox, oy, oth, 1000.123456 + 0.25 * i,
                1000.0 + 0.25 * i);
        if (bad_line && i == 9) {
            fprintf(f, "FLASER 3 1.0 2.0\n");
        }
    }
    fclose(f);
}

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    const char *bin = getenv("FGS_BIN_DIR");
    if (f == NULL) {
        return -1;
    }
    strcpy(f->dir, "/tmp/fgs_test_replay_XXXXXX");
    if (mkdtemp(f->dir) == NULL) {
        free(f);
        return -1;
    }
    snprintf(f->log, sizeof f->log, "%s/in.log", f->dir);
    snprintf(f->out, sizeof f->out, "%s/out", f->dir);
    snprintf(f->bin, sizeof f->bin, "%s/fgslam-replay", bin != NULL ? bin : "build/bin");
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", f->dir);
    if (system(cmd) != 0) {
        fprintf(stderr, "could not remove %s\n", f->dir);
    }
    free(f);
    return 0;
}

/* Runs the tool with args (shell words), output discarded; its exit code. */
static int run(const fixture *f, const char *args)
{
    char cmd[1024];
    int st;
    if (access(f->bin, X_OK) != 0) {
        fail_msg("%s not built (run make tools first)", f->bin);
    }
    snprintf(cmd, sizeof cmd, "'%s' %s >/dev/null 2>&1", f->bin, args);
    st = system(cmd);
    assert_true(WIFEXITED(st));
    return WEXITSTATUS(st);
}

static int run_on_log(const fixture *f, const char *extra)
{
    char args[512];
    snprintf(args, sizeof args, "'%s' -o '%s' --map-size 256 %s", f->log, f->out, extra);
    return run(f, args);
}

static unsigned count_lines(const char *path)
{
    FILE *fp = fopen(path, "r");
    int c;
    unsigned n = 0;
    assert_non_null(fp);
    while ((c = fgetc(fp)) != EOF) {
        n += c == '\n';
    }
    fclose(fp);
    return n;
}

static const char *out_file(const fixture *f, const char *name)
{
    static char p[160];
    snprintf(p, sizeof p, "%s/%s", f->out, name);
    return p;
}

static void test_bad_usage_exits_1(void **state)
{
    fixture *f = *state;
    write_log(f->log, false);
    assert_int_equal(run(f, ""), 1);
    assert_int_equal(run_on_log(f, "--no-such-option"), 1);
    assert_int_equal(run_on_log(f, "--surface wood"), 1);
    assert_int_equal(run_on_log(f, "--map-size"), 1);
}

static void test_missing_log_exits_2(void **state)
{
    fixture *f = *state;
    assert_int_equal(run_on_log(f, ""), 2);
}

static void test_unwritable_output_directory_exits_3(void **state)
{
    fixture *f = *state;
    char args[512];
    write_log(f->log, false);
    /* a directory below a regular file cannot exist */
    snprintf(args, sizeof args, "'%s' -o '%s/sub' --map-size 256", f->log, f->log);
    assert_int_equal(run(f, args), 3);
}

static void test_snapshot_option_writes_a_loadable_map(void **state)
{
    fixture *f = *state;
    fgs_grid g;
    void *mem = NULL;
    char err[256];
    write_log(f->log, false);
    assert_int_equal(run_on_log(f, "--snapshot"), 0);
    assert_int_equal(fgs_snapio_load(out_file(f, "map.fgsmap"), &g, &mem, NULL, err, sizeof err), FGS_OK);
    assert_true(g.occupied > 0);
    assert_true(g.width >= 256); /* the map size run_on_log asks for */
    assert_int_equal(access(out_file(f, "loops.csv"), R_OK), 0);
    free(mem);
}

static void test_writes_every_output_with_one_line_per_scan(void **state)
{
    fixture *f = *state;
    FILE *fp;
    char line[512];
    int i = 0;
    write_log(f->log, false);
    assert_int_equal(run_on_log(f, "--seed 3"), 0);
    assert_int_equal(count_lines(out_file(f, "trajectory.tum")), SCANS);
    assert_int_equal(count_lines(out_file(f, "stats.csv")), SCANS + 1);
    assert_int_equal(access(out_file(f, "map.pgm"), R_OK), 0);
    assert_int_equal(access(out_file(f, "map.yaml"), R_OK), 0);
    assert_int_equal(access(out_file(f, "map.png"), R_OK), 0);
    fp = fopen(out_file(f, "trajectory.tum"), "r");
    assert_non_null(fp);
    while (fgets(line, sizeof line, fp) != NULL) {
        char stamp[32];
        double t, x, y, z, qx, qy, qz, qw;
        assert_int_equal(sscanf(line, "%lf %lf %lf %lf %lf %lf %lf %lf", &t, &x, &y, &z, &qx, &qy, &qz, &qw), 8);
        /* the log's own stamp, to the microsecond */
        snprintf(stamp, sizeof stamp, "%.6f ", 1000.123456 + 0.25 * i);
        assert_memory_equal(line, stamp, strlen(stamp));
        assert_float_equal(z, 0.0, 1e-12);
        assert_float_equal(qx, 0.0, 1e-12);
        assert_float_equal(qy, 0.0, 1e-12);
        assert_float_equal(qz * qz + qw * qw, 1.0, 1e-6);
        i++;
    }
    fclose(fp);
    fp = fopen(out_file(f, "stats.csv"), "r");
    assert_non_null(fp);
    assert_non_null(fgets(line, sizeof line, fp));
    assert_string_equal(line, "index,t,r_s,r_theta,samples,generations,evaluations,best_fitness,match,time_us,recovery,map_skipped\n");
    fclose(fp);
}

static void test_odometry_only_trajectory_is_the_odometry_from_the_first_scan(void **state)
{
    fixture *f = *state;
    FILE *fp;
    int i = 0;
    double t, x, y, z, qx, qy, qz, qw;
    write_log(f->log, false);
    assert_int_equal(run_on_log(f, "--odometry-only"), 0);
    fp = fopen(out_file(f, "trajectory.tum"), "r");
    assert_non_null(fp);
    while (fscanf(fp, "%lf %lf %lf %lf %lf %lf %lf %lf", &t, &x, &y, &z, &qx, &qy, &qz, &qw) == 8) {
        /* truth relative to its first pose (-1, 0, 0): the odometry frame's
         * (10, -5, 1) offset must not show */
        assert_float_equal(x, 0.1 * i, 2e-3);
        assert_float_equal(y, 0.02 * i, 2e-3);
        assert_float_equal(2.0 * atan2(qz, qw), 0.01 * i, 1e-4);
        i++;
    }
    fclose(fp);
    assert_int_equal(i, SCANS);
}

static void test_malformed_line_is_skipped_unless_strict(void **state)
{
    fixture *f = *state;
    write_log(f->log, true);
    assert_int_equal(run_on_log(f, "--odometry-only"), 0);
    assert_int_equal(count_lines(out_file(f, "trajectory.tum")), SCANS);
    remove(out_file(f, "trajectory.tum"));
    assert_int_equal(run_on_log(f, "--odometry-only --strict"), 2);
    assert_int_equal(access(out_file(f, "trajectory.tum"), F_OK), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_bad_usage_exits_1, setup, teardown),
        cmocka_unit_test_setup_teardown(test_missing_log_exits_2, setup, teardown),
        cmocka_unit_test_setup_teardown(test_unwritable_output_directory_exits_3, setup, teardown),
        cmocka_unit_test_setup_teardown(test_snapshot_option_writes_a_loadable_map, setup, teardown),
        cmocka_unit_test_setup_teardown(test_writes_every_output_with_one_line_per_scan, setup, teardown),
        cmocka_unit_test_setup_teardown(test_odometry_only_trajectory_is_the_odometry_from_the_first_scan, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_malformed_line_is_skipped_unless_strict, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* fgslam-truthcheck: a log whose logged poses agree with its scans passes;
 * one pose turned 10 deg is the one scan listed; the scans fit their poses
 * best at the logged scale. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <sys/wait.h>
#include <cmocka.h>

#include "synth.h"

static char dir[64];

static const char *bin_dir(void)
{
    const char *b = getenv("FGS_BIN_DIR");
    return b != NULL ? b : "build/bin";
}

/* A walk through a room: 30 scans 0.1 m and 2 deg apart; scan `bad` (or
 * none, -1) logged with its heading 10 deg off. */
static void write_log(const char *path, int bad)
{
    synth_world w;
    fgs_scan scan;
    FILE *f = fopen(path, "w");
    int k;
    uint16_t i;
    assert_non_null(f);
    synth_room(&w, 8, 6);
    for (k = 0; k < 30; k++) {
        double x = -1.5 + 0.1 * k, y = -0.5 + 0.03 * k, th = 0.035 * k, lth = th + (k == bad ? 0.1745 : 0);
        synth_scan(&w, x, y, th, 181, 20, 0.005, (uint32_t)k + 1, &scan);
        fprintf(f, "FLASER 181");
        for (i = 0; i < scan.count; i++) {
            fprintf(f, " %.3f", scan.range_mm[i] == FGS_RANGE_NONE ? 20.0 : scan.range_mm[i] / 1000.0);
        }
        fprintf(f, " %.4f %.4f %.5f %.4f %.4f %.5f %.3f host %.3f\n", x, y, lth, x, y, lth, 1.0 + k, 1.0 + k);
    }
    fclose(f);
}

static int setup(void **state)
{
    (void)state;
    strcpy(dir, "/tmp/fgs_test_truth_XXXXXX");
    return mkdtemp(dir) == NULL ? -1 : 0;
}

static int teardown(void **state)
{
    char cmd[160];
    (void)state;
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* Runs the tool on the log with extra options; returns its output (static). */
static const char *check_with(int bad, const char *opts)
{
    static char out[4096];
    char log[96], cmd[512];
    FILE *p;
    size_t n;
    snprintf(log, sizeof log, "%s/walk.log", dir);
    write_log(log, bad);
    snprintf(cmd, sizeof cmd, "%s/fgslam-truthcheck %s %s 2>&1", bin_dir(), log, opts); /* a cross build's bin dir wraps its emulator */
    p = popen(cmd, "r");
    assert_non_null(p);
    n = fread(out, 1, sizeof out - 1, p);
    out[n] = '\0';
    assert_int_equal(pclose(p), 0);
    print_message("%s", out);
    return out;
}

static const char *check(int bad) { return check_with(bad, ""); }

static double mean_fitness(const char *scale)
{
    char opts[32];
    const char *at;
    snprintf(opts, sizeof opts, "--scale %s", scale);
    at = strstr(check_with(-1, opts), "mean fitness ");
    assert_non_null(at);
    return atof(at + strlen("mean fitness "));
}

static void test_scans_fit_best_at_the_logged_scale(void **state)
{
    double at1;
    (void)state;
    at1 = mean_fitness("1.0");
    assert_true(at1 > 0);
    assert_true(mean_fitness("0.95") < at1);
    assert_true(mean_fitness("1.05") < at1);
}

static void test_consistent_poses_pass(void **state)
{
    (void)state;
    assert_non_null(strstr(check(-1), ": 0 of 29 scans"));
}

static void test_a_pose_turned_10_deg_is_listed(void **state)
{
    const char *out;
    (void)state;
    out = check(17);
    assert_non_null(strstr(out, "scan 17: "));
    assert_non_null(strstr(out, ": 1 of 29 scans"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_consistent_poses_pass),
        cmocka_unit_test(test_a_pose_turned_10_deg_is_listed),
        cmocka_unit_test(test_scans_fit_best_at_the_logged_scale),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

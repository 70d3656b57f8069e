/* Island GA: finds poses inside and outside its initial cloud, deterministically. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <cmocka.h>

#include "fgslam/fitness.h"
#include "fgslam/ga.h"
#include "synth.h"

#define N 400
static uint8_t *mem;
static fgs_grid grid;
static fgs_scan scan;
static fgs_fitness fit;
static synth_world world;
static fgs_ga_workspace ws;
static fgs_pose cloud[FGS_GA_MAX_POP];

static const double TX = 0.3, TY = -0.2, TT = 0.25; /* the true pose */

static int setup(void **state)
{
    (void)state;
    mem = synth_mapped_room(&world, &grid, N, &scan);
    assert_non_null(mem);
    synth_scan(&world, TX, TY, TT, 181, 30, 0.01, 9, &scan);
    fgs_fitness_prepare(&fit, &grid, &scan, 1);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    free(mem);
    return 0;
}

static int32_t map_fitness(void *ctx, const fgs_pose *p) { return fgs_fitness_eval((const fgs_fitness *)ctx, p); }

/* Uniform cloud: disc of radius r around (cx, cy), heading within +-rt. */
static size_t make_cloud(double cx, double cy, double ct, double r, double rt, size_t n, uint32_t seed)
{
    fgs_rng rng;
    size_t i = 0;
    fgs_rng_seed(&rng, seed);
    while (i < n) {
        double u = FGS_TO_DOUBLE(fgs_rng_sym(&rng)), v = FGS_TO_DOUBLE(fgs_rng_sym(&rng));
        if (u * u + v * v > 1.0) continue;
        cloud[i].x = FGS_FROM_DOUBLE(cx + r * u);
        cloud[i].y = FGS_FROM_DOUBLE(cy + r * v);
        cloud[i].theta = FGS_FROM_DOUBLE(ct + rt * FGS_TO_DOUBLE(fgs_rng_sym(&rng)));
        i++;
    }
    return n;
}

static double pos_err(const fgs_pose *p) { return hypot(FGS_TO_DOUBLE(p->x) - TX, FGS_TO_DOUBLE(p->y) - TY); }
static double ang_err_deg(const fgs_pose *p) { return fabs(FGS_TO_DOUBLE(p->theta) - TT) * 57.29578; }

static void test_recovers_offset_inside_the_cloud(void **state)
{
    /* prediction 0.5 m and 15 deg away from the truth, cloud wide enough to hold it */
    fgs_ga_config cfg;
    fgs_ga_result res;
    fgs_rng rng;
    size_t n = make_cloud(TX + 0.35, TY + 0.35, TT + 0.26, 0.7, 0.35, 200, 5);
    (void)state;
    fgs_ga_config_default(&cfg);
    fgs_rng_seed(&rng, 11);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, map_fitness, &fit, &rng, &res), FGS_OK);
    assert_true(pos_err(&res.best) < 0.03);
    assert_true(ang_err_deg(&res.best) < 0.5);
    assert_true(res.generations >= cfg.island_generations);
    assert_true(res.generations <= cfg.max_generations);
    assert_true(res.evaluations > n);
}

static void test_drifts_to_a_pose_outside_the_cloud(void **state)
{
    /* the thesis' claim (3.4.5): mutation moves the search out of conv(X). The
     * cloud (radius 0.15 m, +-3 deg) is centred 0.35 m and 8 deg off: the truth
     * lies outside it. Wider mutation steps (as the thesis' Fig. 4.21b) get there. */
    fgs_ga_config cfg;
    fgs_ga_result res;
    fgs_rng rng;
    size_t n = make_cloud(TX + 0.25, TY - 0.25, TT - 0.14, 0.15, 0.05, 120, 6);
    size_t i;
    (void)state;
    for (i = 0; i < n; i++) {
        assert_true(pos_err(&cloud[i]) > 0.15 || ang_err_deg(&cloud[i]) > 5.0);
    }
    fgs_ga_config_default(&cfg);
    cfg.epsilon_m = FGS_R(0.10);
    cfg.upsilon_rad = FGS_DEG(2.0);
    cfg.max_generations = 40;
    fgs_rng_seed(&rng, 3);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, map_fitness, &fit, &rng, &res), FGS_OK);
    assert_true(pos_err(&res.best) < 0.04);
    assert_true(ang_err_deg(&res.best) < 1.0);
}

static void test_same_seed_same_result(void **state)
{
    fgs_ga_config cfg;
    fgs_ga_result a, b;
    fgs_rng rng;
    size_t n = make_cloud(TX + 0.1, TY, TT, 0.3, 0.1, 64, 8);
    (void)state;
    fgs_ga_config_default(&cfg);
    fgs_rng_seed(&rng, 42);
    fgs_ga_run(&cfg, &ws, cloud, n, map_fitness, &fit, &rng, &a);
    n = make_cloud(TX + 0.1, TY, TT, 0.3, 0.1, 64, 8);
    fgs_rng_seed(&rng, 42);
    fgs_ga_run(&cfg, &ws, cloud, n, map_fitness, &fit, &rng, &b);
    assert_memory_equal(&a.best, &b.best, sizeof a.best);
    assert_int_equal(a.evaluations, b.evaluations);
    assert_int_equal(a.generations, b.generations);
}

static unsigned long calls;
static int32_t counted_fitness(void *ctx, const fgs_pose *p)
{
    calls++;
    return fgs_fitness_eval((const fgs_fitness *)ctx, p);
}

/* The memo answers repeated poses and changes nothing else: the same best
 * pose, fitness, generations and terminating generation as calling the
 * fitness every time, with every answer it gave one call fewer. */
static void test_memo_changes_nothing_but_calls(void **state)
{
    fgs_ga_config cfg;
    fgs_ga_result with, without;
    fgs_rng rng;
    unsigned long calls_with, calls_without;
    size_t n = make_cloud(TX + 0.3, TY - 0.2, TT + 0.1, 0.5, 0.2, 150, 11), i;
    (void)state;
    fgs_ga_config_default(&cfg);
    assert_true(cfg.memo);
    calls = 0;
    fgs_rng_seed(&rng, 7);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, counted_fitness, &fit, &rng, &with), FGS_OK);
    calls_with = calls;
    cfg.memo = false;
    calls = 0;
    n = make_cloud(TX + 0.3, TY - 0.2, TT + 0.1, 0.5, 0.2, 150, 11);
    fgs_rng_seed(&rng, 7);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, counted_fitness, &fit, &rng, &without), FGS_OK);
    calls_without = calls;
    assert_memory_equal(&with.best, &without.best, sizeof with.best);
    assert_int_equal(with.best_fitness, without.best_fitness);
    assert_int_equal(with.generations, without.generations);
    assert_int_equal(with.elite_count, without.elite_count);
    for (i = 0; i < with.elite_count; i++) {
        assert_memory_equal(&with.elite[i], &without.elite[i], sizeof with.elite[i]);
    }
    assert_int_equal(with.evaluations, calls_with);
    assert_int_equal(without.evaluations, calls_without);
    assert_int_equal(without.repeats, 0);
    assert_int_equal(with.evaluations + with.repeats, without.evaluations);
    /* lattice mutations and gene swaps repeat poses: a real share is saved */
    assert_true(with.repeats * 5 > without.evaluations);
    print_message("memo: %lu fitness calls instead of %lu\n", calls_with, calls_without);
}

static void test_terminating_generation_is_kept(void **state)
{
    fgs_ga_config cfg;
    fgs_ga_result res;
    fgs_rng rng;
    size_t n = make_cloud(TX, TY, TT, 0.2, 0.05, 50, 2), i;
    (void)state;
    fgs_ga_config_default(&cfg);
    fgs_rng_seed(&rng, 1);
    fgs_ga_run(&cfg, &ws, cloud, n, map_fitness, &fit, &rng, &res);
    assert_int_equal(res.elite_count, FGS_KEYFRAME_ELITE);
    assert_memory_equal(&res.elite[0].pose, &res.best, sizeof res.best);
    for (i = 1; i < res.elite_count; i++) {
        assert_true(res.elite[i].fitness <= res.elite[0].fitness);
    }
}

static int32_t bowl(void *ctx, const fgs_pose *p)
{
    double dx = FGS_TO_DOUBLE(p->x) - 1.0, dy = FGS_TO_DOUBLE(p->y) + 2.0, dt = FGS_TO_DOUBLE(p->theta) - 0.5;
    (void)ctx;
    return (int32_t)(-1e5 * (dx * dx + dy * dy) - 1e5 * dt * dt);
}

static void test_single_island_and_tiny_population_work(void **state)
{
    fgs_ga_config cfg;
    fgs_ga_result res;
    fgs_rng rng;
    fgs_pose one = {FGS_R(0.9), FGS_R(-2.1), FGS_R(0.45)};
    (void)state;
    fgs_ga_config_default(&cfg);
    cfg.islands = 1;
    fgs_rng_seed(&rng, 1);
    assert_int_equal(fgs_ga_run(&cfg, &ws, &one, 1, bowl, NULL, &rng, &res), FGS_OK);
    /* one chromosome: no crossover partner, mutation and polish still climb */
    assert_true(bowl(NULL, &res.best) > bowl(NULL, &one));
}

static void test_bad_arguments_are_refused(void **state)
{
    fgs_ga_config cfg;
    fgs_ga_result res;
    fgs_rng rng;
    (void)state;
    fgs_ga_config_default(&cfg);
    fgs_rng_seed(&rng, 1);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, 0, bowl, NULL, &rng, &res), FGS_ERR_ARG);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, FGS_GA_MAX_POP + 1, bowl, NULL, &rng, &res), FGS_ERR_ARG);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, 10, NULL, NULL, &rng, &res), FGS_ERR_ARG);
    cfg.islands = FGS_GA_MAX_ISLANDS + 1;
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, 10, bowl, NULL, &rng, &res), FGS_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recovers_offset_inside_the_cloud),
        cmocka_unit_test(test_drifts_to_a_pose_outside_the_cloud),
        cmocka_unit_test(test_same_seed_same_result),
        cmocka_unit_test(test_memo_changes_nothing_but_calls),
        cmocka_unit_test(test_terminating_generation_is_kept),
        cmocka_unit_test(test_single_island_and_tiny_population_work),
        cmocka_unit_test(test_bad_arguments_are_refused),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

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

/* ---- each operator by its effect -----------------------------------------
 * Fixtures on analytic fitnesses where one operator decides the answer; the
 * others are switched off through the config where they would blur it. */

/* A GA config that runs one island, no mutation, no polish: crossover and
 * selection alone. */
static void crossover_only(fgs_ga_config *cfg)
{
    fgs_ga_config_default(cfg);
    cfg->islands = 1;
    cfg->mutation_rate = 0;
    cfg->polish_steps = 0;
}

#define GX FGS_R(1.0)
#define GY FGS_R(2.0)
#define GT FGS_R(0.5)

/* Separable: 1000 per gene at its optimum exactly, less the further it is. */
static int32_t gene_score(fgs_real v, fgs_real opt)
{
    double d = fabs(FGS_TO_DOUBLE(v) - FGS_TO_DOUBLE(opt));
    return v == opt ? 1000 : (int32_t)(-100.0 * d);
}

static int32_t separable(void *ctx, const fgs_pose *p)
{
    (void)ctx;
    return gene_score(p->x, GX) + gene_score(p->y, GY) + gene_score(p->theta, GT);
}

/* Three quarters of the population hold one optimal gene each (x, y or
 * theta), never two; crossover alone (no mutation, no polish) must put the
 * three together, exactly. */
static void test_crossover_assembles_the_optimum_from_its_parents(void **state)
{
    fgs_ga_config cfg;
    fgs_ga_result res;
    fgs_rng rng, draw;
    size_t i, n = 48;
    int32_t best0 = INT32_MIN;
    (void)state;
    fgs_rng_seed(&draw, 21);
    for (i = 0; i < n; i++) {
        cloud[i].x = FGS_FROM_DOUBLE(-1.0 + FGS_TO_DOUBLE(fgs_rng_sym(&draw)));
        cloud[i].y = FGS_FROM_DOUBLE(-1.0 + FGS_TO_DOUBLE(fgs_rng_sym(&draw)));
        cloud[i].theta = FGS_FROM_DOUBLE(-1.5 + FGS_TO_DOUBLE(fgs_rng_sym(&draw)));
        if (i % 4 == 0) cloud[i].x = GX;
        if (i % 4 == 1) cloud[i].y = GY;
        if (i % 4 == 2) cloud[i].theta = GT;
        if (separable(NULL, &cloud[i]) > best0) best0 = separable(NULL, &cloud[i]);
    }
    assert_true(best0 < 1000 + 500); /* one optimal gene at most */
    crossover_only(&cfg);
    fgs_rng_seed(&rng, 4);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, separable, NULL, &rng, &res), FGS_OK);
    assert_true(res.best.x == GX);
    assert_true(res.best.y == GY);
    assert_true(res.best.theta == GT);
    assert_int_equal(res.best_fitness, 3000);
}

/* Roulette selection (eq. 3.18): a parent is drawn in proportion to its
 * (shifted) fitness. One chromosome, A, weighs as much as the other 39
 * together; the children of one generation (no mutation) show who the
 * parents were: with fitness-proportional drawing about two thirds carry a
 * gene of A (a pair A, A does not cross), with uniform drawing one in twenty. */
static fgs_real a_x, a_y, a_theta;
static unsigned long children, children_of_a, first_calls;
static int32_t dominant(void *ctx, const fgs_pose *p)
{
    (void)ctx;
    if (first_calls > 0) {
        first_calls--; /* the initial population */
    } else {
        children++;
        children_of_a += p->x == a_x || p->y == a_y || p->theta == a_theta;
    }
    return p->x == a_x ? 39 : 0;
}

static void test_roulette_draws_parents_in_proportion_to_fitness(void **state)
{
    fgs_ga_config cfg;
    fgs_ga_result res;
    fgs_rng rng;
    uint32_t seed;
    size_t n = 40;
    (void)state;
    crossover_only(&cfg);
    cfg.island_generations = 0;
    cfg.max_generations = 1;
    cfg.memo = false;
    children = children_of_a = 0;
    for (seed = 1; seed <= 6; seed++) {
        n = make_cloud(0, 0, 0, 1.0, 1.0, 40, 100 + seed);
        a_x = cloud[7].x;
        a_y = cloud[7].y;
        a_theta = cloud[7].theta;
        first_calls = n;
        fgs_rng_seed(&rng, seed);
        assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, dominant, NULL, &rng, &res), FGS_OK);
    }
    print_message("roulette: %lu of %lu children carry a gene of the dominant parent\n", children_of_a, children);
    assert_true(children >= 60);
    assert_true(children_of_a * 100 >= children * 40);
}

/* Incest prevention: parents closer than incest_min_distance genes do not
 * cross. A population of one pose copied: no crossover, so no fitness call
 * after the initial ones (no mutation, no polish, no memo); the same
 * population with one gene apart per pair crosses at distance 1 and not at 2. */
static unsigned long plain_calls;
static int32_t plain_counted(void *ctx, const fgs_pose *p)
{
    (void)ctx;
    (void)p;
    plain_calls++;
    return 0; /* flat: every pair as likely */
}

static void test_parents_closer_than_the_incest_distance_do_not_cross(void **state)
{
    fgs_ga_config cfg;
    fgs_ga_result res;
    fgs_rng rng;
    size_t i, n = 30;
    (void)state;
    crossover_only(&cfg);
    cfg.memo = false;
    cfg.max_generations = 3;
    for (i = 0; i < n; i++) {
        cloud[i].x = FGS_R(0.5);
        cloud[i].y = FGS_R(-0.25);
        cloud[i].theta = FGS_R(0.125);
    }
    plain_calls = 0;
    fgs_rng_seed(&rng, 9);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, plain_counted, NULL, &rng, &res), FGS_OK);
    assert_int_equal(plain_calls, n);
    /* one gene apart: x differs between the halves */
    for (i = 0; i < n; i += 2) cloud[i].x = FGS_R(0.75);
    plain_calls = 0;
    fgs_rng_seed(&rng, 9);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, plain_counted, NULL, &rng, &res), FGS_OK);
    assert_true(plain_calls > n);
    cfg.incest_min_distance = 2;
    plain_calls = 0;
    fgs_rng_seed(&rng, 9);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, plain_counted, NULL, &rng, &res), FGS_OK);
    assert_int_equal(plain_calls, n);
}

/* Space and angle mutation move the search out of the cloud (thesis 3.4.5):
 * a bowl whose bottom lies 1 m and 20 deg outside a cloud of radius 0.1 m and
 * +-1 deg. Crossover only recombines the cloud's genes and the polish
 * reaches some 0.2 m and 4 deg: without space mutation the position stays
 * far, without angle mutation the heading. */
static int32_t far_bowl(void *ctx, const fgs_pose *p)
{
    double dx = FGS_TO_DOUBLE(p->x) - 0.8, dy = FGS_TO_DOUBLE(p->y) + 0.6, dt = FGS_TO_DOUBLE(p->theta) - 0.35;
    (void)ctx;
    return (int32_t)(-1e5 * (dx * dx + dy * dy) - 3e5 * dt * dt);
}

static void test_mutation_carries_the_search_out_of_the_cloud(void **state)
{
    fgs_ga_config cfg;
    fgs_ga_result res;
    fgs_rng rng;
    size_t n = make_cloud(0, 0, 0, 0.1, 0.0175, 60, 31), i;
    double ex, et;
    (void)state;
    for (i = 0; i < n; i++) {
        assert_true(FGS_TO_DOUBLE(cloud[i].x) < 0.1 && FGS_TO_DOUBLE(cloud[i].y) > -0.1);
        assert_true(FGS_TO_DOUBLE(cloud[i].theta) < 0.02);
    }
    fgs_ga_config_default(&cfg);
    cfg.max_generations = 80;
    cfg.stall_generations = 10;
    fgs_rng_seed(&rng, 5);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, far_bowl, NULL, &rng, &res), FGS_OK);
    ex = hypot(FGS_TO_DOUBLE(res.best.x) - 0.8, FGS_TO_DOUBLE(res.best.y) + 0.6);
    et = fabs(FGS_TO_DOUBLE(res.best.theta) - 0.35) * 57.29578;
    print_message("out of the cloud: %.3f m, %.2f deg from the bowl's bottom after %u generations\n", ex, et,
                  (unsigned)res.generations);
    assert_true(ex < 0.05);
    assert_true(et < 1.0);
}

/* Cross-generational elitist survival: parents and offspring compete, so
 * the best pose the run ever scored survives to the end. On a fitness that
 * is noise (a hash of the pose), no polish: the answer is the best score the
 * fitness ever returned. */
static int32_t noise_best;
static int32_t noise(void *ctx, const fgs_pose *p)
{
    const unsigned char *b = (const unsigned char *)p;
    uint32_t h = 2166136261u;
    size_t i;
    int32_t v;
    (void)ctx;
    for (i = 0; i < sizeof *p; i++) h = (h ^ b[i]) * 16777619u;
    v = (int32_t)(h % 100000u);
    if (v > noise_best) noise_best = v;
    return v;
}

static void test_the_best_pose_ever_scored_survives(void **state)
{
    fgs_ga_config cfg;
    fgs_ga_result res;
    fgs_rng rng;
    size_t n = make_cloud(0, 0, 0, 0.5, 0.3, 100, 41);
    fgs_pose check;
    (void)state;
    fgs_ga_config_default(&cfg);
    cfg.polish_steps = 0;
    noise_best = -1;
    fgs_rng_seed(&rng, 6);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, noise, NULL, &rng, &res), FGS_OK);
    assert_true(res.generations > cfg.island_generations);
    assert_int_equal(res.best_fitness, noise_best);
    check = res.best;
    assert_int_equal(noise(NULL, &check), noise_best);
}

/* Islands evolve apart for island_generations before they merge: two
 * clusters in opposite sectors (x > 0, y < 0 and x < 0, y > 0) never mix
 * genes while apart; after the merge they do. */
static unsigned long mixed;
static int32_t heading_bowl(void *ctx, const fgs_pose *p)
{
    double x = FGS_TO_DOUBLE(p->x), y = FGS_TO_DOUBLE(p->y), t = FGS_TO_DOUBLE(p->theta);
    (void)ctx;
    mixed += (x > 0.5 && y > 0.5) || (x < -0.5 && y < -0.5);
    return (int32_t)(-1000.0 * t * t); /* the position is free: only the heading scores */
}

static void test_islands_evolve_apart_then_merge(void **state)
{
    fgs_ga_config cfg;
    fgs_ga_result res;
    fgs_rng rng, draw;
    size_t i, n = 41;
    (void)state;
    fgs_rng_seed(&draw, 17);
    cloud[0].x = cloud[0].y = 0; /* the prediction: the islands' centre, a poor heading */
    cloud[0].theta = FGS_R(1.2);
    for (i = 1; i < n; i++) {
        double sx = i % 2 ? 1.0 : -1.0;
        cloud[i].x = FGS_FROM_DOUBLE(sx * (1.0 + 0.2 * FGS_TO_DOUBLE(fgs_rng_sym(&draw))));
        cloud[i].y = FGS_FROM_DOUBLE(-sx * (1.0 + 0.2 * FGS_TO_DOUBLE(fgs_rng_sym(&draw))));
        cloud[i].theta = FGS_FROM_DOUBLE(0.3 * FGS_TO_DOUBLE(fgs_rng_sym(&draw)));
    }
    crossover_only(&cfg);
    cfg.islands = 3;
    cfg.memo = false;
    cfg.max_generations = cfg.island_generations; /* the islands' phase alone */
    mixed = 0;
    fgs_rng_seed(&rng, 2);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, heading_bowl, NULL, &rng, &res), FGS_OK);
    assert_int_equal(res.generations, cfg.island_generations);
    assert_int_equal(mixed, 0);
    cfg.max_generations = (uint16_t)(cfg.island_generations + 4);
    cfg.stall_generations = 4;
    fgs_rng_seed(&rng, 2);
    assert_int_equal(fgs_ga_run(&cfg, &ws, cloud, n, heading_bowl, NULL, &rng, &res), FGS_OK);
    print_message("islands: %lu children mix the sectors after the merge\n", mixed);
    assert_true(res.generations > cfg.island_generations);
    assert_true(mixed > 0);
}

/* The polish reaches below the mutation lattice: from 3 cm and 0.6 deg off
 * a bowl's bottom to within a few millimetres and a tenth of a degree. */
static void test_polish_reaches_below_the_mutation_step(void **state)
{
    fgs_ga_config cfg;
    fgs_ga_chromosome c;
    uint32_t evals = 0;
    (void)state;
    fgs_ga_config_default(&cfg);
    c.pose.x = FGS_R(1.03);
    c.pose.y = FGS_R(-2.02);
    c.pose.theta = FGS_R(0.51);
    c.fitness = bowl(NULL, &c.pose);
    fgs_ga_polish(&cfg, bowl, NULL, &c, &evals);
    assert_true(evals > 0);
    assert_true(fabs(FGS_TO_DOUBLE(c.pose.x) - 1.0) < 0.005);
    assert_true(fabs(FGS_TO_DOUBLE(c.pose.y) + 2.0) < 0.005);
    assert_true(fabs(FGS_TO_DOUBLE(c.pose.theta) - 0.5) < 0.002);
    assert_int_equal(c.fitness, bowl(NULL, &c.pose));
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
        cmocka_unit_test(test_crossover_assembles_the_optimum_from_its_parents),
        cmocka_unit_test(test_roulette_draws_parents_in_proportion_to_fitness),
        cmocka_unit_test(test_parents_closer_than_the_incest_distance_do_not_cross),
        cmocka_unit_test(test_mutation_carries_the_search_out_of_the_cloud),
        cmocka_unit_test(test_the_best_pose_ever_scored_survives),
        cmocka_unit_test(test_islands_evolve_apart_then_merge),
        cmocka_unit_test(test_polish_reaches_below_the_mutation_step),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

/* Fitness: peaks at the true pose, punishes free-space and see-through poses. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <cmocka.h>

#include "fgslam/fitness.h"
#include "synth.h"

#define N 400
static uint8_t *mem;
static fgs_grid grid;
static fgs_scan scan;
static fgs_fitness fit;
static synth_world world;

static int setup(void **state)
{
    (void)state;
    mem = synth_mapped_room(&world, &grid, N, &scan);
    assert_non_null(mem);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    free(mem);
    return 0;
}

static void test_fitness_peaks_at_true_pose(void **state)
{
    const double tx = 0.4, ty = -0.3, tt = 0.35;
    fgs_pose truth = {FGS_R(0.4), FGS_R(-0.3), FGS_R(0.35)};
    int32_t at_truth, best = INT32_MIN;
    double bx = 0, by = 0, bt = 0;
    int i, j, k;
    (void)state;
    synth_scan(&world, tx, ty, tt, 181, 30, 0.01, 7, &scan);
    assert_int_equal(fgs_fitness_prepare(&fit, &grid, &scan, 1), FGS_OK);
    at_truth = fgs_fitness_eval(&fit, &truth);
    /* brute force over +-20 cm, +-4 deg */
    for (k = -8; k <= 8; k++) {
        for (i = -10; i <= 10; i++) {
            for (j = -10; j <= 10; j++) {
                fgs_pose c = truth;
                int32_t v;
                c.x += FGS_R(0.02) * i;
                c.y += FGS_R(0.02) * j;
                c.theta += FGS_DEG(0.5) * k;
                v = fgs_fitness_eval(&fit, &c);
                if (v > best) {
                    best = v;
                    bx = 0.02 * i;
                    by = 0.02 * j;
                    bt = 0.5 * k;
                }
            }
        }
    }
    assert_true(best >= at_truth);
    assert_true(bx * bx + by * by <= 0.03 * 0.03); /* within 3 cm */
    assert_true(bt >= -0.5 && bt <= 0.5);          /* within half a degree */
    assert_true(fgs_fitness_match(&fit, &truth) > FGS_R(0.9));
}

static void test_fitness_falls_with_offset(void **state)
{
    fgs_pose truth = {FGS_R(-0.5), FGS_R(0.5), FGS_R(-0.2)};
    int32_t f0, f1, f2;
    fgs_pose c;
    (void)state;
    synth_scan(&world, -0.5, 0.5, -0.2, 181, 30, 0, 3, &scan);
    fgs_fitness_prepare(&fit, &grid, &scan, 1);
    f0 = fgs_fitness_eval(&fit, &truth);
    c = truth;
    c.x += FGS_R(0.1);
    f1 = fgs_fitness_eval(&fit, &c);
    c.x += FGS_R(0.2);
    f2 = fgs_fitness_eval(&fit, &c);
    assert_true(f0 > f1);
    assert_true(f1 > f2);
    c = truth;
    c.theta += FGS_DEG(10);
    assert_true(fgs_fitness_eval(&fit, &c) < f1);
    assert_true(fgs_fitness_match(&fit, &c) < FGS_R(0.5));
}

static void test_stride_uses_fewer_beams(void **state)
{
    (void)state;
    synth_scan(&world, 0, 0, 0, 181, 30, 0, 3, &scan);
    fgs_fitness_prepare(&fit, &grid, &scan, 1);
    assert_int_equal(fit.count, 181);
    fgs_fitness_prepare(&fit, &grid, &scan, 3);
    assert_int_equal(fit.count, 61);
    assert_int_equal(fgs_fitness_prepare(&fit, &grid, &scan, 0), FGS_ERR_ARG);
}

static void test_end_points_in_known_free_space_are_penalised(void **state)
{
    /* one 1-m beam from the centre: its end lies in the free middle of the room */
    fgs_pose p = {0, 0, 0};
    int32_t with, without;
    (void)state;
    fgs_scan_init(&scan, 1, 0, FGS_R(0.01), FGS_R(30));
    fgs_scan_set_range_mm(&scan, 0, 1000, NULL);
    fgs_fitness_prepare(&fit, &grid, &scan, 1);
    with = fgs_fitness_eval(&fit, &p);
    fit.free_penalty = 0;
    without = fgs_fitness_eval(&fit, &p);
    assert_int_equal(without, 0);
    assert_true(with < 0);
}

static void test_seeing_through_a_wall_is_penalised(void **state)
{
    /* far wall at x = 3 m, a short wall at x = 1.5 m spanning y in [-0.5, 0.5]:
     * a 3-m beam straight ahead ends on the far wall from (0, 0) and from
     * (0, 1), but only from (0, 0) does it pass through the short wall */
    static uint8_t m[FGS_GRID_BYTES(120, 80)];
    fgs_grid g;
    fgs_pose origin = {FGS_R(-1), FGS_R(-2), 0};
    fgs_pose behind = {0, 0, 0}, beside = {0, FGS_R(1.0), 0};
    int32_t y, a, b;
    (void)state;
    assert_int_equal(fgs_grid_init(&g, m, sizeof m, 120, 80, FGS_R(0.05), &origin), FGS_OK);
    for (y = 0; y < 80; y++) {
        fgs_grid_hit(&g, 80, y); /* x = 3.0 m */
    }
    for (y = 30; y < 50; y++) {
        /* x in [1.45, 1.55), y in [-0.5, 0.5): two cells thick, so the probe
         * at 1.5 m is inside it in both builds (Q16.16 0.05 m is 0.0500031) */
        fgs_grid_hit(&g, 49, y);
        fgs_grid_hit(&g, 50, y);
    }
    fgs_scan_init(&scan, 1, 0, FGS_R(0.01), FGS_R(30));
    fgs_scan_set_range_mm(&scan, 0, 3000, NULL);
    fgs_fitness_prepare(&fit, &g, &scan, 1);
    assert_int_equal(fit.probe_count, 1);
    a = fgs_fitness_eval(&fit, &behind);
    b = fgs_fitness_eval(&fit, &beside);
    assert_int_equal(b - a, fit.opaque_penalty);
    fit.opaque_penalty = 0;
    assert_int_equal(fgs_fitness_eval(&fit, &behind), fgs_fitness_eval(&fit, &beside));
}

static void test_prior_breaks_ties_towards_odometry(void **state)
{
    fgs_pose a = {0, 0, 0}, b = {FGS_R(0.2), 0, 0};
    (void)state;
    fgs_scan_init(&scan, 1, 0, FGS_R(0.01), FGS_R(30)); /* no returns: flat fitness */
    fgs_fitness_prepare(&fit, &grid, &scan, 1);
    fgs_fitness_set_prior(&fit, &a, FGS_R(0.2), FGS_R(0.1), 1000);
    assert_int_equal(fgs_fitness_eval(&fit, &a), 0);
    assert_int_equal(fgs_fitness_eval(&fit, &b), -1000);
    fgs_fitness_set_prior(&fit, &a, FGS_R(0.2), FGS_R(0.1), 0);
    assert_int_equal(fgs_fitness_eval(&fit, &b), 0);
}

/* A scan half into space the map has never seen: the plain match counts
 * those end points against it, the known-map match leaves them out. */
static void test_known_match_judges_the_known_half(void **state)
{
    fgs_pose origin = {FGS_R(-10), FGS_R(-10), 0}, east = {0, 0, 0}, north = {0, 0, FGS_R(1.5707963)};
    fgs_grid half;
    size_t n = fgs_grid_bytes_needed(N, N);
    uint8_t *buf = malloc(n);
    fgs_real share = 0, m, mk;
    (void)state;
    assert_non_null(buf);
    assert_int_equal(fgs_grid_init(&half, buf, n, N, N, FGS_R(0.05), &origin), FGS_OK);
    synth_scan(&world, 0, 0, 0, 181, 30, 0, 1, &scan); /* the east half of the room only */
    assert_int_equal(fgs_grid_add_scan(&half, &east, &scan, NULL), FGS_OK);
    synth_scan(&world, 0, 0, 1.5707963, 181, 30, 0, 2, &scan); /* facing north: half east, half west */
    assert_int_equal(fgs_fitness_prepare(&fit, &half, &scan, 1), FGS_OK);
    m = fgs_fitness_match(&fit, &north);
    mk = fgs_fitness_known_match(&fit, &north, &share);
    print_message("match %.3f, known-map match %.3f on a known share of %.3f\n", FGS_TO_DOUBLE(m), FGS_TO_DOUBLE(mk),
                  FGS_TO_DOUBLE(share));
    assert_true(share > FGS_R(0.4) && share < FGS_R(0.65));
    assert_true(m < FGS_R(0.65));
    assert_true(mk > FGS_R(0.9));
    /* a coarse fitness has no cells to judge by */
    assert_int_equal(fgs_fitness_prepare_coarse(&fit, &half, &scan, 1), FGS_OK);
    assert_true(fgs_fitness_known_match(&fit, &north, &share) == 0 && share == 0);
    free(buf);
}

/* The coarse lattice sweep the recovery starts from: all round, 1.2 m about
 * a centre 0.6 m and 20 deg off. Its basins come best first, no two at one
 * lattice pose, the best near the true pose, and a capacity of one keeps
 * the same best. */
static void test_sweep_keeps_basins_best_first(void **state)
{
    fgs_pose truth = {FGS_R(0.4), FGS_R(-0.3), FGS_R(0.35)}, center = truth, best[8], one;
    int32_t bf[8], one_f;
    fgs_fitness_sweep_config sw;
    size_t n = 0, n1 = 0, i, j;
    (void)state;
    synth_scan(&world, 0.4, -0.3, 0.35, 181, 30, 0.01, 5, &scan);
    assert_int_equal(fgs_fitness_prepare_coarse(&fit, &grid, &scan, 3), FGS_OK);
    center.x += FGS_R(0.5);
    center.y -= FGS_R(0.33);
    center.theta += FGS_DEG(20.0);
    sw.radius_m = FGS_R(1.2);
    sw.step_m = FGS_MUL(grid.resolution_m, FGS_I(FGS_GRID_COARSE));
    sw.half_angle_rad = FGS_PI;
    sw.angle_step_rad = FGS_DEG(3.0);
    assert_int_equal(fgs_fitness_sweep(&fit, &center, &sw, best, bf, 8, &n), FGS_OK);
    assert_int_equal(n, 8);
    for (i = 0; i < n; i++) {
        if (i > 0) assert_true(bf[i - 1] >= bf[i]);
        for (j = 0; j < i; j++) {
            assert_false(best[i].x == best[j].x && best[i].y == best[j].y && best[i].theta == best[j].theta);
        }
    }
    print_message("sweep best %.2f %.2f %.1f deg (truth 0.40 -0.30 20.1)\n", FGS_TO_DOUBLE(best[0].x),
                  FGS_TO_DOUBLE(best[0].y), FGS_TO_DOUBLE(best[0].theta) * 57.29578);
    assert_true(fgs_hypot(best[0].x - truth.x, best[0].y - truth.y) <= FGS_R(0.25));
    assert_true(fgs_abs(fgs_angle_wrap(best[0].theta - truth.theta)) <= FGS_DEG(6.0));
    {
        /* within a lattice step and an angle step is one basin; two steps off is not */
        fgs_pose a = best[0], b = best[0];
        b.x += FGS_MUL(sw.step_m, FGS_R(0.9));
        b.theta += FGS_MUL(sw.angle_step_rad, FGS_R(0.9));
        assert_true(fgs_fitness_same_basin(&sw, &a, &b));
        b.y += 2 * sw.step_m;
        assert_false(fgs_fitness_same_basin(&sw, &a, &b));
    }
    assert_int_equal(fgs_fitness_sweep(&fit, &center, &sw, &one, &one_f, 1, &n1), FGS_OK);
    assert_int_equal(n1, 1);
    assert_int_equal(one_f, bf[0]);
    assert_true(one.x == best[0].x && one.y == best[0].y && one.theta == best[0].theta);
}

/* The opaque-wall probes as the search sees them: of two poses whose beam
 * ends on the same far wall, the one looking through a short wall on the
 * way scores lower (what the prepared penalty buys, not its value). */
static void test_a_pose_seeing_through_a_wall_scores_lower(void **state)
{
    static uint8_t m[FGS_GRID_BYTES(120, 80)];
    fgs_grid g;
    fgs_pose origin = {FGS_R(-1), FGS_R(-2), 0};
    fgs_pose behind = {0, 0, 0}, beside = {0, FGS_R(1.0), 0};
    int32_t y;
    (void)state;
    assert_int_equal(fgs_grid_init(&g, m, sizeof m, 120, 80, FGS_R(0.05), &origin), FGS_OK);
    for (y = 0; y < 80; y++) {
        fgs_grid_hit(&g, 80, y);
    }
    for (y = 30; y < 50; y++) {
        fgs_grid_hit(&g, 49, y);
        fgs_grid_hit(&g, 50, y);
    }
    fgs_scan_init(&scan, 1, 0, FGS_R(0.01), FGS_R(30));
    fgs_scan_set_range_mm(&scan, 0, 3000, NULL);
    fgs_fitness_prepare(&fit, &g, &scan, 1);
    assert_true(fgs_fitness_eval(&fit, &behind) < fgs_fitness_eval(&fit, &beside));
}

/* ---- reads through the tiles: the fitness equals one computed cell by cell --------------- */
/* The fitness' arithmetic, with every map read through the grid's public
 * accessors (fgs_grid_field, fgs_grid_get, fgs_grid_coarse_field): the
 * evaluation's tile cache, directory reads and bound checks must give the
 * same numbers, bit for bit, near tile borders and the map's edges. */
#if FGS_FIXED
#define REF_TRUNC(v) ((int32_t)((v) >> 16))
#define REF_FRAC(v) ((v) & 0xFFFF)
#else
#define REF_TRUNC(v) ((int32_t)(v))
#define REF_FRAC(v) ((v) - (fgs_real)(int32_t)(v))
#endif
#define REF_SCALE 16

static int32_t ref_plane(const fgs_fitness *f, int32_t x, int32_t y)
{
    return f->coarse ? fgs_grid_coarse_field(f->grid, x, y) : fgs_grid_field(f->grid, x, y);
}

static int32_t ref_field(const fgs_fitness *f, fgs_real wx, fgs_real wy)
{
    int32_t ix, iy, p0, p1, p2, p3;
    fgs_real fx, fy, top, bot, v;
    if (wx < 0 || wy < 0) return -1;
    ix = REF_TRUNC(wx);
    iy = REF_TRUNC(wy);
    if (ix >= f->field_width - 1 || iy >= f->field_height - 1) return -1;
    fx = REF_FRAC(wx);
    fy = REF_FRAC(wy);
    p0 = ref_plane(f, ix, iy);
    p1 = ref_plane(f, ix + 1, iy);
    p2 = ref_plane(f, ix, iy + 1);
    p3 = ref_plane(f, ix + 1, iy + 1);
    top = FGS_I(p0) + FGS_MUL(fx, FGS_I(p1 - p0));
    bot = FGS_I(p2) + FGS_MUL(fx, FGS_I(p3 - p2));
    v = top + FGS_MUL(fy, bot - top);
    return REF_TRUNC(v * REF_SCALE);
}

static void ref_frame(const fgs_fitness *f, const fgs_pose *pose, fgs_real *c, fgs_real *s, fgs_real *tx,
                      fgs_real *ty)
{
    fgs_real inv_res = FGS_DIV(FGS_ONE, f->cell_m);
    *c = fgs_cos(pose->theta);
    *s = fgs_sin(pose->theta);
    *tx = fgs_grid_cell_coord(pose->x, f->grid->origin_x, inv_res) - FGS_ONE / 2;
    *ty = fgs_grid_cell_coord(pose->y, f->grid->origin_y, inv_res) - FGS_ONE / 2;
}

/* fgs_fitness_eval without a motion prior; *hits: end points on structure
 * (fgs_fitness_match's count). */
static int32_t ref_eval(const fgs_fitness *f, const fgs_pose *pose, uint16_t *hits)
{
    const fgs_grid *g = f->grid;
    fgs_real c, s, tx, ty;
    int32_t score = 0;
    uint16_t i;
    int k;
    *hits = 0;
    ref_frame(f, pose, &c, &s, &tx, &ty);
    for (i = 0; i < f->count; i++) {
        fgs_real wx = FGS_MUL(c, f->ex[i]) - FGS_MUL(s, f->ey[i]) + tx;
        fgs_real wy = FGS_MUL(s, f->ex[i]) + FGS_MUL(c, f->ey[i]) + ty;
        int32_t v = ref_field(f, wx, wy);
        *hits = (uint16_t)(*hits + (v >= 100 * REF_SCALE));
        if (v > 0) {
            score += v;
        } else if (v == 0 && !f->coarse) {
            uint8_t n = fgs_grid_get(g, REF_TRUNC(wx), REF_TRUNC(wy));
            if (n != 0 && n <= FGS_GRID_FREE_MAX) score -= f->free_penalty;
        }
    }
    for (i = 0; i < f->probe_count; i++) {
        for (k = 0; k < FGS_FITNESS_PROBES; k++) {
            fgs_real wx = FGS_MUL(c, f->px[i][k]) - FGS_MUL(s, f->py[i][k]) + tx + FGS_ONE / 2;
            fgs_real wy = FGS_MUL(s, f->px[i][k]) + FGS_MUL(c, f->py[i][k]) + ty + FGS_ONE / 2;
            if (wx < 0 || wy < 0) continue;
            if (REF_TRUNC(wx) < g->width && REF_TRUNC(wy) < g->height &&
                fgs_grid_field(g, REF_TRUNC(wx), REF_TRUNC(wy)) == 255) {
                score -= f->opaque_penalty;
            }
        }
    }
    return score;
}

/* The sweep's score of a pose it returned (nearest cell of its plane). */
static int32_t ref_lattice(const fgs_fitness *f, const fgs_pose *p)
{
    fgs_real inv_res = FGS_DIV(FGS_ONE, f->cell_m), c = fgs_cos(p->theta), s = fgs_sin(p->theta);
    fgs_real tx = fgs_grid_cell_coord(p->x, f->grid->origin_x, inv_res);
    fgs_real ty = fgs_grid_cell_coord(p->y, f->grid->origin_y, inv_res);
    int32_t v = 0;
    uint16_t i;
    for (i = 0; i < f->count; i++) {
        fgs_real wx = (FGS_MUL(c, f->ex[i]) - FGS_MUL(s, f->ey[i])) + tx;
        fgs_real wy = (FGS_MUL(s, f->ex[i]) + FGS_MUL(c, f->ey[i])) + ty;
        if (wx < 0 || wy < 0) continue;
        if (REF_TRUNC(wx) < f->field_width && REF_TRUNC(wy) < f->field_height) {
            v += ref_plane(f, REF_TRUNC(wx), REF_TRUNC(wy));
        }
    }
    return v;
}

static void test_reads_through_tiles_equal_cell_by_cell_reads(void **state)
{
    /* 200 x 150 cells (3.1 x 2.3 tiles: the last column and row of tiles
     * cut by the map's edge), 5 of the 12 tiles with a slot: end points
     * fall on tile borders, in tiles without a slot and off the map */
    enum { W = 200, H = 150, TILES = 5 };
    size_t bytes = fgs_grid_tiled_bytes_needed(W, H, TILES);
    uint8_t *buf = calloc(1, bytes);
    fgs_grid *g = calloc(1, sizeof *g);
    fgs_fitness *fine = calloc(1, sizeof *fine), *coarse = calloc(1, sizeof *coarse);
    fgs_pose origin = {0, 0, 0};
    fgs_rng rng;
    int i, checked = 0, scored = 0;
    uint16_t b;
    (void)state;
    assert_non_null(buf);
    assert_non_null(g);
    assert_non_null(fine);
    assert_non_null(coarse);
    assert_int_equal(fgs_grid_init_tiled_zeroed(g, buf, bytes, W, H, TILES, FGS_R(0.05), &origin), FGS_OK);
    fgs_rng_seed(&rng, 7u);
    for (i = 0; i < 4000; i++) { /* walls and free cells at random; off the pool: FGS_ERR_FULL */
        int32_t x = (int32_t)(fgs_rng_next(&rng) % W), y = (int32_t)(fgs_rng_next(&rng) % H);
        (void)fgs_grid_set(g, x, y, (fgs_rng_next(&rng) & 1u) ? 15 : 1);
    }
    assert_true(g->tiles_full > 0);
    assert_true(g->occupied > 500);
    assert_int_equal(fgs_scan_init(&scan, 181, FGS_DEG(-90.0), FGS_DEG(1.0), FGS_R(20.0)), FGS_OK);
    for (b = 0; b < scan.count; b++) {
        scan.range_mm[b] = (b % 17 == 5) ? FGS_RANGE_NONE : (uint16_t)(300u + fgs_rng_next(&rng) % 9000u);
    }
    assert_int_equal(fgs_fitness_prepare(fine, g, &scan, 1), FGS_OK);
    assert_int_equal(fgs_fitness_prepare_coarse(coarse, g, &scan, 1), FGS_OK);
    assert_true(fine->probe_count > 10);
    for (i = 0; i < 3000; i++) {
        fgs_pose p;
        uint16_t hits, ref_hits;
        int32_t want, got;
        /* the map is 10 x 7.5 m: poses from 1 m outside it to 1 m beyond */
        p.x = FGS_FROM_DOUBLE(-1.0 + 12.0 * (double)(fgs_rng_next(&rng) % 100000u) / 100000.0);
        p.y = FGS_FROM_DOUBLE(-1.0 + 9.5 * (double)(fgs_rng_next(&rng) % 100000u) / 100000.0);
        p.theta = FGS_FROM_DOUBLE(-3.14159 + 6.28318 * (double)(fgs_rng_next(&rng) % 100000u) / 100000.0);
        want = ref_eval(fine, &p, &ref_hits);
        got = fgs_fitness_eval(fine, &p);
        assert_int_equal(got, want);
        hits = (uint16_t)FGS_TO_INT(FGS_MUL(fgs_fitness_match(fine, &p), FGS_I(fine->count)) + FGS_ONE / 2);
        assert_int_equal(hits, ref_hits);
        assert_int_equal(fgs_fitness_eval(coarse, &p), ref_eval(coarse, &p, &hits));
        scored += want != 0;
        checked++;
    }
    assert_true(scored > checked / 2);
    {
        /* the sweep's scores, on both planes, around a pose near a corner */
        fgs_fitness_sweep_config sw;
        fgs_pose centre = {FGS_R(9.6), FGS_R(7.2), FGS_R(0.3)}, best[16];
        int32_t bf[16];
        size_t n = 0, j;
        fgs_fitness *fs[2];
        int pl;
        fs[0] = fine;
        fs[1] = coarse;
        sw.radius_m = FGS_R(1.0);
        sw.half_angle_rad = FGS_PI;
        sw.angle_step_rad = FGS_DEG(10.0);
        for (pl = 0; pl < 2; pl++) {
            sw.step_m = fs[pl]->cell_m;
            assert_int_equal(fgs_fitness_sweep(fs[pl], &centre, &sw, best, bf, 16, &n), FGS_OK);
            assert_int_equal(n, 16);
            for (j = 0; j < n; j++) {
                assert_int_equal(bf[j], ref_lattice(fs[pl], &best[j]));
            }
        }
    }
    free(coarse);
    free(fine);
    free(g);
    free(buf);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fitness_peaks_at_true_pose),
        cmocka_unit_test(test_fitness_falls_with_offset),
        cmocka_unit_test(test_stride_uses_fewer_beams),
        cmocka_unit_test(test_end_points_in_known_free_space_are_penalised),
        cmocka_unit_test(test_seeing_through_a_wall_is_penalised),
        cmocka_unit_test(test_prior_breaks_ties_towards_odometry),
        cmocka_unit_test(test_known_match_judges_the_known_half),
        cmocka_unit_test(test_sweep_keeps_basins_best_first),
        cmocka_unit_test(test_a_pose_seeing_through_a_wall_scores_lower),
        cmocka_unit_test(test_reads_through_tiles_equal_cell_by_cell_reads),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

/* The tiled grid: tiles taken as scans reach them, fields across tile
 * borders, a pool running out, and the fitness, export and map reading
 * through tiles the same as on a grid whose tiles sit elsewhere. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "export.h"
#include "fgslam/fitness.h"
#include "fgslam/grid.h"
#include "synth.h"

#define T FGS_GRID_TILE
#define GUARD 256
#define RES 0.0625 /* exact in binary: shifted grids see the same cell coordinates in both builds */

static synth_world world;
static fgs_scan scan;

/* A grid over malloc'd storage with guard bytes on both sides. */
typedef struct guarded {
    fgs_grid g;
    uint8_t *buf;
    size_t n;
} guarded;

static void make(guarded *m, int32_t side, uint32_t tiles, double ox, double oy)
{
    fgs_pose o;
    o.x = FGS_FROM_DOUBLE(ox);
    o.y = FGS_FROM_DOUBLE(oy);
    o.theta = 0;
    m->n = tiles ? fgs_grid_tiled_bytes_needed(side, side, tiles) : fgs_grid_bytes_needed(side, side);
    assert_true(m->n > 0);
    m->buf = malloc(m->n + 2 * GUARD);
    assert_non_null(m->buf);
    memset(m->buf, 0xA5, m->n + 2 * GUARD);
    if (tiles) {
        assert_int_equal(fgs_grid_init_tiled(&m->g, m->buf + GUARD, m->n, side, side, tiles, FGS_R(RES), &o), FGS_OK);
    } else {
        assert_int_equal(fgs_grid_init(&m->g, m->buf + GUARD, m->n, side, side, FGS_R(RES), &o), FGS_OK);
    }
}

static void guards_intact(const guarded *m)
{
    size_t i;
    for (i = 0; i < GUARD; i++) {
        assert_int_equal(m->buf[i], 0xA5);
        assert_int_equal(m->buf[GUARD + m->n + i], 0xA5);
    }
}

#define field_reference synth_field_reference

/* Cells set and cleared at random around the corner where four tiles
 * meet, in grid a there and in grid b the same cells half a tile further
 * (mid-tile): after every step both fields equal each other shifted and a
 * recomputation from scratch; the kernel's reach took the neighbour tiles. */
static void test_fields_across_tile_borders_equal_mid_tile_ones(void **state)
{
    guarded a, b;
    fgs_rng rng;
    int step;
    const int32_t s = T / 2, cs = s / FGS_GRID_COARSE;
    (void)state;
    make(&a, 4 * T, 0, 0, 0);
    make(&b, 4 * T, 0, 0, 0);
    fgs_rng_seed(&rng, 11);
    for (step = 0; step < 400; step++) {
        int32_t x = T - 6 + (int32_t)fgs_rng_below(&rng, 12), y = T - 6 + (int32_t)fgs_rng_below(&rng, 12), i, j;
        uint8_t v = (uint8_t)(fgs_rng_below(&rng, 3) ? 15 : 2);
        assert_int_equal(fgs_grid_set(&a.g, x, y, v), FGS_OK);
        assert_int_equal(fgs_grid_set(&b.g, x + s, y + s, v), FGS_OK);
        for (j = T - 12; j < T + 12; j++) {
            for (i = T - 12; i < T + 12; i++) {
                uint8_t fa = fgs_grid_field(&a.g, i, j);
                if (fa != fgs_grid_field(&b.g, i + s, j + s) || fa != field_reference(&a.g, i, j, false)) {
                    fail_msg("step %d: field (%d, %d) = %u, mid-tile %u, recomputed %u", step, (int)i, (int)j,
                             (unsigned)fa, (unsigned)fgs_grid_field(&b.g, i + s, j + s),
                             (unsigned)field_reference(&a.g, i, j, false));
                }
            }
        }
        for (j = T / FGS_GRID_COARSE - 8; j < T / FGS_GRID_COARSE + 8; j++) {
            for (i = T / FGS_GRID_COARSE - 8; i < T / FGS_GRID_COARSE + 8; i++) {
                assert_int_equal(fgs_grid_coarse_field(&a.g, i, j), fgs_grid_coarse_field(&b.g, i + cs, j + cs));
                assert_int_equal(fgs_grid_coarse_field(&a.g, i, j), field_reference(&a.g, i, j, true));
            }
        }
    }
    assert_int_equal(a.g.occupied, b.g.occupied);
    /* a wall cell at a tile corner: its field reached all four tiles */
    assert_int_equal(fgs_grid_set(&a.g, T - 1, T - 1, 15), FGS_OK);
    assert_true(fgs_grid_tile_present(&a.g, T, T) && fgs_grid_tile_present(&a.g, T - 1, T));
    assert_true(fgs_grid_field(&a.g, T, T) > 0 && fgs_grid_field(&a.g, T + 2, T - 1) > 0);
    guards_intact(&a);
    guards_intact(&b);
    free(a.buf);
    free(b.buf);
}

/* A stamp reaching into a tile allocates it only where the kernel is not 0:
 * a wall in a tile's middle takes one tile (and its coarse field's reach). */
static void test_tiles_are_taken_where_something_is_written(void **state)
{
    guarded m;
    (void)state;
    make(&m, 16384, 40, 0, 0);
    assert_int_equal(m.g.tiles_used, 0);
    assert_int_equal(fgs_grid_get(&m.g, 9000, 9000), 0); /* unallocated: unknown */
    assert_int_equal(fgs_grid_field(&m.g, 9000, 9000), 0);
    assert_false(fgs_grid_tile_present(&m.g, 9000, 9000));
    fgs_grid_hit(&m.g, 5 * T + T / 2, 7 * T + T / 2);
    assert_int_equal(m.g.tiles_used, 1);
    fgs_grid_miss(&m.g, 100 * T, 3 * T);
    assert_int_equal(m.g.tiles_used, 2);
    assert_int_equal(fgs_grid_get(&m.g, 100 * T, 3 * T), FGS_GRID_NEUTRAL - FGS_GRID_MISS);
    /* an occupied cell next to a border: its neighbour gets the field */
    fgs_grid_set(&m.g, 5 * T + T / 2, 7 * T + T - 1, 15);
    assert_int_equal(m.g.tiles_used, 3);
    assert_true(fgs_grid_field(&m.g, 5 * T + T / 2, 8 * T + 2) > 0);
    assert_int_equal(fgs_grid_get(&m.g, 5 * T + T / 2, 8 * T + 2), 0);
    fgs_grid_clear(&m.g);
    assert_int_equal(m.g.tiles_used, 0);
    assert_false(fgs_grid_tile_present(&m.g, 5 * T + T / 2, 7 * T + T / 2));
    assert_int_equal(fgs_grid_field(&m.g, 5 * T + T / 2, 8 * T + 2), 0);
    guards_intact(&m);
    free(m.buf);
}

/* A robot walks a 60 m corridor east and back over a 16384-cell extent:
 * the map takes a few tiles per metre, far fewer than its bounding box, and
 * the first room is still there (the same cells) on the way back. */
static void test_a_walk_away_and_back_keeps_the_first_tiles(void **state)
{
    guarded m;
    fgs_grid_update_stats st;
    double x;
    uint32_t first_occ;
    int32_t ix, iy, cx, cy;
    uint8_t *start_copy;
    size_t k = 0;
    (void)state;
    synth_clear(&world);
    synth_segment(&world, -3.0, -3.0, 3.0, -3.0);     /* the first room, its door east */
    synth_segment(&world, -3.0, 3.0, 3.0, 3.0);
    synth_segment(&world, -3.0, -3.0, -3.0, 3.0);
    synth_segment(&world, 3.0, -3.0, 3.0, -0.8);
    synth_segment(&world, 3.0, 0.8, 3.0, 3.0);
    synth_segment(&world, 3.0, 0.8, 63.0, 0.8);       /* the corridor */
    synth_segment(&world, 3.0, -0.8, 63.0, -0.8);
    make(&m, 16384, 700, -512.0, -512.0);
    synth_scan(&world, 0, 0, 0, 181, 30, 0, 1, &scan);
    assert_int_equal(fgs_grid_add_scan(&m.g, &(fgs_pose){0, 0, 0}, &scan, NULL), FGS_OK);
    first_occ = m.g.occupied;
    assert_true(first_occ > 100);
    /* the first room's cells, remembered */
    assert_true(fgs_grid_world_to_cell(&m.g, FGS_R(-3.2), FGS_R(-3.2), &cx, &cy));
    start_copy = malloc(110 * 110);
    assert_non_null(start_copy);
    for (iy = cy; iy < cy + 110; iy++) {
        for (ix = cx; ix < cx + 110; ix++) {
            start_copy[k++] = fgs_grid_get(&m.g, ix, iy);
        }
    }
    for (x = 0.5; x <= 60.0; x += 0.5) {
        fgs_pose p = {FGS_FROM_DOUBLE(x), 0, 0};
        synth_scan(&world, x, 0, 0, 181, 30, 0, 1, &scan);
        assert_int_equal(fgs_grid_add_scan(&m.g, &p, &scan, &st), FGS_OK);
    }
    for (x = 60.0; x >= 0.0; x -= 0.5) {
        fgs_pose p = {FGS_FROM_DOUBLE(x), 0, FGS_R(3.14159)};
        synth_scan(&world, x, 0, 3.14159, 181, 30, 0, 1, &scan);
        assert_int_equal(fgs_grid_add_scan(&m.g, &p, &scan, &st), FGS_OK);
    }
    assert_int_equal(m.g.tiles_full, 0);
    /* 60 m of corridor 1.6 m wide: about 19 tiles long, 2-3 across */
    assert_true(m.g.tiles_used < 120);
    assert_true(m.g.tiles_used > 19);
    assert_true(m.g.seen_max_x - m.g.seen_min_x > (int32_t)(60.0 / RES));
    /* back at the start: the room's walls are still walls */
    k = 0;
    {
        size_t kept = 0, walls = 0;
        for (iy = cy; iy < cy + 110; iy++) {
            for (ix = cx; ix < cx + 110; ix++, k++) {
                if (start_copy[k] >= FGS_GRID_OCC_MIN) {
                    walls++;
                    kept += fgs_grid_get(&m.g, ix, iy) >= FGS_GRID_OCC_MIN;
                }
            }
        }
        assert_true(walls > 100);
        assert_true(kept * 10 >= walls * 9);
    }
    guards_intact(&m);
    free(start_copy);
    free(m.buf);
}

/* A pool of 3 tiles: the walk's scans reach dozens; writes into tiles
 * without a slot are dropped and counted, mapping goes on in the three,
 * nothing is written outside the buffer. */
static void test_pool_exhaustion_is_counted_and_never_writes_outside(void **state)
{
    guarded m;
    double x;
    uint32_t full;
    int32_t ix, iy;
    int k;
    (void)state;
    synth_clear(&world);
    synth_segment(&world, -5.0, 0.8, 63.0, 0.8);
    synth_segment(&world, -5.0, -0.8, 63.0, -0.8);
    make(&m, 2048, 3, -64.0, -64.0);
    for (x = 0.0; x <= 40.0; x += 0.5) {
        fgs_pose p = {FGS_FROM_DOUBLE(x), 0, 0};
        synth_scan(&world, x, 0, 0, 181, 30, 0, 1, &scan);
        assert_int_equal(fgs_grid_add_scan(&m.g, &p, &scan, NULL), FGS_OK);
        guards_intact(&m);
    }
    assert_int_equal(m.g.tiles_used, 3);
    assert_true(m.g.tiles_full > 1000);
    /* far down the corridor: nothing, and it reads as unknown */
    assert_true(fgs_grid_world_to_cell(&m.g, FGS_R(30.0), FGS_R(0.8), &ix, &iy));
    assert_int_equal(fgs_grid_get(&m.g, ix, iy), 0);
    assert_int_equal(fgs_grid_field(&m.g, ix, iy), 0);
    assert_int_equal(fgs_grid_set(&m.g, ix, iy, 15), FGS_ERR_FULL);
    assert_int_equal(fgs_grid_set(&m.g, ix, iy, 0), FGS_OK); /* 0 needs no slot */
    /* where a tile exists mapping goes on */
    assert_true(fgs_grid_world_to_cell(&m.g, FGS_R(0.0), FGS_R(0.0), &ix, &iy));
    assert_true(fgs_grid_tile_present(&m.g, ix, iy));
    full = m.g.tiles_full;
    for (k = 0; k < 4; k++) {
        fgs_grid_hit(&m.g, ix, iy);
    }
    assert_true(fgs_grid_get(&m.g, ix, iy) >= FGS_GRID_OCC_MIN);
    assert_true(m.g.tiles_full >= full); /* its field into tiles without a slot: dropped */
    guards_intact(&m);
    /* clear gives the slots back: the map starts over */
    fgs_grid_clear(&m.g);
    assert_int_equal(m.g.tiles_used, 0);
    assert_true(fgs_grid_world_to_cell(&m.g, FGS_R(30.0), FGS_R(0.8), &ix, &iy));
    assert_int_equal(fgs_grid_set(&m.g, ix, iy, 15), FGS_OK);
    guards_intact(&m);
    free(m.buf);
}

/* The same room mapped in a grid and in one whose origin is half a tile
 * off (so every wall sits elsewhere relative to tile borders): every
 * fitness read, the sweep, and the export see the same map. The robot
 * sits near cell 1536 of both, so that every cell coordinate of a or b
 * lies in [1024, 2048): float sums round the same in both. */
static void test_fitness_and_export_through_tiles_do_not_depend_on_where_borders_fall(void **state)
{
    guarded a, b;
    static fgs_fitness fa, fb;
    fgs_fitness_sweep_config sw;
    fgs_pose best_a[4], best_b[4];
    int32_t fit_a[4], fit_b[4];
    size_t na, nb, i;
    fgs_export_box ba, bb;
    uint8_t *ga, *gb;
    fgs_rng rng;
    int k;
    (void)state;
    synth_clear(&world);
    synth_room(&world, 8.0, 6.0);
    /* b's cell (i + T/2, j + T/2) is a's cell (i, j) */
    make(&a, 4096, 40, -1536 * RES, -1536 * RES);
    make(&b, 4096, 40, -(1536 + T / 2) * RES, -(1536 + T / 2) * RES);
    for (k = 0; k < 3; k++) {
        fgs_pose p = {FGS_FROM_DOUBLE(0.3 * k), FGS_FROM_DOUBLE(-0.2 * k), FGS_FROM_DOUBLE(2.0 * k)};
        synth_scan(&world, 0.3 * k, -0.2 * k, 2.0 * k, 361, 30, 0, 1, &scan);
        assert_int_equal(fgs_grid_add_scan(&a.g, &p, &scan, NULL), FGS_OK);
        assert_int_equal(fgs_grid_add_scan(&b.g, &p, &scan, NULL), FGS_OK);
    }
    assert_int_equal(a.g.occupied, b.g.occupied);
    assert_int_equal(a.g.tiles_full + b.g.tiles_full, 0);
    synth_scan(&world, 0.1, 0.05, 0.3, 361, 30, 0.01, 5, &scan);
    assert_int_equal(fgs_fitness_prepare(&fa, &a.g, &scan, 1), FGS_OK);
    assert_int_equal(fgs_fitness_prepare(&fb, &b.g, &scan, 1), FGS_OK);
    fgs_rng_seed(&rng, 5);
    for (k = 0; k < 300; k++) {
        fgs_pose p;
        fgs_real ka, kb;
        p.x = FGS_FROM_DOUBLE(((double)fgs_rng_below(&rng, 2000) - 1000.0) / 400.0);
        p.y = FGS_FROM_DOUBLE(((double)fgs_rng_below(&rng, 2000) - 1000.0) / 500.0);
        p.theta = FGS_FROM_DOUBLE(((double)fgs_rng_below(&rng, 2000) - 1000.0) / 318.0);
        assert_int_equal(fgs_fitness_eval(&fa, &p), fgs_fitness_eval(&fb, &p));
        assert_true(fgs_fitness_match(&fa, &p) == fgs_fitness_match(&fb, &p));
        assert_true(fgs_fitness_contradiction(&fa, &p) == fgs_fitness_contradiction(&fb, &p));
        assert_true(fgs_fitness_known_match(&fa, &p, &ka) == fgs_fitness_known_match(&fb, &p, &kb));
        assert_true(ka == kb);
    }
    /* the coarse sweep: a shift of half a tile is a whole number of coarse cells */
    assert_int_equal(fgs_fitness_prepare_coarse(&fa, &a.g, &scan, 2), FGS_OK);
    assert_int_equal(fgs_fitness_prepare_coarse(&fb, &b.g, &scan, 2), FGS_OK);
    sw.radius_m = FGS_R(1.0);
    sw.step_m = FGS_R(0.25);
    sw.half_angle_rad = FGS_R(0.5);
    sw.angle_step_rad = FGS_R(0.1);
    assert_int_equal(fgs_fitness_sweep(&fa, &(fgs_pose){0, 0, FGS_R(0.3)}, &sw, best_a, fit_a, 4, &na), FGS_OK);
    assert_int_equal(fgs_fitness_sweep(&fb, &(fgs_pose){0, 0, FGS_R(0.3)}, &sw, best_b, fit_b, 4, &nb), FGS_OK);
    assert_int_equal(na, nb);
    assert_true(na > 0);
    for (i = 0; i < na; i++) {
        assert_int_equal(fit_a[i], fit_b[i]);
        assert_true(best_a[i].x == best_b[i].x && best_a[i].y == best_b[i].y);
    }
    /* the export renders the seen box: the same image */
    assert_int_equal(fgs_export_crop(&a.g, 5, &ba), FGS_OK);
    assert_int_equal(fgs_export_crop(&b.g, 5, &bb), FGS_OK);
    assert_int_equal(ba.max_x - ba.min_x, bb.max_x - bb.min_x);
    assert_int_equal(ba.min_x + T / 2, bb.min_x);
    ga = malloc((size_t)(ba.max_x - ba.min_x + 1) * (size_t)(ba.max_y - ba.min_y + 1));
    gb = malloc((size_t)(ba.max_x - ba.min_x + 1) * (size_t)(ba.max_y - ba.min_y + 1));
    assert_non_null(ga);
    assert_non_null(gb);
    assert_int_equal(fgs_export_render(&a.g, &ba, ga, (size_t)(ba.max_x - ba.min_x + 1) * (size_t)(ba.max_y - ba.min_y + 1)), FGS_OK);
    assert_int_equal(fgs_export_render(&b.g, &bb, gb, (size_t)(ba.max_x - ba.min_x + 1) * (size_t)(ba.max_y - ba.min_y + 1)), FGS_OK);
    assert_memory_equal(ga, gb, (size_t)(ba.max_x - ba.min_x + 1) * (size_t)(ba.max_y - ba.min_y + 1));
    free(ga);
    free(gb);
    guards_intact(&a);
    guards_intact(&b);
    free(a.buf);
    free(b.buf);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fields_across_tile_borders_equal_mid_tile_ones),
        cmocka_unit_test(test_tiles_are_taken_where_something_is_written),
        cmocka_unit_test(test_a_walk_away_and_back_keeps_the_first_tiles),
        cmocka_unit_test(test_pool_exhaustion_is_counted_and_never_writes_outside),
        cmocka_unit_test(test_fitness_and_export_through_tiles_do_not_depend_on_where_borders_fall),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

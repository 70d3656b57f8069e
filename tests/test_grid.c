/* Occupancy grid: packing, bounds, conversions, ray updates, likelihood field. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "fgslam/grid.h"
#include "synth.h"

#define W 64
#define H 48
#define GUARD 64
static uint8_t mem[GUARD + FGS_GRID_BYTES(W, H) + GUARD];

static void make(fgs_grid *g)
{
    fgs_pose origin = {FGS_R(-1.6), FGS_R(-1.2), 0}; /* 64 x 48 cells at 5 cm: 3.2 x 2.4 m */
    memset(mem, 0xA5, sizeof mem);
    assert_int_equal(fgs_grid_init(g, mem + GUARD, sizeof mem - 2 * GUARD, W, H, FGS_R(0.05), &origin), FGS_OK);
}

static void guards_intact(void)
{
    size_t i;
    for (i = 0; i < GUARD; i++) {
        assert_int_equal(mem[i], 0xA5);
        assert_int_equal(mem[sizeof mem - 1 - i], 0xA5);
    }
}

static void test_bytes_needed_is_one_and_a_half_per_cell_plus_coarse(void **state)
{
    const size_t tile = (size_t)FGS_GRID_TILE * FGS_GRID_TILE;
    (void)state;
    /* a tile: 1.5 bytes a cell and 2 per coarse cell; the grid: slack, directory, zero tile and its tiles */
    assert_int_equal(FGS_GRID_TILE_BYTES, tile / 2 + tile + 2 * tile / (FGS_GRID_COARSE * FGS_GRID_COARSE));
    assert_int_equal(fgs_grid_bytes_needed(W, H), 1 + 2 * 1 + 2 * FGS_GRID_TILE_BYTES);
    assert_int_equal(fgs_grid_bytes_needed(3, 3), 1 + 2 + 2 * FGS_GRID_TILE_BYTES); /* one tile */
    assert_int_equal(fgs_grid_bytes_needed(FGS_GRID_TILE + 1, 2 * FGS_GRID_TILE), 1 + 2 * 4 + 5 * FGS_GRID_TILE_BYTES);
    assert_int_equal(fgs_grid_tiled_bytes_needed(16384, 16384, 100),
                     1 + 2 * (16384 / FGS_GRID_TILE) * (16384 / FGS_GRID_TILE) + 101 * FGS_GRID_TILE_BYTES);
    assert_int_equal(fgs_grid_tiled_bytes_needed(W, H, 100), fgs_grid_bytes_needed(W, H)); /* cut to the extent */
    assert_int_equal(fgs_grid_tiled_bytes_needed(W, H, 0), 0);
    assert_int_equal(fgs_grid_tiled_bytes_needed(W, H, FGS_GRID_MAX_TILES + 1), 0);
    assert_int_equal(fgs_grid_bytes_needed(16384, 16384), 0); /* more tiles than a directory numbers */
    assert_int_equal(fgs_grid_bytes_needed(0, 10), 0);
    assert_int_equal(fgs_grid_bytes_needed(40000, 10), 0);
}

static void test_init_rejects_short_buffer_and_bad_args(void **state)
{
    fgs_grid g;
    fgs_pose o = {0, 0, 0};
    (void)state;
    assert_int_equal(fgs_grid_init(&g, mem, 10, W, H, FGS_R(0.05), &o), FGS_ERR_SIZE);
    assert_int_equal(fgs_grid_init(&g, mem, sizeof mem, W, H, 0, &o), FGS_ERR_ARG);
    assert_int_equal(fgs_grid_init(&g, NULL, sizeof mem, W, H, FGS_R(0.05), &o), FGS_ERR_ARG);
}

static void test_nibbles_round_trip_without_crosstalk(void **state)
{
    fgs_grid g;
    int32_t x, y;
    (void)state;
    make(&g);
    for (y = 0; y < H; y++) {
        for (x = 0; x < W; x++) {
            assert_int_equal(fgs_grid_set(&g, x, y, (uint8_t)((x * 7 + y * 3) & 15)), FGS_OK);
        }
    }
    for (y = 0; y < H; y++) {
        for (x = 0; x < W; x++) {
            assert_int_equal(fgs_grid_get(&g, x, y), (x * 7 + y * 3) & 15);
        }
    }
    guards_intact();
}

static void test_outside_reads_zero_and_writes_are_refused(void **state)
{
    fgs_grid g;
    (void)state;
    make(&g);
    assert_int_equal(fgs_grid_set(&g, -1, 0, 5), FGS_ERR_ARG);
    assert_int_equal(fgs_grid_set(&g, W, 0, 5), FGS_ERR_ARG);
    assert_int_equal(fgs_grid_set(&g, 0, H, 5), FGS_ERR_ARG);
    assert_int_equal(fgs_grid_set(&g, 0, 0, 16), FGS_ERR_ARG);
    assert_int_equal(fgs_grid_get(&g, -5, -5), 0);
    assert_int_equal(fgs_grid_field(&g, W + 3, 2), 0);
    fgs_grid_hit(&g, -1, -1); /* silently ignored */
    fgs_grid_miss(&g, W, H);
    guards_intact();
}

static void test_world_cell_conversion(void **state)
{
    fgs_grid g;
    int32_t ix, iy;
    fgs_real x, y;
    (void)state;
    make(&g);
    /* a cell's centre, not its edge: in Q16.16 0.05 m is 0.0500031 m, so a
     * point exactly on an edge 32 cells out may fall either side */
    assert_true(fgs_grid_world_to_cell(&g, FGS_R(0.025), FGS_R(0.025), &ix, &iy));
    assert_int_equal(ix, 32);
    assert_int_equal(iy, 24);
    assert_true(fgs_grid_world_to_cell(&g, FGS_R(-1.6), FGS_R(-1.2), &ix, &iy));
    assert_int_equal(ix, 0);
    assert_int_equal(iy, 0);
    assert_false(fgs_grid_world_to_cell(&g, FGS_R(-1.61), 0, &ix, &iy));
    /* right edge is outside; in Q16.16 it lies 64 x 0.0500031 m out, at 1.6002 m */
    assert_false(fgs_grid_world_to_cell(&g, FGS_FIXED ? FGS_R(1.6003) : FGS_R(1.6), 0, &ix, &iy));
    fgs_grid_cell_to_world(&g, 32, 24, &x, &y);
    assert_float_equal(FGS_TO_DOUBLE(x), 0.025, 1e-4);
    assert_float_equal(FGS_TO_DOUBLE(y), 0.025, 1e-4);
}

static void test_hits_and_misses_move_state_with_saturation(void **state)
{
    fgs_grid g;
    int i;
    (void)state;
    make(&g);
    assert_int_equal(fgs_grid_state(&g, 5, 5), FGS_CELL_UNKNOWN);
    fgs_grid_hit(&g, 5, 5);
    assert_int_equal(fgs_grid_get(&g, 5, 5), FGS_GRID_NEUTRAL + FGS_GRID_HIT);
    assert_int_equal(fgs_grid_state(&g, 5, 5), FGS_CELL_OCCUPIED);
    for (i = 0; i < 10; i++) fgs_grid_hit(&g, 5, 5);
    assert_int_equal(fgs_grid_get(&g, 5, 5), 15);
    for (i = 0; i < 30; i++) fgs_grid_miss(&g, 5, 5);
    assert_int_equal(fgs_grid_get(&g, 5, 5), 1); /* never back to "unseen" */
    assert_int_equal(fgs_grid_state(&g, 5, 5), FGS_CELL_FREE);
    assert_int_equal(g.occupied, 0);
}

static void test_field_peaks_on_occupied_and_falls_off(void **state)
{
    fgs_grid g;
    (void)state;
    make(&g);
    fgs_grid_hit(&g, 20, 20);
    assert_int_equal(fgs_grid_field(&g, 20, 20), 255);
    assert_true(fgs_grid_field(&g, 21, 20) < 255);
    assert_true(fgs_grid_field(&g, 22, 20) < fgs_grid_field(&g, 21, 20));
    assert_int_equal(fgs_grid_field(&g, 20 + FGS_GRID_FIELD_RADIUS + 1, 20), 0);
    assert_int_equal(fgs_grid_field(&g, 21, 21), fgs_grid_field(&g, 19, 19)); /* symmetric */
    /* clearing the cell clears its field; a neighbour keeps its own */
    fgs_grid_hit(&g, 23, 20);
    fgs_grid_set(&g, 20, 20, 2);
    assert_int_equal(fgs_grid_field(&g, 23, 20), 255);
    assert_int_equal(fgs_grid_field(&g, 20, 20), fgs_grid_field(&g, 26, 20));
    assert_int_equal(fgs_grid_field(&g, 17, 20), 0);
}

static void test_coarse_field_follows_occupied_blocks(void **state)
{
    fgs_grid g;
    (void)state;
    make(&g);
    fgs_grid_hit(&g, 21, 13); /* coarse cell (5, 3) */
    fgs_grid_hit(&g, 22, 14); /* same coarse cell */
    assert_int_equal(fgs_grid_coarse_count(&g, 5, 3), 2);
    assert_int_equal(fgs_grid_coarse_field(&g, 5, 3), 255);
    assert_true(fgs_grid_coarse_field(&g, 6, 3) < 255);
    assert_true(fgs_grid_coarse_field(&g, 6, 3) > 0);
    assert_int_equal(fgs_grid_coarse_field(&g, 5 + FGS_GRID_FIELD_RADIUS + 1, 3), 0);
    fgs_grid_set(&g, 21, 13, 2);
    assert_int_equal(fgs_grid_coarse_field(&g, 5, 3), 255); /* one left */
    fgs_grid_set(&g, 22, 14, 2);
    assert_int_equal(fgs_grid_coarse_count(&g, 5, 3), 0);
    assert_int_equal(fgs_grid_coarse_field(&g, 5, 3), 0);
    guards_intact();
}

#define field_reference synth_field_reference

/* Cells set and cleared at random, edges included: the incrementally kept
 * fields equal a recomputation from scratch after every step. */
static void test_fields_match_a_recomputation_after_clears(void **state)
{
    fgs_grid g;
    fgs_rng rng;
    int step;
    (void)state;
    make(&g);
    fgs_rng_seed(&rng, 3);
    for (step = 0; step < 600; step++) {
        int32_t x = (int32_t)fgs_rng_below(&rng, W), y = (int32_t)fgs_rng_below(&rng, H), i, j;
        if (step % 3 == 0 && step > 0) {
            /* clear a cell near an occupied one: the recompute path */
            x = x % 12 + 8 * (int32_t)(step % 7);
            y = y % 12 + 6 * (int32_t)(step % 5);
        }
        fgs_grid_set(&g, x, y, (uint8_t)(fgs_rng_below(&rng, 2) ? 15 : 2));
        for (j = 0; j < H; j++) {
            for (i = 0; i < W; i++) {
                if (fgs_grid_field(&g, i, j) != field_reference(&g, i, j, false)) {
                    fail_msg("step %d: field (%d, %d) = %u, recomputed %u", step, (int)i, (int)j,
                             (unsigned)fgs_grid_field(&g, i, j), (unsigned)field_reference(&g, i, j, false));
                }
            }
        }
        for (j = 0; j < g.coarse_height; j++) {
            for (i = 0; i < g.coarse_width; i++) {
                assert_int_equal(fgs_grid_coarse_field(&g, i, j), field_reference(&g, i, j, true));
            }
        }
    }
    /* then every cell cleared, column by column: blocks empty one by one */
    for (step = 0; step < W * H; step++) {
        int32_t x = step / H, y = step % H, i, j;
        fgs_grid_set(&g, x, y, 2);
        for (j = 0; j < g.coarse_height; j++) {
            for (i = 0; i < g.coarse_width; i++) {
                assert_int_equal(fgs_grid_coarse_field(&g, i, j), field_reference(&g, i, j, true));
            }
        }
        for (j = 0; j < H && step % 16 == 0; j++) {
            for (i = 0; i < W; i++) {
                assert_int_equal(fgs_grid_field(&g, i, j), field_reference(&g, i, j, false));
            }
        }
    }
    assert_int_equal(g.occupied, 0);
    guards_intact();
}

static fgs_scan scan;

static void test_init_zeroed_equals_init_on_a_zero_buffer(void **state)
{
    static uint8_t a[sizeof mem], b[sizeof mem];
    fgs_grid ga, gb;
    fgs_pose origin = {FGS_R(-1.6), FGS_R(-1.2), 0};
    (void)state;
    memset(a, 0x5A, sizeof a); /* init must clear it */
    assert_int_equal(fgs_grid_init(&ga, a, sizeof a, W, H, FGS_R(0.05), &origin), FGS_OK);
    assert_int_equal(fgs_grid_init_zeroed(&gb, b, sizeof b, W, H, FGS_R(0.05), &origin), FGS_OK);
    fgs_grid_hit(&ga, 10, 10);
    fgs_grid_hit(&gb, 10, 10);
    fgs_grid_miss(&ga, 30, 20);
    fgs_grid_miss(&gb, 30, 20);
    /* what either wrote: directory, zero tile and the slots taken */
    assert_int_equal(ga.tiles_used, gb.tiles_used);
    assert_memory_equal(a, b, (size_t)(ga.pool - a) + (ga.tiles_used + 1u) * FGS_GRID_TILE_BYTES);
    assert_int_equal(ga.seen_min_x, gb.seen_min_x);
    assert_int_equal(ga.occupied, gb.occupied);
}

static void test_ray_update_marks_free_path_and_hit_end(void **state)
{
    fgs_grid g;
    fgs_pose p = {FGS_R(0.025), FGS_R(0.025), 0}; /* a cell centre, see test_world_cell_conversion */
    fgs_grid_update_stats st;
    int32_t x;
    (void)state;
    make(&g);
    /* one beam straight ahead, 1.0 m */
    assert_int_equal(fgs_scan_init(&scan, 1, 0, FGS_R(0.01), FGS_R(30)), FGS_OK);
    assert_int_equal(fgs_scan_set_range_mm(&scan, 0, 1000, NULL), FGS_OK);
    assert_int_equal(fgs_grid_add_scan(&g, &p, &scan, &st), FGS_OK);
    assert_int_equal(st.beams_used, 1);
    assert_int_equal(st.beams_clipped, 0);
    assert_int_equal(fgs_grid_state(&g, 52, 24), FGS_CELL_OCCUPIED); /* 32 + 20 cells */
    for (x = 32; x < 51; x++) {
        assert_int_equal(fgs_grid_state(&g, x, 24), FGS_CELL_FREE);
    }
    assert_int_equal(fgs_grid_state(&g, 51, 24), FGS_CELL_UNKNOWN); /* left alone next to the hit */
    assert_int_equal(fgs_grid_state(&g, 53, 24), FGS_CELL_UNKNOWN); /* opaque: nothing behind */
    assert_int_equal(g.seen_min_x, 32);
    assert_int_equal(g.seen_max_x, 52);
}

/* An end point off its cell's centre, two cells from the map's edge: the
 * field is the larger of the centred stamp (the cell became occupied) and
 * the one at the end point's eighth, clipped at the edge, zero elsewhere. */
static void test_end_point_stamp_is_sub_cell_and_clipped(void **state)
{
    fgs_grid g;
    fgs_pose p = {FGS_R(0.025), FGS_R(0.040625), 0}; /* laser at cell (32.5, 24.8125): eighth 6.5 */
    int32_t x, y;
    (void)state;
    make(&g);
    assert_int_equal(fgs_scan_init(&scan, 1, 0, FGS_R(0.01), FGS_R(30)), FGS_OK);
    assert_int_equal(fgs_scan_set_range_mm(&scan, 0, 1491, NULL), FGS_OK); /* end at (62.32, 24.81) */
    assert_int_equal(fgs_grid_add_scan(&g, &p, &scan, NULL), FGS_OK);
    assert_int_equal(fgs_grid_state(&g, 62, 24), FGS_CELL_OCCUPIED);
    for (y = 0; y < H; y++) {
        for (x = 0; x < W; x++) {
            int32_t dx = x - 62, dy = y - 24, c2 = 64 * (dx * dx + dy * dy);
            int32_t ex = 8 * dx + 4 - 2, ey = 8 * dy + 4 - 6, q2 = ex * ex + ey * ey; /* eighth (2, 6) */
            uint8_t want = 0;
            if (dx >= -FGS_GRID_FIELD_RADIUS && dx <= FGS_GRID_FIELD_RADIUS && dy >= -FGS_GRID_FIELD_RADIUS &&
                dy <= FGS_GRID_FIELD_RADIUS) {
                uint8_t kc = c2 < FGS_GRID_KERNEL_TABLE ? g.kernel[c2] : 0;
                uint8_t kq = q2 < FGS_GRID_KERNEL_TABLE ? g.kernel[q2] : 0;
                want = kc > kq ? kc : kq;
            }
            if (fgs_grid_field(&g, x, y) != want) {
                fail_msg("field (%d, %d) = %u, expected %u", (int)x, (int)y, (unsigned)fgs_grid_field(&g, x, y),
                         (unsigned)want);
            }
        }
    }
    assert_true(fgs_grid_field(&g, 61, 25) > fgs_grid_field(&g, 63, 23)); /* nearer the eighth (2, 6) */
    guards_intact();
}

static void test_beams_leaving_the_map_are_clipped_and_counted(void **state)
{
    fgs_grid g;
    fgs_pose p = {0, 0, FGS_R(0.3)};
    fgs_grid_update_stats st;
    uint16_t i;
    (void)state;
    make(&g);
    assert_int_equal(fgs_scan_init(&scan, 181, FGS_R(-1.5707963), FGS_R(0.01745329), FGS_R(80)), FGS_OK);
    for (i = 0; i < 181; i++) {
        fgs_scan_set_range_mm(&scan, i, i % 2 ? 30000 : 500, NULL); /* 30 m: far outside */
    }
    assert_int_equal(fgs_grid_add_scan(&g, &p, &scan, &st), FGS_OK);
    assert_int_equal(st.beams_used + st.beams_none, 181);
    assert_int_equal(st.beams_clipped, 90);
    assert_true(g.occupied > 0);
    guards_intact();
    /* a pose far outside the map: every beam is clipped, nothing is written */
    p.x = FGS_R(100);
    assert_int_equal(fgs_grid_add_scan(&g, &p, &scan, &st), FGS_OK);
    assert_int_equal(st.beams_used, 0);
    guards_intact();
}

static void test_no_return_beams_are_not_traced(void **state)
{
    fgs_grid g;
    fgs_pose p = {0, 0, 0};
    fgs_grid_update_stats st;
    (void)state;
    make(&g);
    assert_int_equal(fgs_scan_init(&scan, 3, 0, FGS_R(0.1), FGS_R(30)), FGS_OK);
    assert_int_equal(fgs_grid_add_scan(&g, &p, &scan, &st), FGS_OK);
    assert_int_equal(st.beams_none, 3);
    assert_int_equal(g.seen_max_x, -1);
}

/* Clear zeroes only the seen box and the fields' reach around it, and
 * that is every byte a scan wrote: the whole buffer is zero afterwards,
 * wherever the scans went (near an edge too), and the guards are intact. */
static void test_clear_leaves_every_byte_zero(void **state)
{
    fgs_grid g;
    /* arcs of hits 1 m away: the box's extreme cells are hits, whose field
     * reaches past the box; the third scan leaves the map */
    fgs_pose p[3] = {{FGS_R(0.0), FGS_R(0.0), FGS_R(3.14159)}, {FGS_R(0.2), FGS_R(0.1), FGS_R(1.5708)}, {FGS_R(1.55), FGS_R(-1.15), FGS_R(-0.7)}};
    uint16_t i;
    int k;
    int32_t x, y;
    (void)state;
    make(&g);
    assert_int_equal(fgs_scan_init(&scan, 90, FGS_R(-1.5), FGS_R(0.0349), FGS_R(30)), FGS_OK);
    for (i = 0; i < 90; i++) {
        assert_int_equal(fgs_scan_set_range_mm(&scan, i, 1000, NULL), FGS_OK);
    }
    for (k = 0; k < 3; k++) {
        assert_int_equal(fgs_grid_add_scan(&g, &p[k], &scan, NULL), FGS_OK);
    }
    assert_true(g.occupied > 0);
    assert_true(g.tiles_used > 0);
    fgs_grid_clear(&g);
    assert_int_equal(g.tiles_used, 0);
    for (y = 0; y < H; y++) {
        for (x = 0; x < W; x++) {
            assert_int_equal(fgs_grid_get(&g, x, y), 0);
            assert_int_equal(fgs_grid_field(&g, x, y), 0);
            assert_int_equal(fgs_grid_coarse_field(&g, x / FGS_GRID_COARSE, y / FGS_GRID_COARSE), 0);
        }
    }
    assert_int_equal(g.occupied, 0);
    assert_true(g.seen_max_x < g.seen_min_x);
    guards_intact();
    fgs_grid_clear(&g); /* nothing seen: a no-op */
    guards_intact();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bytes_needed_is_one_and_a_half_per_cell_plus_coarse),
        cmocka_unit_test(test_coarse_field_follows_occupied_blocks),
        cmocka_unit_test(test_fields_match_a_recomputation_after_clears),
        cmocka_unit_test(test_end_point_stamp_is_sub_cell_and_clipped),
        cmocka_unit_test(test_init_rejects_short_buffer_and_bad_args),
        cmocka_unit_test(test_nibbles_round_trip_without_crosstalk),
        cmocka_unit_test(test_outside_reads_zero_and_writes_are_refused),
        cmocka_unit_test(test_world_cell_conversion),
        cmocka_unit_test(test_hits_and_misses_move_state_with_saturation),
        cmocka_unit_test(test_field_peaks_on_occupied_and_falls_off),
        cmocka_unit_test(test_init_zeroed_equals_init_on_a_zero_buffer),
        cmocka_unit_test(test_ray_update_marks_free_path_and_hit_end),
        cmocka_unit_test(test_beams_leaving_the_map_are_clipped_and_counted),
        cmocka_unit_test(test_no_return_beams_are_not_traced),
        cmocka_unit_test(test_clear_leaves_every_byte_zero),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

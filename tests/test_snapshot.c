/* Map snapshots: format, CRC, refusal of damaged and truncated input, atomic
 * files, and the fgslam-map tool ($FGS_BIN_DIR or build/bin). */
#include <dirent.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>
#include <cmocka.h>

#include "fgslam/snapshot.h"
#include "snapshot_io.h"
#include "synth.h"

#define CELLS 400 /* the synthetic room in 400 x 400 cells at 5 cm, origin (-10, -10) */
#define SENTINEL 0x5A

static synth_world world;
static fgs_scan scratch;

typedef struct fixture {
    fgs_grid g;
    uint8_t *mem;
    uint8_t *snap;
    size_t len;
    char dir[64];
} fixture;

static void snap_of(fixture *f, uint32_t flags, uint32_t seq)
{
    fgs_snapshot_meta m = {123456789, seq, flags};
    size_t cap = fgs_snapshot_bytes(&f->g, flags);
    assert_true(cap > FGS_SNAPSHOT_HEADER_BYTES);
    free(f->snap);
    f->snap = malloc(cap);
    assert_non_null(f->snap);
    assert_int_equal(fgs_snapshot_write(&f->g, &m, f->snap, cap, &f->len), FGS_OK);
    assert_int_equal(f->len, cap);
}

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    if (f == NULL) {
        return -1;
    }
    f->mem = synth_mapped_room(&world, &f->g, CELLS, &scratch);
    strcpy(f->dir, "/tmp/fgs_test_snapshot_XXXXXX");
    if (f->mem == NULL || mkdtemp(f->dir) == NULL) {
        free(f->mem);
        free(f);
        return -1;
    }
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", f->dir);
    if (system(cmd) != 0) {
        return -1;
    }
    free(f->mem);
    free(f->snap);
    free(f);
    return 0;
}

static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void wr32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

/* After editing a header field: make both CRCs right again. */
static void fix_crcs(uint8_t *s, size_t len)
{
    wr32(s + 64, (uint32_t)crc32(0L, s + 88, (uInt)(len - 88)));
    wr32(s + 84, (uint32_t)crc32(0L, s, 84));
}

/* The stored window of a grid: the seen box and the field's reach around it. */
static void window_of(const fgs_grid *g, int32_t *wx, int32_t *wy, int32_t *ww, int32_t *wh)
{
    int32_t r = FGS_GRID_FIELD_RADIUS;
    *wx = g->seen_min_x - r < 0 ? 0 : g->seen_min_x - r;
    *wy = g->seen_min_y - r < 0 ? 0 : g->seen_min_y - r;
    *ww = (g->seen_max_x + r >= g->width ? g->width - 1 : g->seen_max_x + r) - *wx + 1;
    *wh = (g->seen_max_y + r >= g->height ? g->height - 1 : g->seen_max_y + r) - *wy + 1;
}

static void fields_equal(const fgs_grid *a, const fgs_grid *b)
{
    int32_t x, y;
    for (y = 0; y < a->height; y++) {
        for (x = 0; x < a->width; x++) {
            if (fgs_grid_field(a, x, y) != fgs_grid_field(b, x, y)) {
                fail_msg("field %d,%d: %d vs %d", x, y, fgs_grid_field(a, x, y), fgs_grid_field(b, x, y));
            }
        }
    }
}

static void cells_equal(const fgs_grid *a, const fgs_grid *b)
{
    int32_t x, y;
    assert_int_equal(a->width, b->width);
    assert_int_equal(a->height, b->height);
    for (y = 0; y < a->height; y++) {
        for (x = 0; x < a->width; x++) {
            if (fgs_grid_get(a, x, y) != fgs_grid_get(b, x, y)) {
                fail_msg("cell %d,%d: %d vs %d", x, y, fgs_grid_get(a, x, y), fgs_grid_get(b, x, y));
            }
        }
    }
    assert_int_equal(a->occupied, b->occupied);
    assert_int_equal(a->seen_min_x, b->seen_min_x);
    assert_int_equal(a->seen_min_y, b->seen_min_y);
    assert_int_equal(a->seen_max_x, b->seen_max_x);
    assert_int_equal(a->seen_max_y, b->seen_max_y);
}

/* ---- format ------------------------------------------------------------------ */
static void test_crc32_is_zlibs_for_any_split(void **state)
{
    uint8_t buf[3001];
    size_t i, cut;
    (void)state;
    for (i = 0; i < sizeof buf; i++) {
        buf[i] = (uint8_t)(i * 131u + (i >> 3));
    }
    assert_int_equal(fgs_snapshot_crc32(0, (const uint8_t *)"123456789", 9), 0xCBF43926u); /* the check value */
    for (cut = 0; cut < sizeof buf; cut += 97) {
        uint32_t c = fgs_snapshot_crc32(fgs_snapshot_crc32(0, buf, cut), buf + cut, sizeof buf - cut);
        assert_int_equal(c, (uint32_t)crc32(0L, buf, sizeof buf));
    }
}

static void test_header_fields_sit_at_their_documented_offsets(void **state)
{
    fixture *f = *state;
    const uint8_t *s;
    snap_of(f, 0, 42);
    s = f->snap;
    assert_memory_equal(s, "FGSMAP\x1a\n", 8);
    int32_t wx, wy, ww, wh, x, y;
    uint8_t *plane;
    window_of(&f->g, &wx, &wy, &ww, &wh);
    assert_true(ww > 0 && ww < CELLS && wh > 0 && wh < CELLS); /* the room, not the whole extent */
    assert_int_equal(s[8] | (s[9] << 8), 2);
    assert_int_equal(s[10] | (s[11] << 8), 88);
    assert_int_equal(rd32(s + 12), 0);
    assert_int_equal(rd32(s + 16), CELLS);
    assert_int_equal(rd32(s + 20), CELLS);
    /* 5 cm in micrometres; in Q16.16 the grid's cell is 0.0500031 m */
    assert_int_equal(rd32(s + 24), FGS_FIXED ? 50003 : 50000);
    assert_int_equal(rd32(s + 28), 0);
    assert_int_equal((int32_t)rd32(s + 32), -10000000); /* -10 m, low word; high word all ones */
    assert_int_equal(rd32(s + 36), 0xFFFFFFFFu);
    assert_int_equal(rd32(s + 48), 123456789);
    assert_int_equal(rd32(s + 56), 42);
    assert_int_equal(rd32(s + 60), (ww * wh + 1) / 2);
    assert_int_equal(rd32(s + 64), (uint32_t)crc32(0L, s + 88, (uInt)((ww * wh + 1) / 2)));
    assert_int_equal(rd32(s + 68), wx);
    assert_int_equal(rd32(s + 72), wy);
    assert_int_equal(rd32(s + 76), ww);
    assert_int_equal(rd32(s + 80), wh);
    assert_int_equal(rd32(s + 84), (uint32_t)crc32(0L, s, 84));
    /* the window's cells as one flat plane, low nibble first */
    plane = calloc(1, (size_t)(ww * wh + 1) / 2);
    assert_non_null(plane);
    for (y = 0; y < wh; y++) {
        for (x = 0; x < ww; x++) {
            size_t k = (size_t)y * (size_t)ww + (size_t)x;
            plane[k / 2] = (uint8_t)(plane[k / 2] | (fgs_grid_get(&f->g, wx + x, wy + y) << (4 * (k & 1u))));
        }
    }
    assert_memory_equal(s + 88, plane, (size_t)(ww * wh + 1) / 2);
    free(plane);
}

static void test_payload_in_chunks_equals_the_buffer_writer(void **state)
{
    fixture *f = *state;
    fgs_snapshot_meta m = {123456789, 7, FGS_SNAPSHOT_FIELD};
    uint8_t hdr[FGS_SNAPSHOT_HEADER_BYTES], chunk[1000];
    size_t at, step;
    snap_of(f, FGS_SNAPSHOT_FIELD, 7);
    assert_int_equal(fgs_snapshot_header(&f->g, &m, hdr), FGS_OK);
    assert_memory_equal(hdr, f->snap, sizeof hdr);
    for (step = 1; step <= sizeof chunk; step += 333) {
        for (at = sizeof hdr; at < f->len; at += step) {
            size_t n = f->len - at < step ? f->len - at : step;
            assert_int_equal(fgs_snapshot_payload(&f->g, m.flags, at - sizeof hdr, chunk, n), FGS_OK);
            assert_memory_equal(f->snap + at, chunk, n);
        }
    }
    assert_int_equal(fgs_snapshot_payload(&f->g, m.flags, f->len - sizeof hdr, chunk, 1), FGS_ERR_ARG);
    assert_int_equal(fgs_snapshot_payload(&f->g, m.flags, f->len - sizeof hdr, chunk, 0), FGS_OK);
}

static void test_round_trip_keeps_cells_geometry_and_metadata(void **state)
{
    fixture *f = *state;
    fgs_grid g2;
    fgs_snapshot_info in;
    uint8_t *mem2;
    snap_of(f, 0, 9);
    assert_int_equal(fgs_snapshot_peek(f->snap, f->len, &in), FGS_OK);
    mem2 = malloc(in.grid_bytes);
    assert_non_null(mem2);
    assert_int_equal(fgs_snapshot_parse(f->snap, f->len, &g2, mem2, in.grid_bytes, &in), FGS_OK);
    cells_equal(&f->g, &g2);
    assert_true(f->g.occupied > 100); /* the room really is in the map */
    assert_true(g2.resolution_m == f->g.resolution_m); /* exact round trip, both builds */
    assert_float_equal(FGS_TO_DOUBLE(g2.resolution_m), 0.05, FGS_FIXED ? 1e-5 : 1e-6);
    assert_float_equal(FGS_TO_DOUBLE(g2.origin_x), -10.0, 1e-5);
    assert_float_equal(FGS_TO_DOUBLE(g2.origin_y), -10.0, 1e-5);
    assert_int_equal(in.seq, 9);
    assert_int_equal(in.stamp_us, 123456789);
    assert_int_equal(in.total_bytes, f->len);
    free(mem2);
}

static void test_recomputed_field_is_the_cell_centred_one(void **state)
{
    fixture *f = *state;
    fgs_grid g2, ref;
    fgs_pose o = {FGS_R(-10), FGS_R(-10), 0};
    size_t n = fgs_grid_bytes_needed(CELLS, CELLS), differ = 0;
    uint8_t *mem2 = malloc(n), *memr = malloc(n);
    int32_t x, y;
    assert_non_null(mem2);
    assert_non_null(memr);
    snap_of(f, 0, 1);
    assert_int_equal(fgs_snapshot_parse(f->snap, f->len, &g2, mem2, n, NULL), FGS_OK);
    assert_int_equal(fgs_grid_init(&ref, memr, n, CELLS, CELLS, FGS_R(0.05), &o), FGS_OK);
    for (y = 0; y < CELLS; y++) {
        for (x = 0; x < CELLS; x++) {
            if (fgs_grid_get(&f->g, x, y) != 0) {
                assert_int_equal(fgs_grid_set(&ref, x, y, fgs_grid_get(&f->g, x, y)), FGS_OK);
            }
            if (fgs_grid_state(&f->g, x, y) == FGS_CELL_OCCUPIED) {
                assert_int_equal(fgs_grid_field(&g2, x, y), 255);
            }
        }
    }
    fields_equal(&g2, &ref);
    /* the live field keeps sub-cell end points: it differs, but only near walls */
    for (y = 0; y < CELLS; y++) {
        for (x = 0; x < CELLS; x++) {
            uint8_t a = fgs_grid_field(&f->g, x, y), b = fgs_grid_field(&g2, x, y);
            differ += a != b;
            assert_true((a == 0) == (b == 0) || a < 40 || b < 40);
        }
    }
    assert_true(differ > 0);
    free(mem2);
    free(memr);
}

static void test_stored_field_comes_back_exactly(void **state)
{
    fixture *f = *state;
    fgs_grid g2;
    size_t n = fgs_grid_bytes_needed(CELLS, CELLS);
    uint8_t *mem2 = malloc(n);
    assert_non_null(mem2);
    int32_t wx, wy, ww, wh;
    window_of(&f->g, &wx, &wy, &ww, &wh);
    snap_of(f, FGS_SNAPSHOT_FIELD, 1);
    assert_int_equal(f->len, 88 + (ww * wh + 1) / 2 + ww * wh);
    assert_int_equal(fgs_snapshot_parse(f->snap, f->len, &g2, mem2, n, NULL), FGS_OK);
    cells_equal(&f->g, &g2);
    fields_equal(&g2, &f->g);
    for (wy = 0; wy < g2.coarse_height; wy++) {
        for (wx = 0; wx < g2.coarse_width; wx++) {
            assert_int_equal(fgs_grid_coarse_field(&g2, wx, wy), fgs_grid_coarse_field(&f->g, wx, wy));
        }
    }
    free(mem2);
}

/* A version 1 file (72-byte header, the whole extent as the payload) as
 * the previous format wrote it, built here byte by byte. */
static void test_version_1_snapshots_still_load(void **state)
{
    fixture *f = *state;
    size_t cells = (size_t)CELLS * CELLS / 2, n = 72 + cells, k;
    uint8_t *v1 = calloc(1, n), *mem2;
    fgs_snapshot_info in;
    fgs_grid g2;
    int32_t x, y;
    assert_non_null(v1);
    snap_of(f, 0, 5);
    memcpy(v1, f->snap, 64);
    v1[8] = 1;
    v1[10] = 72;
    wr32(v1 + 60, (uint32_t)cells);
    for (y = 0; y < CELLS; y++) {
        for (x = 0; x < CELLS; x++) {
            k = (size_t)y * CELLS + (size_t)x;
            v1[72 + k / 2] = (uint8_t)(v1[72 + k / 2] | (fgs_grid_get(&f->g, x, y) << (4 * (k & 1u))));
        }
    }
    wr32(v1 + 64, (uint32_t)crc32(0L, v1 + 72, (uInt)cells));
    wr32(v1 + 68, (uint32_t)crc32(0L, v1, 68));
    assert_int_equal(fgs_snapshot_peek(v1, n, &in), FGS_OK);
    assert_int_equal(in.version, 1);
    assert_int_equal(in.win_w, CELLS);
    assert_int_equal(in.header_bytes, 72);
    mem2 = malloc(in.grid_bytes);
    assert_non_null(mem2);
    assert_int_equal(fgs_snapshot_parse(v1, n, &g2, mem2, in.grid_bytes, NULL), FGS_OK);
    cells_equal(&f->g, &g2);
    v1[72 + 1000] ^= 4;
    assert_string_equal(fgs_snapshot_describe(v1, n), "payload damaged (CRC mismatch)");
    v1[10] = 88;
    assert_string_equal(fgs_snapshot_describe(v1, n), "header length field is wrong for version 1");
    free(mem2);
    free(v1);
}

/* The room mapped into a grid of a small pool over a large extent: it
 * saves, loads into its own pool (of the tiles the window needs) and
 * restores into a pool as small as the map's; a pool with fewer slots than
 * the map's tiles is refused before anything is written. */
static void test_tiled_grid_round_trips_and_a_short_pool_is_refused(void **state)
{
    fixture *f = *state;
    fgs_pose o = {FGS_R(-10), FGS_R(-10), 0};
    const int32_t side = 4096; /* 205 m: 4096 tiles of 64 cells, fully backed 27 MB */
    uint32_t pool = f->g.tiles_used + 8u;
    size_t n = fgs_grid_tiled_bytes_needed(side, side, pool);
    uint8_t *mem2 = malloc(n), *mem3, *snap;
    fgs_snapshot_meta m = {1, 2, FGS_SNAPSHOT_FIELD};
    fgs_snapshot_info in;
    fgs_grid big, g2, small;
    size_t cap, len;
    int32_t x, y;
    assert_non_null(mem2);
    assert_int_equal(fgs_grid_init_tiled(&big, mem2, n, side, side, pool, FGS_R(0.05), &o), FGS_OK);
    for (y = 0; y < CELLS; y++) {
        for (x = 0; x < CELLS; x++) {
            if (fgs_grid_get(&f->g, x, y) != 0) {
                assert_int_equal(fgs_grid_set(&big, x, y, fgs_grid_get(&f->g, x, y)), FGS_OK);
            }
        }
    }
    assert_int_equal(big.tiles_full, 0);
    cap = fgs_snapshot_bytes(&big, m.flags);
    snap = malloc(cap);
    assert_non_null(snap);
    assert_int_equal(fgs_snapshot_write(&big, &m, snap, cap, &len), FGS_OK);
    assert_true(len < 88 + (size_t)CELLS * CELLS * 3 / 2); /* the window, not the 4096^2 extent */
    assert_int_equal(fgs_snapshot_peek(snap, len, &in), FGS_OK);
    assert_int_equal(in.width, side);
    assert_true(in.tiles >= big.tiles_used && in.tiles < 64);
    mem3 = malloc(in.grid_bytes);
    assert_non_null(mem3);
    assert_int_equal(fgs_snapshot_parse(snap, len, &g2, mem3, in.grid_bytes, NULL), FGS_OK);
    assert_int_equal(g2.tiles_full, 0);
    cells_equal(&big, &g2);
    fields_equal(&big, &g2);
    free(mem3);
    /* restore into a pool of exactly the tiles the map took */
    mem3 = malloc(fgs_grid_tiled_bytes_needed(side, side, big.tiles_used));
    assert_non_null(mem3);
    assert_int_equal(fgs_grid_init_tiled(&small, mem3, fgs_grid_tiled_bytes_needed(side, side, big.tiles_used), side,
                                         side, big.tiles_used, FGS_R(0.05), &o), FGS_OK);
    assert_int_equal(fgs_snapshot_restore(snap, len, &small, NULL), FGS_OK);
    cells_equal(&big, &small);
    fields_equal(&big, &small);
    assert_int_equal(small.tiles_used, big.tiles_used);
    free(mem3);
    /* one slot short of the tiles holding cells: refused, the grid as it was */
    mem3 = malloc(fgs_grid_tiled_bytes_needed(side, side, 2));
    assert_non_null(mem3);
    assert_int_equal(fgs_grid_init_tiled(&small, mem3, fgs_grid_tiled_bytes_needed(side, side, 2), side, side, 2,
                                         FGS_R(0.05), &o), FGS_OK);
    assert_int_equal(fgs_grid_set(&small, 5, 5, 15), FGS_OK);
    assert_int_equal(fgs_snapshot_restore(snap, len, &small, NULL), FGS_ERR_FULL);
    assert_int_equal(fgs_grid_get(&small, 5, 5), 15);
    assert_int_equal(small.tiles_used, 1);
    free(mem3);
    free(snap);
    free(mem2);
}

static void test_empty_map_stores_an_empty_window(void **state)
{
    static uint8_t mem[FGS_GRID_BYTES(100, 70)], mem2[FGS_GRID_BYTES(100, 70)];
    uint8_t out[FGS_SNAPSHOT_HEADER_BYTES];
    fgs_pose o = {0, 0, 0};
    fgs_snapshot_meta m = {0, 0, FGS_SNAPSHOT_FIELD};
    fgs_snapshot_info in;
    fgs_grid g, g2;
    size_t len;
    (void)state;
    assert_int_equal(fgs_grid_init(&g, mem, sizeof mem, 100, 70, FGS_R(0.1), &o), FGS_OK);
    assert_int_equal(fgs_snapshot_bytes(&g, m.flags), FGS_SNAPSHOT_HEADER_BYTES);
    assert_int_equal(fgs_snapshot_write(&g, &m, out, sizeof out, &len), FGS_OK);
    assert_int_equal(len, FGS_SNAPSHOT_HEADER_BYTES);
    assert_int_equal(fgs_snapshot_parse(out, len, &g2, mem2, sizeof mem2, &in), FGS_OK);
    assert_int_equal(in.win_w, 0);
    assert_int_equal(g2.width, 100);
    assert_true(g2.seen_max_x < g2.seen_min_x);
    assert_int_equal(g2.tiles_used, 0);
}

/* ---- refusal ------------------------------------------------------------------ */
static void test_every_truncation_is_refused_without_touching_memory(void **state)
{
    fixture *f = *state;
    size_t n = fgs_grid_bytes_needed(CELLS, CELLS), cut, i;
    uint8_t *mem2 = malloc(n);
    fgs_grid g2;
    assert_non_null(mem2);
    snap_of(f, 0, 1);
    memset(mem2, SENTINEL, n);
    for (cut = 0; cut < f->len; cut++) {
        fgs_result r = fgs_snapshot_parse(f->snap, cut, &g2, mem2, n, NULL);
        if (r != FGS_ERR_TRUNC) {
            fail_msg("prefix of %lu bytes: %d", (unsigned long)cut, r);
        }
    }
    for (i = 0; i < n; i++) {
        assert_int_equal(mem2[i], SENTINEL);
    }
    assert_string_equal(fgs_snapshot_describe(f->snap, f->len - 1), "truncated: fewer bytes than the header announces");
    assert_string_equal(fgs_snapshot_describe(f->snap, 40), "truncated inside the header");
    free(mem2);
}

static void test_every_single_bit_flip_is_refused(void **state)
{
    fixture *f = *state;
    size_t n = fgs_grid_bytes_needed(CELLS, CELLS), pos, i;
    uint8_t *mem2 = malloc(n);
    fgs_grid g2;
    int bit;
    assert_non_null(mem2);
    snap_of(f, 0, 1);
    memset(mem2, SENTINEL, n);
    for (pos = 0; pos < f->len; pos++) {
        for (bit = 0; bit < 8; bit++) {
            fgs_result r;
            if (pos >= 88 && (pos % 97 != 0 || bit != (int)(pos % 8))) {
                continue; /* the payload: one bit in every 97th byte keeps the test fast */
            }
            f->snap[pos] ^= (uint8_t)(1u << bit);
            r = fgs_snapshot_parse(f->snap, f->len, &g2, mem2, n, NULL);
            f->snap[pos] ^= (uint8_t)(1u << bit);
            if (r == FGS_OK) {
                fail_msg("flip of bit %d in byte %lu accepted", bit, (unsigned long)pos);
            }
            if (pos >= 12 && r != FGS_ERR_CRC) {
                fail_msg("flip of bit %d in byte %lu: %d, not a CRC error", bit, (unsigned long)pos, r);
            }
        }
    }
    for (i = 0; i < n; i++) {
        assert_int_equal(mem2[i], SENTINEL);
    }
    f->snap[100] ^= 1;
    assert_string_equal(fgs_snapshot_describe(f->snap, f->len), "payload damaged (CRC mismatch)");
    f->snap[100] ^= 1;
    f->snap[20] ^= 1;
    assert_string_equal(fgs_snapshot_describe(f->snap, f->len), "header damaged (CRC mismatch)");
    f->snap[20] ^= 1;
    f->snap[0] = 'P';
    assert_string_equal(fgs_snapshot_describe(f->snap, f->len), "not a fgslam map snapshot (bad magic)");
    assert_int_equal(fgs_snapshot_peek(f->snap, f->len, NULL), FGS_ERR_PROTO);
    free(mem2);
}

static void test_newer_version_and_unknown_flags_are_unsupported(void **state)
{
    fixture *f = *state;
    snap_of(f, 0, 1);
    f->snap[8] = 3;
    fix_crcs(f->snap, f->len);
    assert_int_equal(fgs_snapshot_peek(f->snap, f->len, NULL), FGS_ERR_UNSUPPORTED);
    assert_string_equal(fgs_snapshot_describe(f->snap, f->len), "snapshot version newer than this build reads");
    f->snap[8] = 2;
    f->snap[12] = 0x2;
    fix_crcs(f->snap, f->len);
    assert_int_equal(fgs_snapshot_peek(f->snap, f->len, NULL), FGS_ERR_UNSUPPORTED);
    f->snap[12] = 0;
    fix_crcs(f->snap, f->len);
    assert_int_equal(fgs_snapshot_peek(f->snap, f->len, NULL), FGS_OK);
}

static void test_header_fields_out_of_domain_are_refused_even_with_good_crcs(void **state)
{
    fixture *f = *state;
    static const struct {
        size_t off;
        uint32_t value;
    } bad[] = {
        {16, 0}, {16, 40000}, {20, 0xFFFFFFFFu}, /* dimensions */
        {24, 999}, {24, 1000000001u},            /* resolution */
        {28, 1},                                 /* reserved */
        {60, 12},                                /* payload length */
        {36, 0x7FFFFFFFu},                       /* origin x beyond the build's range */
        {68, 0xFFFFFFFFu}, {72, CELLS},          /* window outside the extent */
        {76, 0}, {80, CELLS + 1},
    };
    size_t i;
    snap_of(f, 0, 1);
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        uint8_t *s = malloc(f->len);
        assert_non_null(s);
        memcpy(s, f->snap, f->len);
        wr32(s + bad[i].off, bad[i].value);
        fix_crcs(s, f->len);
        if (fgs_snapshot_peek(s, f->len, NULL) != FGS_ERR_PROTO) {
            fail_msg("field at %lu = %lu accepted", (unsigned long)bad[i].off, (unsigned long)bad[i].value);
        }
        free(s);
    }
}

static void test_odd_cell_count_needs_a_zero_last_nibble(void **state)
{
    static uint8_t mem[FGS_GRID_BYTES(3, 3)], mem2[FGS_GRID_BYTES(3, 3)];
    uint8_t out[128];
    fgs_grid g, g2;
    fgs_pose o = {0, 0, 0};
    fgs_snapshot_meta m = {0, 0, 0};
    size_t len;
    (void)state;
    assert_int_equal(fgs_grid_init(&g, mem, sizeof mem, 3, 3, FGS_R(0.1), &o), FGS_OK);
    assert_int_equal(fgs_grid_set(&g, 2, 2, 15), FGS_OK);
    assert_int_equal(fgs_snapshot_write(&g, &m, out, sizeof out, &len), FGS_OK);
    assert_int_equal(len, 88 + 5); /* the window: the whole 3 x 3 map */
    assert_int_equal(fgs_snapshot_parse(out, len, &g2, mem2, sizeof mem2, NULL), FGS_OK);
    assert_int_equal(fgs_grid_get(&g2, 2, 2), 15);
    out[88 + 4] |= 0x30;
    fix_crcs(out, len);
    assert_int_equal(fgs_snapshot_parse(out, len, &g2, mem2, sizeof mem2, NULL), FGS_ERR_PROTO);
}

static void test_short_grid_memory_and_short_output_are_size_errors(void **state)
{
    fixture *f = *state;
    uint8_t small[64];
    fgs_grid g2;
    fgs_snapshot_meta m = {0, 0, 0};
    size_t len = 0;
    snap_of(f, 0, 1);
    assert_int_equal(fgs_snapshot_parse(f->snap, f->len, &g2, small, sizeof small, NULL), FGS_ERR_SIZE);
    assert_int_equal(fgs_snapshot_write(&f->g, &m, small, sizeof small, &len), FGS_ERR_SIZE);
    assert_int_equal(len, 0);
}

static void test_grid_the_format_cannot_hold_is_refused_for_writing(void **state)
{
    fixture *f = *state;
    fgs_snapshot_meta m = {0, 0, 0}, unknown = {0, 0, 0x80};
    uint8_t hdr[FGS_SNAPSHOT_HEADER_BYTES];
    fgs_grid g = f->g;
    g.resolution_m = FGS_R(5000.0); /* beyond 1 km */
    assert_int_equal(fgs_snapshot_header(&g, &m, hdr), FGS_ERR_ARG);
    assert_int_equal(fgs_snapshot_bytes(&g, 0), 0);
    assert_int_equal(fgs_snapshot_header(&f->g, &unknown, hdr), FGS_ERR_ARG);
    assert_int_equal(fgs_snapshot_header(NULL, &m, hdr), FGS_ERR_ARG);
}

static void test_restore_needs_the_same_geometry_and_replaces_content(void **state)
{
    fixture *f = *state;
    fgs_grid other;
    fgs_pose o = {FGS_R(-10), FGS_R(-10), 0};
    size_t n = fgs_grid_bytes_needed(CELLS, CELLS);
    uint8_t *mem2 = malloc(n);
    assert_non_null(mem2);
    snap_of(f, 0, 3);
    assert_int_equal(fgs_grid_init(&other, mem2, n, CELLS, CELLS - 1, FGS_R(0.05), &o), FGS_OK);
    assert_int_equal(fgs_grid_set(&other, 1, 1, 15), FGS_OK);
    assert_int_equal(fgs_snapshot_restore(f->snap, f->len, &other, NULL), FGS_ERR_STATE);
    assert_int_equal(fgs_grid_get(&other, 1, 1), 15);
    o.x = FGS_R(-9.5);
    assert_int_equal(fgs_grid_init(&other, mem2, n, CELLS, CELLS, FGS_R(0.05), &o), FGS_OK);
    assert_int_equal(fgs_snapshot_restore(f->snap, f->len, &other, NULL), FGS_ERR_STATE);
    o.x = FGS_R(-10);
    assert_int_equal(fgs_grid_init(&other, mem2, n, CELLS, CELLS, FGS_R(0.05), &o), FGS_OK);
    assert_int_equal(fgs_grid_set(&other, 1, 1, 15), FGS_OK); /* not in the snapshot: must go */
    assert_int_equal(fgs_snapshot_restore(f->snap, f->len, &other, NULL), FGS_OK);
    cells_equal(&f->g, &other);
    free(mem2);
}

static void test_trailing_bytes_are_ignored_and_the_end_reported(void **state)
{
    fixture *f = *state;
    fgs_snapshot_info in;
    uint8_t *longer;
    snap_of(f, 0, 1);
    longer = malloc(f->len + 10);
    assert_non_null(longer);
    memcpy(longer, f->snap, f->len);
    memset(longer + f->len, 0xEE, 10);
    assert_int_equal(fgs_snapshot_peek(longer, f->len + 10, &in), FGS_OK);
    assert_int_equal(in.total_bytes, f->len);
    free(longer);
}

/* ---- files ------------------------------------------------------------------------ */
static void path_in(const fixture *f, const char *name, char *out, size_t n)
{
    snprintf(out, n, "%s/%s", f->dir, name);
}

static int count_entries(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    int n = 0;
    assert_non_null(d);
    while ((e = readdir(d)) != NULL) {
        n += e->d_name[0] != '.';
    }
    closedir(d);
    return n;
}

static void test_file_save_load_round_trip_leaves_no_temporary(void **state)
{
    fixture *f = *state;
    char path[128], err[256];
    fgs_snapshot_meta m = {5, 77, 0};
    fgs_snapshot_info in;
    fgs_grid g2;
    void *mem2 = NULL;
    path_in(f, "map.fgsmap", path, sizeof path);
    assert_int_equal(fgs_snapio_save(&f->g, &m, path, err, sizeof err), FGS_OK);
    m.seq = 78; /* replacing an existing file */
    assert_int_equal(fgs_snapio_save(&f->g, &m, path, err, sizeof err), FGS_OK);
    assert_int_equal(count_entries(f->dir), 1);
    assert_int_equal(fgs_snapio_load(path, &g2, &mem2, &in, err, sizeof err), FGS_OK);
    assert_int_equal(in.seq, 78);
    cells_equal(&f->g, &g2);
    free(mem2);
}

static void test_file_damaged_or_truncated_is_refused_with_a_message(void **state)
{
    fixture *f = *state;
    char path[128], err[256];
    fgs_snapshot_meta m = {5, 1, 0};
    fgs_grid g2;
    void *mem2 = NULL;
    FILE *fp;
    path_in(f, "map.fgsmap", path, sizeof path);
    assert_int_equal(fgs_snapio_save(&f->g, &m, path, err, sizeof err), FGS_OK);
    assert_int_equal(truncate(path, 5000), 0);
    assert_int_equal(fgs_snapio_load(path, &g2, &mem2, NULL, err, sizeof err), FGS_ERR_TRUNC);
    assert_null(mem2);
    assert_non_null(strstr(err, path));
    assert_non_null(strstr(err, "refused: truncated"));
    assert_int_equal(fgs_snapio_save(&f->g, &m, path, err, sizeof err), FGS_OK);
    fp = fopen(path, "r+b");
    assert_non_null(fp);
    assert_int_equal(fseek(fp, 3000, SEEK_SET), 0);
    assert_int_equal(fputc(0x77, fp), 0x77);
    fclose(fp);
    assert_int_equal(fgs_snapio_load(path, &g2, &mem2, NULL, err, sizeof err), FGS_ERR_CRC);
    assert_non_null(strstr(err, "payload damaged"));
    assert_int_equal(fgs_snapio_restore(path, &f->g, NULL, err, sizeof err), FGS_ERR_CRC);
    path_in(f, "missing.fgsmap", path, sizeof path);
    assert_int_equal(fgs_snapio_load(path, &g2, &mem2, NULL, err, sizeof err), FGS_ERR_IO);
    assert_non_null(strstr(err, "No such file"));
}

static void test_file_save_into_missing_directory_fails_cleanly(void **state)
{
    fixture *f = *state;
    char path[128], err[256];
    fgs_snapshot_meta m = {5, 1, 0};
    path_in(f, "no/such/dir/map.fgsmap", path, sizeof path);
    assert_int_equal(fgs_snapio_save(&f->g, &m, path, err, sizeof err), FGS_ERR_IO);
    assert_non_null(strstr(err, "No such file"));
    assert_int_equal(count_entries(f->dir), 0);
}

static void test_stale_temporaries_of_dead_writers_are_removed(void **state)
{
    fixture *f = *state;
    char path[128], stale[160], live[160];
    unsigned removed = 99;
    pid_t child = fork();
    FILE *fp;
    assert_true(child >= 0);
    if (child == 0) {
        _exit(0);
    }
    assert_int_equal(waitpid(child, NULL, 0), child);
    path_in(f, "map.fgsmap", path, sizeof path);
    snprintf(stale, sizeof stale, "%s.tmp.%ld", path, (long)child);
    snprintf(live, sizeof live, "%s.tmp.%ld", path, (long)getpid());
    fp = fopen(stale, "w");
    assert_non_null(fp);
    fclose(fp);
    fp = fopen(live, "w");
    assert_non_null(fp);
    fclose(fp);
    assert_int_equal(fgs_snapio_remove_stale(path, &removed), FGS_OK);
    assert_int_equal(removed, 1);
    assert_int_not_equal(access(stale, F_OK), 0);
    assert_int_equal(access(live, F_OK), 0);
    unlink(live);
}

/* ---- fgslam-map ------------------------------------------------------------------------ */
static int run(const char *cmd)
{
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void test_map_tool_exports_and_refuses_damage(void **state)
{
    fixture *f = *state;
    const char *bin = getenv("FGS_BIN_DIR");
    char path[128], cmd[512], err[256], out[160];
    fgs_snapshot_meta m = {5, 11, 0};
    struct stat st;
    FILE *fp;
    path_in(f, "map.fgsmap", path, sizeof path);
    assert_int_equal(fgs_snapio_save(&f->g, &m, path, err, sizeof err), FGS_OK);
    if (bin == NULL) {
        bin = "build/bin";
    }
    snprintf(cmd, sizeof cmd, "%s/fgslam-map info %s | grep -q '^seq 11$'", bin, path);
    assert_int_equal(run(cmd), 0);
    snprintf(cmd, sizeof cmd, "%s/fgslam-map export %s -o %s/out --base room", bin, path, f->dir);
    assert_int_equal(run(cmd), 0);
    snprintf(out, sizeof out, "%s/out/room.pgm", f->dir);
    assert_int_equal(stat(out, &st), 0);
    snprintf(out, sizeof out, "%s/out/room.yaml", f->dir);
    assert_int_equal(stat(out, &st), 0);
    snprintf(out, sizeof out, "%s/out/room.png", f->dir);
    assert_int_equal(stat(out, &st), 0);
    fp = fopen(path, "r+b");
    assert_non_null(fp);
    assert_int_equal(fseek(fp, 2000, SEEK_SET), 0);
    assert_int_equal(fputc(0x11, fp), 0x11);
    fclose(fp);
    snprintf(cmd, sizeof cmd, "%s/fgslam-map check %s 2>%s/err.txt", bin, path, f->dir);
    assert_int_equal(run(cmd), 2);
    snprintf(cmd, sizeof cmd, "grep -q 'refused: payload damaged' %s/err.txt", f->dir);
    assert_int_equal(run(cmd), 0);
    snprintf(cmd, sizeof cmd, "%s/fgslam-map frobnicate %s 2>/dev/null", bin, path);
    assert_int_equal(run(cmd), 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc32_is_zlibs_for_any_split),
        cmocka_unit_test_setup_teardown(test_header_fields_sit_at_their_documented_offsets, setup, teardown),
        cmocka_unit_test_setup_teardown(test_payload_in_chunks_equals_the_buffer_writer, setup, teardown),
        cmocka_unit_test_setup_teardown(test_version_1_snapshots_still_load, setup, teardown),
        cmocka_unit_test_setup_teardown(test_tiled_grid_round_trips_and_a_short_pool_is_refused, setup, teardown),
        cmocka_unit_test(test_empty_map_stores_an_empty_window),
        cmocka_unit_test_setup_teardown(test_round_trip_keeps_cells_geometry_and_metadata, setup, teardown),
        cmocka_unit_test_setup_teardown(test_recomputed_field_is_the_cell_centred_one, setup, teardown),
        cmocka_unit_test_setup_teardown(test_stored_field_comes_back_exactly, setup, teardown),
        cmocka_unit_test_setup_teardown(test_every_truncation_is_refused_without_touching_memory, setup, teardown),
        cmocka_unit_test_setup_teardown(test_every_single_bit_flip_is_refused, setup, teardown),
        cmocka_unit_test_setup_teardown(test_newer_version_and_unknown_flags_are_unsupported, setup, teardown),
        cmocka_unit_test_setup_teardown(test_header_fields_out_of_domain_are_refused_even_with_good_crcs, setup,
                                        teardown),
        cmocka_unit_test(test_odd_cell_count_needs_a_zero_last_nibble),
        cmocka_unit_test_setup_teardown(test_short_grid_memory_and_short_output_are_size_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_grid_the_format_cannot_hold_is_refused_for_writing, setup, teardown),
        cmocka_unit_test_setup_teardown(test_restore_needs_the_same_geometry_and_replaces_content, setup, teardown),
        cmocka_unit_test_setup_teardown(test_trailing_bytes_are_ignored_and_the_end_reported, setup, teardown),
        cmocka_unit_test_setup_teardown(test_file_save_load_round_trip_leaves_no_temporary, setup, teardown),
        cmocka_unit_test_setup_teardown(test_file_damaged_or_truncated_is_refused_with_a_message, setup, teardown),
        cmocka_unit_test_setup_teardown(test_file_save_into_missing_directory_fails_cleanly, setup, teardown),
        cmocka_unit_test_setup_teardown(test_stale_temporaries_of_dead_writers_are_removed, setup, teardown),
        cmocka_unit_test_setup_teardown(test_map_tool_exports_and_refuses_damage, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

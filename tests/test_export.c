/* Map export: crop box, row flip, pixel values, YAML, PNG, atomic writes. */
#include <dirent.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>
#include <stb/stb_image.h>

#include "export.h"

/* 20 x 10 cells of 0.1 m, lower-left corner at (-1, -0.5). */
#define W 20
#define H 10

typedef struct fixture {
    char dir[64];
    uint8_t mem[FGS_GRID_BYTES(W, H)];
    fgs_grid g;
} fixture;

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    fgs_pose origin = {FGS_R(-1.0), FGS_R(-0.5), 0};
    if (f == NULL || fgs_grid_bytes_needed(W, H) > sizeof f->mem) {
        return -1;
    }
    strcpy(f->dir, "/tmp/fgs_test_export_XXXXXX");
    if (mkdtemp(f->dir) == NULL ||
        fgs_grid_init(&f->g, f->mem, sizeof f->mem, W, H, FGS_R(0.1), &origin) != FGS_OK) {
        return -1;
    }
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    DIR *d = opendir(f->dir);
    struct dirent *e;
    char path[352];
    while (d != NULL && (e = readdir(d)) != NULL) {
        if (e->d_name[0] != '.') {
            snprintf(path, sizeof path, "%s/%s", f->dir, e->d_name);
            remove(path);
        }
    }
    if (d != NULL) {
        closedir(d);
    }
    rmdir(f->dir);
    free(f);
    return 0;
}

/* Occupied (2,1) and (17,8), free (3,1), seen-but-unknown (5,7). */
static void mark(fixture *f)
{
    assert_int_equal(fgs_grid_set(&f->g, 2, 1, 15), FGS_OK);
    assert_int_equal(fgs_grid_set(&f->g, 17, 8, 12), FGS_OK);
    assert_int_equal(fgs_grid_set(&f->g, 3, 1, 1), FGS_OK);
    assert_int_equal(fgs_grid_set(&f->g, 5, 7, 9), FGS_OK);
}

static char *path_in(const fixture *f, const char *name)
{
    static char buf[160];
    snprintf(buf, sizeof buf, "%s/%s", f->dir, name);
    return buf;
}

static uint8_t *slurp(const char *path, size_t *n)
{
    FILE *fp = fopen(path, "rb");
    uint8_t *buf;
    long size;
    assert_non_null(fp);
    fseek(fp, 0, SEEK_END);
    size = ftell(fp);
    fseek(fp, 0, SEEK_SET);
    buf = malloc((size_t)size + 1);
    assert_non_null(buf);
    assert_int_equal(fread(buf, 1, (size_t)size, fp), (size_t)size);
    buf[size] = 0;
    fclose(fp);
    *n = (size_t)size;
    return buf;
}

static unsigned count_entries(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    unsigned n = 0;
    assert_non_null(d);
    while ((e = readdir(d)) != NULL) {
        n += e->d_name[0] != '.';
    }
    closedir(d);
    return n;
}

static void test_crop_is_the_seen_box_plus_margin_clipped_to_the_map(void **state)
{
    fixture *f = *state;
    fgs_export_box b;
    assert_int_equal(fgs_export_crop(&f->g, 1, &b), FGS_OK); /* nothing seen: centre cell */
    assert_int_equal(b.min_x, W / 2 - 1);
    assert_int_equal(b.max_x, W / 2 + 1);
    assert_int_equal(b.min_y, H / 2 - 1);
    assert_int_equal(b.max_y, H / 2 + 1);
    mark(f);
    assert_int_equal(fgs_export_crop(&f->g, 1, &b), FGS_OK);
    assert_int_equal(b.min_x, 1);
    assert_int_equal(b.max_x, 18);
    assert_int_equal(b.min_y, 0);
    assert_int_equal(b.max_y, 9);
    assert_int_equal(fgs_export_crop(&f->g, 5, &b), FGS_OK);
    assert_int_equal(b.min_x, 0);
    assert_int_equal(b.max_x, W - 1);
    assert_int_equal(fgs_export_crop(&f->g, -1, &b), FGS_ERR_ARG);
}

static void test_pgm_has_p5_header_and_flipped_rows_with_ros_values(void **state)
{
    fixture *f = *state;
    fgs_export_box b;
    char err[256];
    size_t n, off;
    uint8_t *pgm, *px;
    unsigned w, h, maxval;
    int used = 0;
    mark(f);
    assert_int_equal(fgs_export_crop(&f->g, 1, &b), FGS_OK);
    assert_int_equal(fgs_export_pgm(&f->g, &b, path_in(f, "m.pgm"), err, sizeof err), FGS_OK);
    pgm = slurp(path_in(f, "m.pgm"), &n);
    assert_memory_equal(pgm, "P5\n", 3);
    off = 3;
    while (pgm[off] == '#') { /* a comment line */
        while (pgm[off] != '\n') {
            off++;
        }
        off++;
    }
    assert_int_equal(sscanf((char *)pgm + off, "%u %u %u%n", &w, &h, &maxval, &used), 3);
    off += (size_t)used + 1; /* one whitespace byte before the raster */
    assert_int_equal(w, 18);
    assert_int_equal(h, 10);
    assert_int_equal(maxval, 255);
    assert_int_equal(n - off, (size_t)w * h);
    px = pgm + off;
    /* cell (ix, iy) is column ix - 1, row 9 - iy: the top row is the largest y */
    assert_int_equal(px[(9 - 1) * w + (2 - 1)], FGS_EXPORT_OCCUPIED);
    assert_int_equal(px[(9 - 1) * w + (3 - 1)], FGS_EXPORT_FREE);
    assert_int_equal(px[(9 - 7) * w + (5 - 1)], FGS_EXPORT_UNKNOWN);
    assert_int_equal(px[(9 - 8) * w + (17 - 1)], FGS_EXPORT_OCCUPIED);
    assert_int_equal(px[(9 - 0) * w + 0], FGS_EXPORT_UNKNOWN);
    assert_int_equal(FGS_EXPORT_OCCUPIED, 0);
    assert_int_equal(FGS_EXPORT_FREE, 254);
    assert_int_equal(FGS_EXPORT_UNKNOWN, 205);
    {
        size_t i, dark = 0;
        for (i = 0; i < (size_t)w * h; i++) {
            dark += px[i] == FGS_EXPORT_OCCUPIED;
        }
        assert_int_equal(dark, 2);
    }
    free(pgm);
}

static void test_yaml_names_image_resolution_and_lower_left_origin(void **state)
{
    fixture *f = *state;
    fgs_export_box b;
    char err[256];
    size_t n;
    char *yaml;
    double res, ox, oy, oz;
    mark(f);
    assert_int_equal(fgs_export_crop(&f->g, 1, &b), FGS_OK);
    assert_int_equal(fgs_export_yaml(&f->g, &b, "m.pgm", path_in(f, "m.yaml"), err, sizeof err), FGS_OK);
    yaml = (char *)slurp(path_in(f, "m.yaml"), &n);
    assert_non_null(strstr(yaml, "image: m.pgm\n"));
    assert_non_null(strstr(yaml, "negate: 0\n"));
    assert_non_null(strstr(yaml, "occupied_thresh: 0.65\n"));
    assert_non_null(strstr(yaml, "free_thresh: 0.196\n"));
    assert_int_equal(sscanf(strstr(yaml, "resolution:"), "resolution: %lf", &res), 1);
    assert_float_equal(res, 0.1, FGS_FIXED ? 1e-5 : 1e-6); /* Q16.16: 0.1 is 0.100006 */
    assert_int_equal(sscanf(strstr(yaml, "origin:"), "origin: [%lf, %lf, %lf]", &ox, &oy, &oz), 3);
    /* lower-left pixel = cell (1, 0): -1 + 1 * 0.1, -0.5 + 0 * 0.1 */
    assert_float_equal(ox, -0.9, 1e-5);
    assert_float_equal(oy, -0.5, 1e-5);
    assert_float_equal(oz, 0.0, 1e-12);
    free(yaml);
}

static void test_png_has_signature_map_greys_and_the_trajectory_in_colour(void **state)
{
    fixture *f = *state;
    fgs_export_config cfg;
    fgs_export_box b;
    /* along the row of cells iy = 4 from x = -0.75 (cell 2) to 0.45 (cell 14),
     * then far outside the map: clipped, not a crash */
    fgs_export_point traj[3] = {{-0.75, -0.05}, {0.45, -0.05}, {1.0e9, -1.0e9}};
    char err[256];
    size_t n;
    uint8_t *png, *img;
    int w, h, comp;
    static const uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    fgs_export_config_default(&cfg);
    mark(f);
    assert_int_equal(fgs_export_crop(&f->g, 1, &b), FGS_OK);
    assert_int_equal(fgs_export_png(&f->g, &b, &cfg, traj, 3, path_in(f, "m.png"), err, sizeof err), FGS_OK);
    png = slurp(path_in(f, "m.png"), &n);
    assert_true(n > 8);
    assert_memory_equal(png, sig, 8);
    img = stbi_load_from_memory(png, (int)n, &w, &h, &comp, 3);
    assert_non_null(img);
    assert_int_equal(w, 18);
    assert_int_equal(h, 10);
    /* an occupied cell off the path stays black: (17, 8) */
    assert_int_equal(img[3 * ((9 - 8) * w + 16)], 0);
    /* the free cell (3, 1) stays grey 254 */
    assert_int_equal(img[3 * ((9 - 1) * w + 2) + 1], FGS_EXPORT_FREE);
    /* the middle of the segment, cell (8, 4) -> column 7, row 5, is path colour */
    {
        const uint8_t *p = img + 3 * ((9 - 4) * w + 7);
        assert_int_equal(p[0], cfg.path_rgb[0]);
        assert_int_equal(p[1], cfg.path_rgb[1]);
        assert_int_equal(p[2], cfg.path_rgb[2]);
    }
    stbi_image_free(img);
    free(png);
}

static void test_export_map_writes_three_files_and_no_temporaries(void **state)
{
    fixture *f = *state;
    char err[256];
    fgs_export_point traj[2] = {{0.0, 0.0}, {0.3, 0.2}};
    mark(f);
    assert_int_equal(fgs_export_map(&f->g, NULL, f->dir, "map", traj, 2, err, sizeof err), FGS_OK);
    assert_int_equal(access(path_in(f, "map.pgm"), R_OK), 0);
    assert_int_equal(access(path_in(f, "map.yaml"), R_OK), 0);
    assert_int_equal(access(path_in(f, "map.png"), R_OK), 0);
    assert_int_equal(count_entries(f->dir), 3);
}

static void test_atomic_file_replaces_on_commit_and_keeps_old_on_abort(void **state)
{
    fixture *f = *state;
    fgs_export_file af;
    char err[256], target[160];
    size_t n;
    uint8_t *text;
    snprintf(target, sizeof target, "%s", path_in(f, "out.txt"));
    assert_int_equal(fgs_export_file_open(&af, target, err, sizeof err), FGS_OK);
    fputs("first\n", af.f);
    assert_int_equal(access(target, F_OK), -1); /* nothing under the final name yet */
    assert_int_equal(count_entries(f->dir), 1); /* the temporary */
    assert_int_equal(fgs_export_file_commit(&af, err, sizeof err), FGS_OK);
    assert_int_equal(count_entries(f->dir), 1);

    assert_int_equal(fgs_export_file_open(&af, target, err, sizeof err), FGS_OK);
    fputs("second, abandoned\n", af.f);
    fgs_export_file_abort(&af);
    assert_int_equal(count_entries(f->dir), 1);
    text = slurp(target, &n);
    assert_string_equal((char *)text, "first\n");
    free(text);
}

static void test_unwritable_directory_is_io_error_with_message(void **state)
{
    fixture *f = *state;
    char err[256] = "";
    mark(f);
    assert_int_equal(fgs_export_map(&f->g, NULL, "/nonexistent/fgslam", "map", NULL, 0, err, sizeof err),
                     FGS_ERR_IO);
    assert_non_null(strstr(err, "/nonexistent/fgslam"));
}

/* ---- streamed PGM, bounded PNG ------------------------------------------------------------ */
/* A tiled grid over heap storage (big extents, few tiles). */
typedef struct big_grid {
    uint8_t *mem;
    fgs_grid g;
} big_grid;

static void big_init(big_grid *b, int32_t w, int32_t h, uint32_t tiles)
{
    size_t n = fgs_grid_tiled_bytes_needed(w, h, tiles);
    fgs_pose origin = {FGS_R(-3.0), FGS_R(2.0), 0};
    assert_true(n > 0);
    b->mem = calloc(1, n);
    assert_non_null(b->mem);
    assert_int_equal(fgs_grid_init_tiled_zeroed(&b->g, b->mem, n, w, h, tiles, FGS_R(0.05), &origin), FGS_OK);
}

/* The PGM as the whole-plane writer made it: header, then fgs_export_render's plane. */
static uint8_t *full_plane_pgm(const fgs_grid *g, const fgs_export_box *b, size_t *n)
{
    size_t w = (size_t)(b->max_x - b->min_x + 1), h = (size_t)(b->max_y - b->min_y + 1);
    char head[128];
    int hl = snprintf(head, sizeof head, "P5\n# fgslam map, resolution %g m\n%lu %lu\n255\n",
                      FGS_TO_DOUBLE(g->resolution_m), (unsigned long)w, (unsigned long)h);
    uint8_t *out = malloc((size_t)hl + w * h);
    assert_non_null(out);
    memcpy(out, head, (size_t)hl);
    assert_int_equal(fgs_export_render(g, b, out + hl, w * h), FGS_OK);
    *n = (size_t)hl + w * h;
    return out;
}

static void test_streamed_pgm_is_byte_identical_to_the_full_plane_render(void **state)
{
    fixture *f = *state;
    big_grid big;
    fgs_export_box b;
    char err[256];
    uint8_t *want, *got;
    size_t nw, ng;
    uint32_t seed = 12345u, i;
    int32_t margin;
    /* 300 x 200 cells, 5 x 4 tiles, 12 slots: some tiles stay without one
     * (unknown); random counters over the whole extent, so every state sits
     * on every tile border somewhere */
    big_init(&big, 300, 200, 12);
    for (i = 0; i < 6000; i++) {
        int32_t x, y;
        seed = seed * 1103515245u + 12345u;
        x = (int32_t)((seed >> 8) % 300u);
        seed = seed * 1103515245u + 12345u;
        y = (int32_t)((seed >> 8) % 200u);
        (void)fgs_grid_set(&big.g, x, y, (uint8_t)(1u + (seed >> 20) % 15u)); /* FGS_ERR_FULL off the pool */
    }
    assert_true(big.g.tiles_full > 0); /* some writes found no slot: absent tiles are in the box */
    assert_true(big.g.occupied > 100);
    for (margin = 0; margin <= 400; margin += 400) { /* the seen box, and the whole map */
        assert_int_equal(fgs_export_crop(&big.g, margin, &b), FGS_OK);
        want = full_plane_pgm(&big.g, &b, &nw);
        assert_int_equal(fgs_export_pgm(&big.g, &b, path_in(f, "s.pgm"), err, sizeof err), FGS_OK);
        got = slurp(path_in(f, "s.pgm"), &ng);
        assert_int_equal(ng, nw);
        assert_memory_equal(got, want, nw);
        free(got);
        free(want);
    }
    /* a row outside the box is refused, not rendered */
    {
        uint8_t row[300];
        assert_int_equal(fgs_export_render_row(&big.g, &b, b.max_y + 1, row), FGS_ERR_ARG);
        assert_int_equal(fgs_export_render_row(&big.g, &b, b.min_y, row), FGS_OK);
    }
    free(big.mem);
}

/* Smallest f by brute force. */
static size_t scale_by_search(size_t w, size_t h, size_t max)
{
    size_t f = 1;
    while (((w + f - 1) / f) * ((h + f - 1) / f) > max) {
        f++;
    }
    return f;
}

static void test_png_scale_is_the_smallest_factor_that_fits(void **state)
{
    static const size_t sides[] = {1, 2, 3, 7, 64, 999, 1000, 1001, 1414, 1415, 4941, 5001, 16384};
    static const uint32_t bounds[] = {1, 2, 3, 10, 1000, 65536, 1999999, FGS_EXPORT_PNG_MAX_PIXELS};
    size_t i, j, k;
    (void)state;
    for (i = 0; i < sizeof sides / sizeof sides[0]; i++) {
        for (j = 0; j < sizeof sides / sizeof sides[0]; j++) {
            for (k = 0; k < sizeof bounds / sizeof bounds[0]; k++) {
                fgs_export_box b = {0, 0, (int32_t)sides[i] - 1, (int32_t)sides[j] - 1};
                size_t pw = 0, ph = 0, want = scale_by_search(sides[i], sides[j], bounds[k]);
                assert_int_equal(fgs_export_png_scale(&b, bounds[k], &pw, &ph), want);
                assert_true(pw * ph <= bounds[k]);
                assert_int_equal(pw, (sides[i] + want - 1) / want);
                assert_int_equal(ph, (sides[j] + want - 1) / want);
            }
        }
    }
    {
        fgs_export_box b = {0, 0, 9, 9}, bad = {5, 0, 4, 9};
        assert_int_equal(fgs_export_png_scale(&b, 0, NULL, NULL), 0);
        assert_int_equal(fgs_export_png_scale(&bad, 100, NULL, NULL), 0);
        assert_int_equal(fgs_export_png_scale(NULL, 100, NULL, NULL), 0);
        assert_int_equal(fgs_export_png_scale(&b, 100, NULL, NULL), 1);
    }
}

/* A 3000 x 2000 cell map: a wall one cell thick along iy = 1000 (ix 100..2900)
 * with free cells below it, two corner cells that make the seen box the whole
 * map, a trajectory along iy = 500 from ix 200 to 2800. */
static void big_world(big_grid *big, fgs_export_point traj[2])
{
    int32_t x;
    double res;
    big_init(big, 3000, 2000, 200);
    for (x = 100; x <= 2900; x++) {
        assert_int_equal(fgs_grid_set(&big->g, x, 1000, 15), FGS_OK);
        assert_int_equal(fgs_grid_set(&big->g, x, 999, 1), FGS_OK);
    }
    assert_int_equal(fgs_grid_set(&big->g, 0, 0, 1), FGS_OK);
    assert_int_equal(fgs_grid_set(&big->g, 2999, 1999, 1), FGS_OK);
    res = FGS_TO_DOUBLE(big->g.resolution_m);
    traj[0].x = FGS_TO_DOUBLE(big->g.origin_x) + 200.5 * res;
    traj[1].x = FGS_TO_DOUBLE(big->g.origin_x) + 2800.5 * res;
    traj[0].y = traj[1].y = FGS_TO_DOUBLE(big->g.origin_y) + 500.5 * res;
}

static void test_png_of_a_big_map_is_bounded_and_keeps_walls_and_trajectory(void **state)
{
    fixture *f = *state;
    static const uint32_t bounds[] = {FGS_EXPORT_PNG_MAX_PIXELS, 50000};
    big_grid big;
    fgs_export_point traj[2];
    fgs_export_config cfg;
    fgs_export_box b;
    char err[256];
    size_t k;
    big_world(&big, traj);
    fgs_export_config_default(&cfg);
    assert_int_equal(cfg.png_max_pixels, FGS_EXPORT_PNG_MAX_PIXELS);
    assert_int_equal(fgs_export_crop(&big.g, 0, &b), FGS_OK);
    assert_int_equal(b.max_x - b.min_x + 1, 3000);
    assert_int_equal(b.max_y - b.min_y + 1, 2000);
    for (k = 0; k < sizeof bounds / sizeof bounds[0]; k++) {
        size_t n;
        uint8_t *png, *img;
        int w, h, comp, sf, col, black = 0, path = 0, row_wall, row_free, row_path;
        cfg.png_max_pixels = bounds[k];
        sf = fgs_export_png_scale(&b, bounds[k], NULL, NULL);
        assert_int_equal(sf, k == 0 ? 2 : 11); /* 6 Mpx: 2 cells a pixel; 50 kpx: 11 */
        assert_int_equal(fgs_export_png(&big.g, &b, &cfg, traj, 2, path_in(f, "big.png"), err, sizeof err), FGS_OK);
        png = slurp(path_in(f, "big.png"), &n);
        img = stbi_load_from_memory(png, (int)n, &w, &h, &comp, 3);
        assert_non_null(img);
        assert_int_equal(w, (3000 + sf - 1) / sf);
        assert_int_equal(h, (2000 + sf - 1) / sf);
        assert_true((size_t)w * (size_t)h <= bounds[k]);
        /* pixel row r covers cell rows 1999 - r f down to 1999 - r f - f + 1 */
        row_wall = (1999 - 1000) / sf;
        row_free = (1999 - 999) / sf;
        row_path = (1999 - 500) / sf;
        for (col = 0; col < w; col++) {
            const uint8_t *p = img + 3 * ((size_t)row_wall * (size_t)w + (size_t)col);
            const uint8_t *q = img + 3 * ((size_t)row_path * (size_t)w + (size_t)col);
            bool in_wall = col >= 100 / sf && col <= 2900 / sf;
            /* the one-cell wall survives the shrinking in every pixel it touches */
            assert_int_equal(p[0], in_wall ? FGS_EXPORT_OCCUPIED : FGS_EXPORT_UNKNOWN);
            black += p[0] == FGS_EXPORT_OCCUPIED;
            path += q[0] == cfg.path_rgb[0] && q[1] == cfg.path_rgb[1] && q[2] == cfg.path_rgb[2];
        }
        assert_int_equal(black, 2900 / sf - 100 / sf + 1);
        if (row_free != row_wall) { /* the free side, where it has its own pixel row */
            const uint8_t *p = img + 3 * ((size_t)row_free * (size_t)w + (size_t)(1500 / sf));
            assert_int_equal(p[0], FGS_EXPORT_FREE);
        }
        /* the trajectory is drawn at the picture's scale: ix 200..2800, less
         * the start marker's columns */
        assert_true(path >= 2800 / sf - 200 / sf + 1 - 3);
        {
            const uint8_t *p = img + 3 * ((size_t)row_path * (size_t)w + (size_t)(200 / sf)); /* start marker */
            assert_int_equal(p[0], cfg.start_rgb[0]);
            assert_int_equal(p[1], cfg.start_rgb[1]);
        }
        stbi_image_free(img);
        free(png);
    }
    cfg.png_max_pixels = 0;
    assert_int_equal(fgs_export_png(&big.g, &b, &cfg, traj, 2, path_in(f, "bad.png"), err, sizeof err), FGS_ERR_ARG);
    cfg.png_max_pixels = FGS_EXPORT_PNG_LIMIT + 1u;
    assert_int_equal(fgs_export_png(&big.g, &b, &cfg, traj, 2, path_in(f, "bad.png"), err, sizeof err), FGS_ERR_ARG);
    assert_int_equal(access(path_in(f, "bad.png"), F_OK), -1);
    free(big.mem);
}

/* Exporting a 5000 x 5000 cell box (MIT Killian Court's size) takes a bounded
 * amount of memory: measured as the peak resident set of a child process
 * that does nothing else. The whole-plane export took 175 MB here (a grey
 * plane, an RGB copy and stb's filtered copy); now one PGM row and a 2 Mpx
 * picture, ~12 MB. The bound leaves room for a sanitizer's or an emulator's
 * own memory. */
#define EXPORT_RSS_BOUND_KB (64L * 1024L)

static void test_export_of_a_killian_sized_map_stays_in_bounded_memory(void **state)
{
    fixture *f = *state;
    struct rusage ru;
    int status = -1;
    size_t n;
    pid_t child = fork();
    assert_true(child >= 0);
    if (child == 0) {
        big_grid big;
        size_t bytes = fgs_grid_tiled_bytes_needed(5000, 5000, 16);
        fgs_pose origin = {0, 0, 0};
        fgs_export_point traj[2] = {{1.0, 1.0}, {240.0, 240.0}};
        char err[256];
        big.mem = calloc(1, bytes);
        if (big.mem == NULL ||
            fgs_grid_init_tiled_zeroed(&big.g, big.mem, bytes, 5000, 5000, 16, FGS_R(0.05), &origin) != FGS_OK ||
            fgs_grid_set(&big.g, 0, 0, 15) != FGS_OK || fgs_grid_set(&big.g, 4999, 4999, 15) != FGS_OK) {
            _exit(2);
        }
        _exit(fgs_export_map(&big.g, NULL, f->dir, "k", traj, 2, err, sizeof err) == FGS_OK ? 0 : 1);
    }
    assert_int_equal(waitpid(child, &status, 0), child);
    assert_true(WIFEXITED(status));
    assert_int_equal(WEXITSTATUS(status), 0);
    assert_int_equal(getrusage(RUSAGE_CHILDREN, &ru), 0);
    assert_true(ru.ru_maxrss > 0);
    assert_true(ru.ru_maxrss < EXPORT_RSS_BOUND_KB);
    free(slurp(path_in(f, "k.pgm"), &n));
    assert_true(n > (size_t)5000 * 5000); /* the PGM is full resolution */
    assert_int_equal(access(path_in(f, "k.png"), R_OK), 0);
    assert_int_equal(access(path_in(f, "k.yaml"), R_OK), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_crop_is_the_seen_box_plus_margin_clipped_to_the_map, setup, teardown),
        cmocka_unit_test_setup_teardown(test_pgm_has_p5_header_and_flipped_rows_with_ros_values, setup, teardown),
        cmocka_unit_test_setup_teardown(test_yaml_names_image_resolution_and_lower_left_origin, setup, teardown),
        cmocka_unit_test_setup_teardown(test_png_has_signature_map_greys_and_the_trajectory_in_colour, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_export_map_writes_three_files_and_no_temporaries, setup, teardown),
        cmocka_unit_test_setup_teardown(test_atomic_file_replaces_on_commit_and_keeps_old_on_abort, setup, teardown),
        cmocka_unit_test_setup_teardown(test_unwritable_directory_is_io_error_with_message, setup, teardown),
        cmocka_unit_test_setup_teardown(test_streamed_pgm_is_byte_identical_to_the_full_plane_render, setup, teardown),
        cmocka_unit_test(test_png_scale_is_the_smallest_factor_that_fits),
        cmocka_unit_test_setup_teardown(test_png_of_a_big_map_is_bounded_and_keeps_walls_and_trajectory, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_export_of_a_killian_sized_map_stays_in_bounded_memory, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

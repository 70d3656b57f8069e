/* Map export: crop box, row flip, pixel values, YAML, PNG, atomic writes. */
#include <dirent.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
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
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

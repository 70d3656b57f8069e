/* Map export: crop, grey rendering, PGM/YAML/PNG writers, atomic files. */
#include "export.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <stb/stb_image_write.h>

static fgs_result report(char *err, size_t errlen, fgs_result code, const char *fmt, ...)
{
    if (err != NULL && errlen > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return code;
}

void fgs_export_config_default(fgs_export_config *cfg)
{
    static const fgs_export_config d = {10, {220, 20, 20}, {20, 170, 20}, FGS_EXPORT_PNG_MAX_PIXELS};
    *cfg = d;
}

void fgs_export_tum_pose(FILE *f, double t, double x, double y, double theta_rad)
{
    fprintf(f, "%.6f %.6f %.6f 0 0 0 %.9f %.9f\n", t, x, y, sin(0.5 * theta_rad), cos(0.5 * theta_rad));
}

/* ---- atomic files ----------------------------------------------------------- */
static char *dup_string(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d != NULL) {
        memcpy(d, s, n);
    }
    return d;
}

static void file_release(fgs_export_file *file)
{
    free(file->path);
    free(file->tmp);
    file->path = NULL;
    file->tmp = NULL;
    file->f = NULL;
}

fgs_result fgs_export_file_open(fgs_export_file *file, const char *path, char *err, size_t errlen)
{
    static unsigned serial;
    size_t n;
    int fd = -1, attempt;
    if (file == NULL || path == NULL || path[0] == '\0') {
        return report(err, errlen, FGS_ERR_ARG, "no output path");
    }
    file->f = NULL;
    file->path = dup_string(path);
    n = strlen(path) + 48;
    file->tmp = malloc(n);
    if (file->path == NULL || file->tmp == NULL) {
        file_release(file);
        return report(err, errlen, FGS_ERR_FULL, "%s: out of memory", path);
    }
    /* O_EXCL: never reuse a name another writer holds; the creation mode
     * honours the umask, unlike mkstemp's 0600 */
    for (attempt = 0; attempt < 100 && fd < 0; attempt++) {
        snprintf(file->tmp, n, "%s.tmp.%ld.%u", path, (long)getpid(), serial++);
        fd = open(file->tmp, O_WRONLY | O_CREAT | O_EXCL, 0666);
        if (fd < 0 && errno != EEXIST) {
            break;
        }
    }
    if (fd < 0) {
        fgs_result e = report(err, errlen, FGS_ERR_IO, "%s: %s", file->tmp, strerror(errno));
        file_release(file);
        return e;
    }
    file->f = fdopen(fd, "wb");
    if (file->f == NULL) {
        fgs_result e = report(err, errlen, FGS_ERR_IO, "%s: %s", file->tmp, strerror(errno));
        close(fd);
        remove(file->tmp);
        file_release(file);
        return e;
    }
    return FGS_OK;
}

fgs_result fgs_export_file_commit(fgs_export_file *file, char *err, size_t errlen)
{
    fgs_result e = FGS_OK;
    bool bad;
    if (file == NULL || file->f == NULL) {
        return report(err, errlen, FGS_ERR_ARG, "file not open");
    }
    bad = ferror(file->f) != 0;
    if (fclose(file->f) != 0 || bad) {
        e = report(err, errlen, FGS_ERR_IO, "%s: write failed: %s", file->tmp, bad ? "stream error" : strerror(errno));
    } else if (rename(file->tmp, file->path) != 0) {
        e = report(err, errlen, FGS_ERR_IO, "%s: rename failed: %s", file->path, strerror(errno));
    }
    if (e != FGS_OK) {
        remove(file->tmp);
    }
    file_release(file);
    return e;
}

void fgs_export_file_abort(fgs_export_file *file)
{
    if (file == NULL || file->f == NULL) {
        return;
    }
    fclose(file->f);
    remove(file->tmp);
    file_release(file);
}

/* ---- crop and render --------------------------------------------------------- */
static bool box_ok(const fgs_grid *g, const fgs_export_box *b)
{
    return b->min_x >= 0 && b->min_y >= 0 && b->max_x < g->width && b->max_y < g->height && b->min_x <= b->max_x &&
           b->min_y <= b->max_y;
}

static size_t box_w(const fgs_export_box *b) { return (size_t)(b->max_x - b->min_x + 1); }
static size_t box_h(const fgs_export_box *b) { return (size_t)(b->max_y - b->min_y + 1); }

static int32_t clamp32(int64_t v, int32_t lo, int32_t hi) { return (int32_t)(v < lo ? lo : v > hi ? hi : v); }

fgs_result fgs_export_crop(const fgs_grid *g, int32_t margin, fgs_export_box *out)
{
    int64_t x0, y0, x1, y1;
    if (g == NULL || out == NULL || margin < 0 || g->width <= 0 || g->height <= 0) {
        return FGS_ERR_ARG;
    }
    if (g->seen_min_x > g->seen_max_x || g->seen_min_y > g->seen_max_y) {
        x0 = x1 = g->width / 2;
        y0 = y1 = g->height / 2;
    } else {
        x0 = g->seen_min_x;
        y0 = g->seen_min_y;
        x1 = g->seen_max_x;
        y1 = g->seen_max_y;
    }
    out->min_x = clamp32(x0 - margin, 0, g->width - 1);
    out->min_y = clamp32(y0 - margin, 0, g->height - 1);
    out->max_x = clamp32(x1 + margin, 0, g->width - 1);
    out->max_y = clamp32(y1 + margin, 0, g->height - 1);
    return FGS_OK;
}

/* Grey value of a cell state. */
static uint8_t grey(fgs_cell_state s)
{
    static const uint8_t value[3] = {FGS_EXPORT_UNKNOWN, FGS_EXPORT_FREE, FGS_EXPORT_OCCUPIED};
    return value[(unsigned)s < 3u ? (unsigned)s : 0u];
}

fgs_result fgs_export_render_row(const fgs_grid *g, const fgs_export_box *box, int32_t iy, uint8_t *gray)
{
    int32_t ix;
    if (g == NULL || box == NULL || gray == NULL || !box_ok(g, box) || iy < box->min_y || iy > box->max_y) {
        return FGS_ERR_ARG;
    }
    for (ix = box->min_x; ix <= box->max_x; ix++) {
        *gray++ = grey(fgs_grid_state(g, ix, iy));
    }
    return FGS_OK;
}

fgs_result fgs_export_render(const fgs_grid *g, const fgs_export_box *box, uint8_t *gray, size_t bytes)
{
    size_t w, row = 0;
    int32_t iy;
    if (g == NULL || box == NULL || gray == NULL || !box_ok(g, box)) {
        return FGS_ERR_ARG;
    }
    w = box_w(box);
    if (bytes < w * box_h(box)) {
        return FGS_ERR_SIZE;
    }
    for (iy = box->max_y; iy >= box->min_y; iy--, row++) {
        fgs_export_render_row(g, box, iy, gray + row * w);
    }
    return FGS_OK;
}

int32_t fgs_export_png_scale(const fgs_export_box *box, uint32_t max_pixels, size_t *png_w, size_t *png_h)
{
    size_t w, h, f;
    if (box == NULL || max_pixels == 0 || box->min_x > box->max_x || box->min_y > box->max_y) {
        return 0;
    }
    w = box_w(box);
    h = box_h(box);
    /* start from the area ratio's square root (never past the answer) and
     * step up: a few steps, ceil() rounding up each side */
    f = (size_t)floor(sqrt((double)w * (double)h / (double)max_pixels));
    f = f < 1 ? 1 : f;
    while (((w + f - 1) / f) * ((h + f - 1) / f) > max_pixels) {
        f++;
    }
    if (png_w != NULL) {
        *png_w = (w + f - 1) / f;
    }
    if (png_h != NULL) {
        *png_h = (h + f - 1) / f;
    }
    return (int32_t)f;
}

/* ---- writers ------------------------------------------------------------------ */
fgs_result fgs_export_pgm(const fgs_grid *g, const fgs_export_box *box, const char *path, char *err, size_t errlen)
{
    fgs_export_file file;
    uint8_t *row;
    size_t w;
    int32_t iy;
    fgs_result e;
    if (g == NULL || box == NULL || !box_ok(g, box)) {
        return report(err, errlen, FGS_ERR_ARG, "export: bad grid or crop box");
    }
    w = box_w(box);
    if ((row = malloc(w)) == NULL) {
        return report(err, errlen, FGS_ERR_FULL, "export: out of memory for a %lu-pixel row", (unsigned long)w);
    }
    if ((e = fgs_export_file_open(&file, path, err, errlen)) == FGS_OK) {
        /* top row first: the largest y (a failed write shows in the stream's
         * error flag, which the commit checks) */
        fprintf(file.f, "P5\n# fgslam map, resolution %g m\n%lu %lu\n255\n", FGS_TO_DOUBLE(g->resolution_m),
                (unsigned long)w, (unsigned long)box_h(box));
        for (iy = box->max_y; iy >= box->min_y && !ferror(file.f); iy--) {
            fgs_export_render_row(g, box, iy, row);
            fwrite(row, 1, w, file.f);
        }
        e = fgs_export_file_commit(&file, err, errlen);
    }
    free(row);
    return e;
}

fgs_result fgs_export_yaml(const fgs_grid *g, const fgs_export_box *box, const char *image, const char *path,
                           char *err, size_t errlen)
{
    fgs_export_file file;
    double res, ox, oy;
    fgs_result e;
    if (g == NULL || box == NULL || image == NULL || !box_ok(g, box)) {
        return report(err, errlen, FGS_ERR_ARG, "export: bad grid, crop box or image name");
    }
    res = FGS_TO_DOUBLE(g->resolution_m);
    ox = FGS_TO_DOUBLE(g->origin_x) + box->min_x * res;
    oy = FGS_TO_DOUBLE(g->origin_y) + box->min_y * res;
    if ((e = fgs_export_file_open(&file, path, err, errlen)) != FGS_OK) {
        return e;
    }
    fprintf(file.f,
            "image: %s\nresolution: %.6g\norigin: [%.6f, %.6f, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n"
            "free_thresh: 0.196\n",
            image, res, ox, oy);
    return fgs_export_file_commit(&file, err, errlen);
}

/* Picture pixel of a world point, as doubles (column, row from the top),
 * f cells a pixel. */
static void to_pixel(const fgs_grid *g, const fgs_export_box *box, int32_t f, const fgs_export_point *p, double *col,
                     double *row)
{
    double res = FGS_TO_DOUBLE(g->resolution_m);
    double fx = (p->x - FGS_TO_DOUBLE(g->origin_x)) / res - box->min_x;
    double fy = (p->y - FGS_TO_DOUBLE(g->origin_y)) / res - box->min_y;
    *col = fx / f;
    *row = ((double)box_h(box) - fy) / f;
}

/* Liang-Barsky: clip the segment to [0,w) x [0,h); false if nothing is left. */
static bool clip(double *x0, double *y0, double *x1, double *y1, double w, double h)
{
    double t0 = 0.0, t1 = 1.0, dx = *x1 - *x0, dy = *y1 - *y0;
    double p[4], q[4];
    int i;
    p[0] = -dx; q[0] = *x0;
    p[1] = dx;  q[1] = w - 1e-9 - *x0;
    p[2] = -dy; q[2] = *y0;
    p[3] = dy;  q[3] = h - 1e-9 - *y0;
    for (i = 0; i < 4; i++) {
        if (p[i] == 0.0) {
            if (q[i] < 0.0) {
                return false;
            }
        } else {
            double t = q[i] / p[i];
            if (p[i] < 0.0) {
                if (t > t1) return false;
                if (t > t0) t0 = t;
            } else {
                if (t < t0) return false;
                if (t < t1) t1 = t;
            }
        }
    }
    *x1 = *x0 + t1 * dx;
    *y1 = *y0 + t1 * dy;
    *x0 = *x0 + t0 * dx;
    *y0 = *y0 + t0 * dy;
    return true;
}

static void put(uint8_t *rgb, size_t w, size_t h, long x, long y, const uint8_t c[3])
{
    if (x >= 0 && y >= 0 && (size_t)x < w && (size_t)y < h) {
        uint8_t *p = rgb + 3 * ((size_t)y * w + (size_t)x);
        p[0] = c[0];
        p[1] = c[1];
        p[2] = c[2];
    }
}

static void draw_segment(uint8_t *rgb, size_t w, size_t h, double x0, double y0, double x1, double y1,
                         const uint8_t c[3])
{
    long ax, ay, bx, by, dx, dy, sx, sy, e;
    if (!(isfinite(x0) && isfinite(y0) && isfinite(x1) && isfinite(y1)) ||
        !clip(&x0, &y0, &x1, &y1, (double)w, (double)h)) {
        return;
    }
    ax = (long)floor(x0); ay = (long)floor(y0);
    bx = (long)floor(x1); by = (long)floor(y1);
    dx = labs(bx - ax); dy = -labs(by - ay);
    sx = ax < bx ? 1 : -1; sy = ay < by ? 1 : -1;
    e = dx + dy;
    for (;;) { /* Bresenham: at most w + h steps after clipping */
        long e2 = 2 * e;
        put(rgb, w, h, ax, ay, c);
        if (ax == bx && ay == by) {
            break;
        }
        if (e2 >= dy) { e += dy; ax += sx; }
        if (e2 <= dx) { e += dx; ay += sy; }
    }
}

typedef struct png_sink {
    FILE *f;
    bool failed;
} png_sink;

static void png_write(void *ctx, void *data, int size)
{
    png_sink *s = ctx;
    if (size > 0 && fwrite(data, 1, (size_t)size, s->f) != (size_t)size) {
        s->failed = true;
    }
}

/* The box at f cells a pixel into rgb (pw x ph pixels, 3 bytes each): per
 * pixel the highest cell state of its block (occupied > free > unknown),
 * top row = max y. */
static void render_scaled(const fgs_grid *g, const fgs_export_box *box, int32_t f, uint8_t *rgb, size_t pw, size_t ph)
{
    size_t r, c;
    for (r = 0; r < ph; r++) {
        uint8_t *line = rgb + 3 * pw * r;
        int32_t top = box->max_y - (int32_t)r * f, iy, ix;
        int32_t bottom = top - f + 1 < box->min_y ? box->min_y : top - f + 1;
        memset(line, FGS_CELL_UNKNOWN, pw); /* states first, in the row's first pw bytes */
        for (iy = top; iy >= bottom; iy--) {
            for (c = 0, ix = box->min_x; ix <= box->max_x; c++) {
                int32_t end = ix + f - 1 > box->max_x ? box->max_x : ix + f - 1;
                uint8_t s = line[c];
                for (; ix <= end; ix++) {
                    uint8_t t = (uint8_t)fgs_grid_state(g, ix, iy);
                    s = t > s ? t : s;
                }
                line[c] = s;
            }
        }
        for (c = pw; c-- > 0;) { /* back to front: pixel c's bytes start at 3c >= c */
            uint8_t v = grey((fgs_cell_state)line[c]);
            line[3 * c] = line[3 * c + 1] = line[3 * c + 2] = v;
        }
    }
}

/* Picture of the box bounded by cfg->png_max_pixels, trajectory and start
 * marker on top, PNG through a write-then-rename file. */
static fgs_result write_png(const fgs_grid *g, const fgs_export_box *box, const fgs_export_config *cfg,
                            const fgs_export_point *traj, size_t n, const char *path, char *err, size_t errlen)
{
    fgs_export_file file;
    uint8_t *rgb;
    size_t w, h, i;
    int32_t f;
    fgs_result e;
    if (cfg->png_max_pixels > FGS_EXPORT_PNG_LIMIT ||
        (f = fgs_export_png_scale(box, cfg->png_max_pixels, &w, &h)) == 0) {
        return report(err, errlen, FGS_ERR_ARG, "%s: PNG pixel bound %lu not in 1..%lu", path,
                      (unsigned long)cfg->png_max_pixels, (unsigned long)FGS_EXPORT_PNG_LIMIT);
    }
    rgb = malloc(3 * w * h);
    if (rgb == NULL) {
        return report(err, errlen, FGS_ERR_FULL, "export: out of memory for the PNG");
    }
    render_scaled(g, box, f, rgb, w, h);
    for (i = 0; i + 1 < n; i++) {
        double c0, r0, c1, r1;
        to_pixel(g, box, f, &traj[i], &c0, &r0);
        to_pixel(g, box, f, &traj[i + 1], &c1, &r1);
        draw_segment(rgb, w, h, c0, r0, c1, r1, cfg->path_rgb);
    }
    if (n > 0) {
        double c, r;
        long dx, dy;
        to_pixel(g, box, f, &traj[0], &c, &r);
        if (isfinite(c) && isfinite(r) && fabs(c) < 1e9 && fabs(r) < 1e9) {
            for (dy = -2; dy <= 2; dy++) {
                for (dx = -2; dx <= 2; dx++) {
                    put(rgb, w, h, (long)floor(c) + dx, (long)floor(r) + dy, cfg->start_rgb);
                }
            }
        }
    }
    if ((e = fgs_export_file_open(&file, path, err, errlen)) == FGS_OK) {
        png_sink sink;
        int ok, filter = stbi_write_force_png_filter, level = stbi_write_png_compression_level;
        sink.f = file.f;
        sink.failed = false;
        /* no per-row filter search and light compression: 3x faster than
         * stb's defaults on a map, and the file is no larger (flat areas) */
        stbi_write_force_png_filter = 0;
        stbi_write_png_compression_level = 2;
        ok = stbi_write_png_to_func(png_write, &sink, (int)w, (int)h, 3, rgb, (int)(3 * w));
        stbi_write_force_png_filter = filter;
        stbi_write_png_compression_level = level;
        if (!ok || sink.failed) {
            fgs_export_file_abort(&file);
            e = report(err, errlen, FGS_ERR_IO, "%s: PNG encoding or write failed", path);
        } else {
            e = fgs_export_file_commit(&file, err, errlen);
        }
    }
    free(rgb);
    return e;
}

fgs_result fgs_export_png(const fgs_grid *g, const fgs_export_box *box, const fgs_export_config *cfg,
                          const fgs_export_point *traj, size_t n, const char *path, char *err, size_t errlen)
{
    fgs_export_config defaults;
    if (g == NULL || box == NULL || !box_ok(g, box)) {
        return report(err, errlen, FGS_ERR_ARG, "export: bad grid or crop box");
    }
    if (traj == NULL && n > 0) {
        return report(err, errlen, FGS_ERR_ARG, "export: trajectory missing");
    }
    if (cfg == NULL) {
        fgs_export_config_default(&defaults);
        cfg = &defaults;
    }
    return write_png(g, box, cfg, traj, n, path, err, errlen);
}

fgs_result fgs_export_map(const fgs_grid *g, const fgs_export_config *cfg, const char *dir, const char *base,
                          const fgs_export_point *traj, size_t n, char *err, size_t errlen)
{
    fgs_export_config defaults;
    fgs_export_box box;
    char *path, image[256];
    size_t len;
    fgs_result e;
    if (g == NULL || dir == NULL || base == NULL || (traj == NULL && n > 0)) {
        return report(err, errlen, FGS_ERR_ARG, "export: NULL argument");
    }
    if (cfg == NULL) {
        fgs_export_config_default(&defaults);
        cfg = &defaults;
    }
    if ((e = fgs_export_crop(g, cfg->margin_cells, &box)) != FGS_OK) {
        return report(err, errlen, e, "export: bad grid or margin");
    }
    if (snprintf(image, sizeof image, "%s.pgm", base) >= (int)sizeof image) {
        return report(err, errlen, FGS_ERR_ARG, "export: base name too long");
    }
    len = strlen(dir) + strlen(base) + 8;
    path = malloc(len);
    if (path == NULL) {
        return report(err, errlen, FGS_ERR_FULL, "export: out of memory");
    }
    snprintf(path, len, "%s/%s", dir, image);
    e = fgs_export_pgm(g, &box, path, err, errlen);
    if (e == FGS_OK) {
        snprintf(path, len, "%s/%s.yaml", dir, base);
        e = fgs_export_yaml(g, &box, image, path, err, errlen);
    }
    if (e == FGS_OK) {
        snprintf(path, len, "%s/%s.png", dir, base);
        e = fgs_export_png(g, &box, cfg, traj, n, path, err, errlen);
    }
    free(path);
    return e;
}

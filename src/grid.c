/* Bit-packed occupancy grid and its incrementally maintained likelihood field. */
#include "fgslam/grid.h"

#define R FGS_GRID_FIELD_RADIUS
#define KW (2 * R + 1)


/* kernel[d2] = 255 exp(-d2 / (2 sigma^2)), d2 in (1/8 cell)^2, 0 beyond
 * the radius. exp(-u) as (1 - u/256)^256: no libm, error < 0.5 of a count
 * for u <= 8 (the radius' reach). */
static void kernel_init(fgs_grid *g)
{
    int32_t d2;
    const int32_t two_s2 = 2 * FGS_GRID_FIELD_SIGMA_8TH * FGS_GRID_FIELD_SIGMA_8TH;
    const int32_t r2 = (8 * R) * (8 * R) + 64; /* a little past R, as a disc */
    for (d2 = 0; d2 < FGS_GRID_KERNEL_TABLE; d2++) {
        /* Q24 fixed point: v = 1 - u/256 with u = d2 / two_s2 */
        int64_t v = ((int64_t)1 << 24) - (((int64_t)d2 << 24) / ((int64_t)two_s2 * 256));
        int k;
        if (d2 > r2 || v <= 0) {
            g->kernel[d2] = 0;
            continue;
        }
        for (k = 0; k < 8; k++) {
            v = (v * v) >> 24; /* 2^8 = 256 squarings' worth */
        }
        g->kernel[d2] = (uint8_t)((v * 255 + ((int64_t)1 << 23)) >> 24);
    }
}

static uint8_t kernel_at(const fgs_grid *g, int32_t dx8, int32_t dy8)
{
    int32_t d2 = dx8 * dx8 + dy8 * dy8;
    return d2 < FGS_GRID_KERNEL_TABLE ? g->kernel[d2] : 0;
}

static bool inside(const fgs_grid *g, int32_t ix, int32_t iy)
{
    return ix >= 0 && iy >= 0 && ix < g->width && iy < g->height;
}

static uint8_t nib_get(const fgs_grid *g, size_t idx)
{
    return (uint8_t)((g->cells[idx >> 1] >> ((idx & 1u) * 4u)) & 0x0Fu);
}

static void nib_put(fgs_grid *g, size_t idx, uint8_t v)
{
    unsigned shift = (unsigned)(idx & 1u) * 4u;
    uint8_t *b = &g->cells[idx >> 1];
    *b = (uint8_t)((*b & ~(0x0Fu << shift)) | ((unsigned)v << shift));
}

static size_t coarse_cells(int32_t width, int32_t height)
{
    return (size_t)((width + FGS_GRID_COARSE - 1) / FGS_GRID_COARSE) *
           (size_t)((height + FGS_GRID_COARSE - 1) / FGS_GRID_COARSE);
}

size_t fgs_grid_bytes_needed(int32_t width, int32_t height)
{
    size_t n;
    if (width <= 0 || height <= 0 || width > FGS_GRID_MAX_SIDE || height > FGS_GRID_MAX_SIDE) {
        return 0;
    }
    n = (size_t)width * (size_t)height;
    return (n + 1u) / 2u + n + 2u * coarse_cells(width, height);
}

static void forget_seen(fgs_grid *g)
{
    g->seen_min_x = g->width;
    g->seen_min_y = g->height;
    g->seen_max_x = -1;
    g->seen_max_y = -1;
    g->occupied = 0;
}

/* Every byte of the grid: for a buffer of unknown content. */
static void clear_all(fgs_grid *g)
{
    size_t n = (size_t)g->width * (size_t)g->height, i;
    for (i = 0; i < (n + 1u) / 2u; i++) {
        g->cells[i] = 0;
    }
    for (i = 0; i < n; i++) {
        g->field[i] = 0;
    }
    n = (size_t)g->coarse_width * (size_t)g->coarse_height;
    for (i = 0; i < n; i++) {
        g->coarse_count[i] = 0;
        g->coarse_field[i] = 0;
    }
    forget_seen(g);
}

static int32_t clamp_cell(int32_t i, int32_t n)
{
    return i < 0 ? 0 : (i >= n ? n - 1 : i);
}

/* Only what was written can be non-zero: the seen box, the field's radius
 * around it and the coarse field's around that. A map rebuilt after a loop
 * closure clears the part the robot has mapped, not the whole buffer (whose
 * untouched pages stay untouched). */
void fgs_grid_clear(fgs_grid *g)
{
    int32_t x0, x1, y0, y1, y, cw = g->coarse_width;
    if (g->seen_max_x < g->seen_min_x || g->seen_max_y < g->seen_min_y) {
        forget_seen(g);
        return;
    }
    x0 = clamp_cell(g->seen_min_x - R, g->width);
    x1 = clamp_cell(g->seen_max_x + R, g->width);
    y0 = clamp_cell(g->seen_min_y - R, g->height);
    y1 = clamp_cell(g->seen_max_y + R, g->height);
    for (y = y0; y <= y1; y++) {
        size_t row = (size_t)y * (size_t)g->width, i;
        for (i = (row + (size_t)x0) / 2u; i <= (row + (size_t)x1) / 2u; i++) {
            g->cells[i] = 0; /* a whole byte: a neighbour nibble outside the box is 0 already */
        }
        for (i = row + (size_t)x0; i <= row + (size_t)x1; i++) {
            g->field[i] = 0;
        }
    }
    x0 = clamp_cell(g->seen_min_x / FGS_GRID_COARSE - R, cw);
    x1 = clamp_cell(g->seen_max_x / FGS_GRID_COARSE + R, cw);
    y0 = clamp_cell(g->seen_min_y / FGS_GRID_COARSE - R, g->coarse_height);
    y1 = clamp_cell(g->seen_max_y / FGS_GRID_COARSE + R, g->coarse_height);
    for (y = y0; y <= y1; y++) {
        size_t i;
        for (i = (size_t)y * (size_t)cw + (size_t)x0; i <= (size_t)y * (size_t)cw + (size_t)x1; i++) {
            g->coarse_count[i] = 0;
            g->coarse_field[i] = 0;
        }
    }
    forget_seen(g);
}

static fgs_result setup(fgs_grid *g, void *buf, size_t bytes, int32_t width, int32_t height,
                        fgs_real resolution_m, const fgs_pose *origin, bool zeroed)
{
    size_t need = fgs_grid_bytes_needed(width, height);
    if (g == NULL || buf == NULL || origin == NULL || need == 0 || fgs_is_bad(resolution_m) ||
        resolution_m < FGS_GRID_MIN_RESOLUTION || fgs_is_bad(origin->x) || fgs_is_bad(origin->y)) {
        return FGS_ERR_ARG;
    }
    if (bytes < need) {
        return FGS_ERR_SIZE;
    }
    g->cells = (uint8_t *)buf;
    g->field = g->cells + ((size_t)width * (size_t)height + 1u) / 2u;
    g->width = width;
    g->height = height;
    g->coarse_width = (width + FGS_GRID_COARSE - 1) / FGS_GRID_COARSE;
    g->coarse_height = (height + FGS_GRID_COARSE - 1) / FGS_GRID_COARSE;
    g->coarse_count = g->field + (size_t)width * (size_t)height;
    g->coarse_field = g->coarse_count + coarse_cells(width, height);
    g->resolution_m = resolution_m;
    g->origin_x = origin->x;
    g->origin_y = origin->y;
    kernel_init(g);
    if (zeroed) {
        forget_seen(g);
    } else {
        clear_all(g);
    }
    return FGS_OK;
}

fgs_result fgs_grid_init(fgs_grid *g, void *buf, size_t bytes, int32_t width, int32_t height,
                         fgs_real resolution_m, const fgs_pose *origin)
{
    return setup(g, buf, bytes, width, height, resolution_m, origin, false);
}

fgs_result fgs_grid_init_zeroed(fgs_grid *g, void *buf, size_t bytes, int32_t width, int32_t height,
                                fgs_real resolution_m, const fgs_pose *origin)
{
    return setup(g, buf, bytes, width, height, resolution_m, origin, true);
}

bool fgs_grid_world_to_cell(const fgs_grid *g, fgs_real x, fgs_real y, int32_t *ix, int32_t *iy)
{
    /* saturated: a point far off the map stays off it */
    *ix = FGS_TO_INT(fgs_div_sat(fgs_sub_sat(x, g->origin_x), g->resolution_m));
    *iy = FGS_TO_INT(fgs_div_sat(fgs_sub_sat(y, g->origin_y), g->resolution_m));
    return inside(g, *ix, *iy);
}

fgs_real fgs_grid_cell_coord(fgs_real v, fgs_real origin, fgs_real inv_cell)
{
    fgs_real c = fgs_mul_sat(fgs_sub_sat(v, origin), inv_cell);
    return c > FGS_I(FGS_GRID_MAX_SIDE - 1) ? FGS_I(FGS_GRID_MAX_SIDE - 1)
                                            : (c < -FGS_I(FGS_GRID_MAX_SIDE - 1) ? -FGS_I(FGS_GRID_MAX_SIDE - 1) : c);
}

void fgs_grid_cell_to_world(const fgs_grid *g, int32_t ix, int32_t iy, fgs_real *x, fgs_real *y)
{
    *x = g->origin_x + FGS_MUL(FGS_I(ix) + FGS_ONE / 2, g->resolution_m);
    *y = g->origin_y + FGS_MUL(FGS_I(iy) + FGS_ONE / 2, g->resolution_m);
}

uint8_t fgs_grid_get(const fgs_grid *g, int32_t ix, int32_t iy)
{
    if (!inside(g, ix, iy)) {
        return 0;
    }
    return nib_get(g, (size_t)iy * (size_t)g->width + (size_t)ix);
}

fgs_cell_state fgs_grid_state(const fgs_grid *g, int32_t ix, int32_t iy)
{
    uint8_t v = fgs_grid_get(g, ix, iy);
    if (v >= FGS_GRID_OCC_MIN) {
        return FGS_CELL_OCCUPIED;
    }
    if (v != 0 && v <= FGS_GRID_FREE_MAX) {
        return FGS_CELL_FREE;
    }
    return FGS_CELL_UNKNOWN;
}

uint8_t fgs_grid_field(const fgs_grid *g, int32_t ix, int32_t iy)
{
    if (!inside(g, ix, iy)) {
        return 0;
    }
    return g->field[(size_t)iy * (size_t)g->width + (size_t)ix];
}

/* Raise the field around an end point at eighth (qx, qy) of cell (cx, cy). */
static void field_stamp(fgs_grid *g, int32_t cx, int32_t cy, int32_t qx, int32_t qy)
{
    int32_t x0 = clamp_cell(cx - R, g->width), x1 = clamp_cell(cx + R, g->width);
    int32_t y0 = clamp_cell(cy - R, g->height), y1 = clamp_cell(cy + R, g->height);
    int32_t x, y;
    for (y = y0; y <= y1; y++) {
        uint8_t *row = &g->field[(size_t)y * (size_t)g->width];
        for (x = x0; x <= x1; x++) {
            uint8_t k = kernel_at(g, 8 * (x - cx) + 4 - qx, 8 * (y - cy) + 4 - qy);
            if (row[x] < k) {
                row[x] = k;
            }
        }
    }
}

/* The (2R + 1)^2 field cells around (cx, cy) that occupied cell (x, y)
 * reaches take its kernel where it beats what they hold. */
static void raise_reached(const fgs_grid *g, uint8_t best[KW][KW], int32_t x, int32_t y, int32_t cx, int32_t cy)
{
    int32_t ty0 = (y > cy ? y : cy) - R, ty1 = (y < cy ? y : cy) + R; /* within R of both */
    int32_t tx0 = (x > cx ? x : cx) - R, tx1 = (x < cx ? x : cx) + R;
    int32_t tx, ty;
    for (ty = ty0; ty <= ty1; ty++) {
        for (tx = tx0; tx <= tx1; tx++) {
            uint8_t k = kernel_at(g, 8 * (x - tx), 8 * (y - ty));
            uint8_t *b = &best[ty - cy + R][tx - cx + R];
            if (k > *b) {
                *b = k;
            }
        }
    }
}

/* Writes best[][] to the cells around (cx, cy) of a w x h field. */
static void store_reached(uint8_t *field, int32_t w, int32_t h, const uint8_t best[KW][KW], int32_t cx, int32_t cy)
{
    int32_t tx, ty;
    for (ty = cy - R; ty <= cy + R; ty++) {
        if (ty < 0 || ty >= h) {
            continue;
        }
        for (tx = cx - R; tx <= cx + R; tx++) {
            if (tx >= 0 && tx < w) {
                field[(size_t)ty * (size_t)w + (size_t)tx] = best[ty - cy + R][tx - cx + R];
            }
        }
    }
}

/* A cell stopped being occupied: recompute the field where it reached.
 * Each occupied cell within 2R raises the (2R + 1)^2 cells around the freed
 * one that it reaches: the same maximum as searching every field cell's own
 * neighbourhood, with each occupied cell read once. */
static void field_recompute(fgs_grid *g, int32_t cx, int32_t cy)
{
    uint8_t best[KW][KW] = {{0}};
    int32_t x, y;
    int32_t x0 = clamp_cell(cx - 2 * R, g->width), x1 = clamp_cell(cx + 2 * R, g->width);
    int32_t y0 = clamp_cell(cy - 2 * R, g->height), y1 = clamp_cell(cy + 2 * R, g->height);
    for (y = y0; y <= y1; y++) {
        for (x = x0; x <= x1; x++) {
            if (nib_get(g, (size_t)y * (size_t)g->width + (size_t)x) >= FGS_GRID_OCC_MIN) {
                raise_reached(g, best, x, y, cx, cy);
            }
        }
    }
    store_reached(g->field, g->width, g->height, (const uint8_t(*)[KW])best, cx, cy);
}

static void seen(fgs_grid *g, int32_t ix, int32_t iy)
{
    if (ix < g->seen_min_x) g->seen_min_x = ix;
    if (ix > g->seen_max_x) g->seen_max_x = ix;
    if (iy < g->seen_min_y) g->seen_min_y = iy;
    if (iy > g->seen_max_y) g->seen_max_y = iy;
}

/* Coarse cell (cx, cy) gained its first / lost its last occupied cell. */
static void coarse_stamp(fgs_grid *g, int32_t cx, int32_t cy)
{
    int32_t dx, dy;
    for (dy = -R; dy <= R; dy++) {
        int32_t y = cy + dy;
        if (y < 0 || y >= g->coarse_height) continue;
        for (dx = -R; dx <= R; dx++) {
            int32_t x = cx + dx;
            uint8_t k = kernel_at(g, 8 * dx, 8 * dy);
            uint8_t *f;
            if (x < 0 || x >= g->coarse_width || k == 0) continue;
            f = &g->coarse_field[(size_t)y * (size_t)g->coarse_width + (size_t)x];
            if (*f < k) *f = k;
        }
    }
}

/* As field_recompute, on the coarse field. */
static void coarse_recompute(fgs_grid *g, int32_t cx, int32_t cy)
{
    uint8_t best[KW][KW] = {{0}};
    int32_t x, y, cw = g->coarse_width, ch = g->coarse_height;
    int32_t x0 = clamp_cell(cx - 2 * R, cw), x1 = clamp_cell(cx + 2 * R, cw);
    int32_t y0 = clamp_cell(cy - 2 * R, ch), y1 = clamp_cell(cy + 2 * R, ch);
    for (y = y0; y <= y1; y++) {
        for (x = x0; x <= x1; x++) {
            if (g->coarse_count[(size_t)y * (size_t)cw + (size_t)x] != 0) {
                raise_reached(g, best, x, y, cx, cy);
            }
        }
    }
    store_reached(g->coarse_field, cw, ch, (const uint8_t(*)[KW])best, cx, cy);
}

/* Writes v and keeps field and occupied count consistent; no bbox update. */
static void cell_write(fgs_grid *g, int32_t ix, int32_t iy, size_t idx, uint8_t old, uint8_t v)
{
    nib_put(g, idx, v);
    if (old < FGS_GRID_OCC_MIN && v >= FGS_GRID_OCC_MIN) {
        int32_t cx = ix / FGS_GRID_COARSE, cy = iy / FGS_GRID_COARSE;
        uint8_t *c = &g->coarse_count[(size_t)cy * (size_t)g->coarse_width + (size_t)cx];
        g->occupied++;
        field_stamp(g, ix, iy, 4, 4);
        if ((*c)++ == 0) coarse_stamp(g, cx, cy);
    } else if (old >= FGS_GRID_OCC_MIN && v < FGS_GRID_OCC_MIN) {
        int32_t cx = ix / FGS_GRID_COARSE, cy = iy / FGS_GRID_COARSE;
        uint8_t *c = &g->coarse_count[(size_t)cy * (size_t)g->coarse_width + (size_t)cx];
        g->occupied--;
        field_recompute(g, ix, iy);
        if (--(*c) == 0) coarse_recompute(g, cx, cy);
    }
}

fgs_result fgs_grid_set(fgs_grid *g, int32_t ix, int32_t iy, uint8_t value)
{
    size_t idx;
    if (g == NULL || !inside(g, ix, iy) || value > 15) {
        return FGS_ERR_ARG;
    }
    idx = (size_t)iy * (size_t)g->width + (size_t)ix;
    cell_write(g, ix, iy, idx, nib_get(g, idx), value);
    if (value != 0) {
        seen(g, ix, iy);
    }
    return FGS_OK;
}

static void hit_idx(fgs_grid *g, int32_t ix, int32_t iy, size_t idx)
{
    uint8_t old = nib_get(g, idx);
    uint8_t v = old ? old : FGS_GRID_NEUTRAL;
    v = (uint8_t)(v + FGS_GRID_HIT > 15 ? 15 : v + FGS_GRID_HIT);
    if (v != old) {
        cell_write(g, ix, iy, idx, old, v);
    }
}

/* A laser end point at eighth (qx, qy) inside the cell: a hit, and the
 * field learns where in the cell the surface was. */
static void hit_at(fgs_grid *g, int32_t ix, int32_t iy, size_t idx, int32_t qx, int32_t qy)
{
    hit_idx(g, ix, iy, idx);
    if (nib_get(g, idx) >= FGS_GRID_OCC_MIN) {
        field_stamp(g, ix, iy, qx, qy);
    }
}

static void miss_idx(fgs_grid *g, int32_t ix, int32_t iy, size_t idx)
{
    uint8_t old = nib_get(g, idx);
    uint8_t v = old ? old : FGS_GRID_NEUTRAL;
    v = (uint8_t)(v <= 1 + FGS_GRID_MISS ? 1 : v - FGS_GRID_MISS);
    if (v != old) {
        cell_write(g, ix, iy, idx, old, v);
    }
}

void fgs_grid_hit(fgs_grid *g, int32_t ix, int32_t iy)
{
    if (inside(g, ix, iy)) {
        hit_idx(g, ix, iy, (size_t)iy * (size_t)g->width + (size_t)ix);
        seen(g, ix, iy);
    }
}

void fgs_grid_miss(fgs_grid *g, int32_t ix, int32_t iy)
{
    if (inside(g, ix, iy)) {
        miss_idx(g, ix, iy, (size_t)iy * (size_t)g->width + (size_t)ix);
        seen(g, ix, iy);
    }
}

/* Liang-Barsky: clips the segment (in cell units) to [0, w) x [0, h).
 * Returns false when nothing is left; *end_clipped when the far end moved. */
static bool clip(fgs_real w, fgs_real h, fgs_real *x0, fgs_real *y0, fgs_real *x1, fgs_real *y1,
                 bool *end_clipped)
{
    fgs_real t0 = 0, t1 = FGS_ONE;
    fgs_real dx = *x1 - *x0, dy = *y1 - *y0;
    fgs_real p[4], q[4];
    int i;
    /* keep a margin so truncation never reaches w or h */
    fgs_real hi_x = w - FGS_R(0.001), hi_y = h - FGS_R(0.001);
    p[0] = -dx; q[0] = *x0;
    p[1] = dx;  q[1] = hi_x - *x0;
    p[2] = -dy; q[2] = *y0;
    p[3] = dy;  q[3] = hi_y - *y0;
    for (i = 0; i < 4; i++) {
        if (p[i] == 0) {
            if (q[i] < 0) {
                return false;
            }
        } else {
            fgs_real t = fgs_div_sat(q[i], p[i]); /* |p| can be one LSB */
            if (p[i] < 0) {
                if (t > t1) return false;
                if (t > t0) t0 = t;
            } else {
                if (t < t0) return false;
                if (t < t1) t1 = t;
            }
        }
    }
    *end_clipped = t1 < FGS_ONE;
    {
        fgs_real nx0 = *x0 + FGS_MUL(t0, dx), ny0 = *y0 + FGS_MUL(t0, dy);
        *x1 = *x0 + FGS_MUL(t1, dx);
        *y1 = *y0 + FGS_MUL(t1, dy);
        *x0 = nx0;
        *y0 = ny0;
    }
    return true;
}

/* Bresenham from (x0,y0) to (x1,y1): misses on the way, a hit at the end
 * (when hit). The cell next to the end is left alone: at 5 cm a wall seen at
 * a grazing angle would otherwise be eroded by its own neighbours. */
static void trace(fgs_grid *g, int32_t x0, int32_t y0, int32_t x1, int32_t y1, bool hit, int32_t qx, int32_t qy)
{
    int32_t dx = x1 > x0 ? x1 - x0 : x0 - x1;
    int32_t dy = y1 > y0 ? y1 - y0 : y0 - y1;
    int32_t sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
    int32_t err = dx - dy;
    int32_t steps = dx > dy ? dx : dy;
    int32_t n;
    int32_t w = g->width;
    size_t idx = (size_t)y0 * (size_t)w + (size_t)x0;
    for (n = 0; n < steps - (hit ? 1 : 0); n++) {
        int32_t e2 = 2 * err;
        miss_idx(g, x0, y0, idx);
        if (e2 > -dy) {
            err -= dy;
            x0 += sx;
            idx = (size_t)((int64_t)idx + sx);
        }
        if (e2 < dx) {
            err += dx;
            y0 += sy;
            idx = (size_t)((int64_t)idx + (int64_t)sy * w);
        }
    }
    if (hit) {
        hit_at(g, x1, y1, (size_t)y1 * (size_t)w + (size_t)x1, qx, qy);
    }
}

static bool geometry_bad(const fgs_scan *scan) { return fgs_scan_check(scan) != FGS_OK; }

fgs_result fgs_grid_add_scan(fgs_grid *g, const fgs_pose *pose, const fgs_scan *scan,
                             fgs_grid_update_stats *stats)
{
    fgs_grid_update_stats st = {0, 0, 0};
    fgs_pose laser;
    fgs_real inv_res, lx, ly, c, s;
    fgs_real w, h;
    uint16_t i;
    if (g == NULL || pose == NULL || scan == NULL || geometry_bad(scan) ||
        fgs_is_bad(pose->x) || fgs_is_bad(pose->y) || fgs_is_bad(pose->theta)) {
        return FGS_ERR_ARG;
    }
    fgs_pose_compose(pose, &scan->mount, &laser);
    inv_res = FGS_DIV(FGS_ONE, g->resolution_m);
    lx = fgs_grid_cell_coord(laser.x, g->origin_x, inv_res);
    ly = fgs_grid_cell_coord(laser.y, g->origin_y, inv_res);
    w = FGS_I(g->width);
    h = FGS_I(g->height);
    for (i = 0; i < scan->count; i++) {
        fgs_real a, r, x0, y0, x1, y1;
        bool end_clipped = false;
        int32_t ix0, iy0, ix1, iy1;
        if (scan->range_mm[i] == FGS_RANGE_NONE) {
            st.beams_none++;
            continue;
        }
        a = laser.theta + scan->angle_min_rad + FGS_MUL(FGS_I(i), scan->angle_step_rad);
        c = fgs_cos(a);
        s = fgs_sin(a);
        r = FGS_MUL(FGS_MM(scan->range_mm[i]), inv_res); /* cells */
        x0 = lx;
        y0 = ly;
        x1 = lx + FGS_MUL(r, c);
        y1 = ly + FGS_MUL(r, s);
        if (!clip(w, h, &x0, &y0, &x1, &y1, &end_clipped)) {
            st.beams_clipped++;
            continue;
        }
        if (end_clipped || x0 != lx || y0 != ly) {
            st.beams_clipped++;
        }
        /* clipping leaves the ends inside up to rounding: clamp the cells */
        ix0 = clamp_cell(FGS_TO_INT(x0), g->width);
        iy0 = clamp_cell(FGS_TO_INT(y0), g->height);
        ix1 = clamp_cell(FGS_TO_INT(x1), g->width);
        iy1 = clamp_cell(FGS_TO_INT(y1), g->height);
        trace(g, ix0, iy0, ix1, iy1, !end_clipped, FGS_TO_INT(FGS_MUL(x1 - FGS_I(ix1), FGS_I(8))),
              FGS_TO_INT(FGS_MUL(y1 - FGS_I(iy1), FGS_I(8))));
        seen(g, ix0, iy0);
        seen(g, ix1, iy1);
        st.beams_used++;
    }
    if (stats != NULL) {
        *stats = st;
    }
    return FGS_OK;
}

fgs_result fgs_grid_add_hits(fgs_grid *g, const fgs_pose *pose, const fgs_scan *scan)
{
    fgs_pose laser;
    fgs_real inv_res, lx, ly;
    uint16_t i;
    if (g == NULL || pose == NULL || scan == NULL || geometry_bad(scan) || fgs_is_bad(pose->x) ||
        fgs_is_bad(pose->y) || fgs_is_bad(pose->theta)) {
        return FGS_ERR_ARG;
    }
    fgs_pose_compose(pose, &scan->mount, &laser);
    inv_res = FGS_DIV(FGS_ONE, g->resolution_m);
    lx = fgs_grid_cell_coord(laser.x, g->origin_x, inv_res);
    ly = fgs_grid_cell_coord(laser.y, g->origin_y, inv_res);
    for (i = 0; i < scan->count; i++) {
        fgs_real a, r, x, y;
        int32_t ix, iy;
        if (scan->range_mm[i] == FGS_RANGE_NONE) continue;
        a = laser.theta + scan->angle_min_rad + FGS_MUL(FGS_I(i), scan->angle_step_rad);
        r = FGS_MUL(FGS_MM(scan->range_mm[i]), inv_res);
        x = lx + FGS_MUL(r, fgs_cos(a));
        y = ly + FGS_MUL(r, fgs_sin(a));
        if (!(x >= 0 && y >= 0 && x < FGS_I(g->width) && y < FGS_I(g->height))) continue;
        ix = FGS_TO_INT(x);
        iy = FGS_TO_INT(y);
        hit_at(g, ix, iy, (size_t)iy * (size_t)g->width + (size_t)ix, FGS_TO_INT(FGS_MUL(x - FGS_I(ix), FGS_I(8))),
               FGS_TO_INT(FGS_MUL(y - FGS_I(iy), FGS_I(8))));
        seen(g, ix, iy);
    }
    return FGS_OK;
}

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

/* ---- tiles ---------------------------------------------------------------
 * A plane is one of a tile's byte arrays (field, coarse counts, coarse
 * field) at `shift` cells a tile side in its own units. Every read goes
 * through the directory (slot 0: the zero tile); every write asks for a slot
 * first (tile_w) and is dropped, counted, when none is left. */
#define TS FGS_GRID_TILE_SHIFT
#define TM (FGS_GRID_TILE - 1)
#define CS (FGS_GRID_TILE_SHIFT - FGS_GRID_COARSE_SHIFT)

typedef struct plane {
    size_t off;     /* offset inside a tile */
    int32_t shift;  /* log2 of the plane's cells a tile side */
    int32_t w, h;   /* the plane's extent */
} plane;

static plane plane_of(size_t off, int32_t shift, int32_t w, int32_t h)
{
    plane p;
    p.off = off;
    p.shift = shift;
    p.w = w;
    p.h = h;
    return p;
}

static plane fine_field(const fgs_grid *g) { return plane_of(FGS_GRID_TILE_FIELD, TS, g->width, g->height); }

static plane coarse_plane(const fgs_grid *g, size_t off)
{
    return plane_of(off, CS, g->coarse_width, g->coarse_height);
}

static size_t dir_at(const fgs_grid *g, int32_t tx, int32_t ty)
{
    return (size_t)ty * (size_t)g->tiles_x + (size_t)tx;
}

static uint8_t *slot_bytes(const fgs_grid *g, size_t slot) { return g->pool + slot * FGS_GRID_TILE_BYTES; }

/* The tile (tx, ty) to read: its slot or the zero tile. */
static const uint8_t *tile_r(const fgs_grid *g, int32_t tx, int32_t ty)
{
    return slot_bytes(g, g->dir[dir_at(g, tx, ty)]);
}

/* The tile (tx, ty) to write, given a slot if it has none (zeroed); NULL,
 * counted, when the pool is full. */
static uint8_t *tile_w(fgs_grid *g, int32_t tx, int32_t ty)
{
    uint16_t *d = &g->dir[dir_at(g, tx, ty)];
    uint8_t *t;
    size_t i;
    if (*d != 0) {
        return slot_bytes(g, *d);
    }
    if (g->tiles_used >= g->tiles) {
        g->tiles_full++;
        return NULL;
    }
    *d = (uint16_t)++g->tiles_used;
    t = slot_bytes(g, *d);
    for (i = 0; i < FGS_GRID_TILE_BYTES; i++) {
        t[i] = 0;
    }
    if (tx < g->tile_min_x) g->tile_min_x = tx;
    if (tx > g->tile_max_x) g->tile_max_x = tx;
    if (ty < g->tile_min_y) g->tile_min_y = ty;
    if (ty > g->tile_max_y) g->tile_max_y = ty;
    return t;
}

/* Index of plane cell (x, y) inside its tile. */
static size_t local_at(const plane *p, int32_t x, int32_t y)
{
    int32_t m = (1 << p->shift) - 1;
    return p->off + ((size_t)(y & m) << p->shift) + (size_t)(x & m);
}

static uint8_t plane_get(const fgs_grid *g, const plane *p, int32_t x, int32_t y)
{
    return tile_r(g, x >> p->shift, y >> p->shift)[local_at(p, x, y)];
}

/* Writes v; a tile without a slot gets one unless v is 0 (it reads 0). */
static void plane_put(fgs_grid *g, const plane *p, int32_t x, int32_t y, uint8_t v)
{
    uint8_t *t;
    if (v == 0 && g->dir[dir_at(g, x >> p->shift, y >> p->shift)] == 0) {
        return;
    }
    t = tile_w(g, x >> p->shift, y >> p->shift);
    if (t != NULL) {
        t[local_at(p, x, y)] = v;
    }
}

/* Raises the cell to k if it holds less. */
static void plane_raise(fgs_grid *g, const plane *p, int32_t x, int32_t y, uint8_t k)
{
    if (plane_get(g, p, x, y) < k) {
        plane_put(g, p, x, y, k);
    }
}

static size_t cell_local(int32_t ix, int32_t iy) { return ((size_t)(iy & TM) << TS) + (size_t)(ix & TM); }

static uint8_t nib_get(const uint8_t *tile, size_t li)
{
    return (uint8_t)((tile[li >> 1] >> ((li & 1u) * 4u)) & 0x0Fu);
}

static void nib_put(uint8_t *tile, size_t li, uint8_t v)
{
    unsigned shift = (unsigned)(li & 1u) * 4u;
    uint8_t *b = &tile[li >> 1];
    *b = (uint8_t)((*b & ~(0x0Fu << shift)) | ((unsigned)v << shift));
}

static uint8_t cell_get(const fgs_grid *g, int32_t ix, int32_t iy)
{
    return nib_get(tile_r(g, ix >> TS, iy >> TS), cell_local(ix, iy));
}

static bool sides_ok(int32_t width, int32_t height)
{
    return width > 0 && height > 0 && width <= FGS_GRID_MAX_SIDE && height <= FGS_GRID_MAX_SIDE;
}

static size_t extent_tiles(int32_t width, int32_t height)
{
    return FGS_GRID_TILES_ACROSS(width) * FGS_GRID_TILES_ACROSS(height);
}

size_t fgs_grid_tiled_bytes_needed(int32_t width, int32_t height, uint32_t tiles)
{
    size_t all;
    if (!sides_ok(width, height) || tiles == 0 || tiles > FGS_GRID_MAX_TILES) {
        return 0;
    }
    all = extent_tiles(width, height);
    return FGS_GRID_TILED_BYTES(width, height, (size_t)tiles < all ? (size_t)tiles : all);
}

size_t fgs_grid_bytes_needed(int32_t width, int32_t height)
{
    if (!sides_ok(width, height) || extent_tiles(width, height) > FGS_GRID_MAX_TILES) {
        return 0;
    }
    return fgs_grid_tiled_bytes_needed(width, height, (uint32_t)extent_tiles(width, height));
}

static void forget_seen(fgs_grid *g)
{
    g->seen_min_x = g->width;
    g->seen_min_y = g->height;
    g->seen_max_x = -1;
    g->seen_max_y = -1;
    g->occupied = 0;
    g->tiles_used = 0;
    g->tile_min_x = g->tiles_x;
    g->tile_min_y = g->tiles_y;
    g->tile_max_x = -1;
    g->tile_max_y = -1;
}

static int32_t clamp_cell(int32_t i, int32_t n)
{
    return i < 0 ? 0 : (i >= n ? n - 1 : i);
}

/* Every slot goes back: the directory entries of the tiles' box are
 * zeroed (slots are zeroed again when taken); the buffer's untouched pages
 * stay untouched. */
void fgs_grid_clear(fgs_grid *g)
{
    int32_t tx, ty;
    for (ty = g->tile_min_y; ty <= g->tile_max_y; ty++) {
        for (tx = g->tile_min_x; tx <= g->tile_max_x; tx++) {
            g->dir[dir_at(g, tx, ty)] = 0;
        }
    }
    forget_seen(g);
}

static fgs_result setup(fgs_grid *g, void *buf, size_t bytes, int32_t width, int32_t height, uint32_t tiles,
                        fgs_real resolution_m, const fgs_pose *origin, bool zeroed)
{
    size_t need = fgs_grid_tiled_bytes_needed(width, height, tiles), all, i;
    uint8_t *p;
    if (g == NULL || buf == NULL || origin == NULL || need == 0 || fgs_is_bad(resolution_m) ||
        resolution_m < FGS_GRID_MIN_RESOLUTION || fgs_is_bad(origin->x) || fgs_is_bad(origin->y)) {
        return FGS_ERR_ARG;
    }
    if (bytes < need) {
        return FGS_ERR_SIZE;
    }
    all = extent_tiles(width, height);
    p = (uint8_t *)buf;
    g->mem = p;
    g->mem_bytes = need;
    p += (uintptr_t)p & 1u; /* the directory is uint16 */
    g->dir = (uint16_t *)(void *)p;
    g->pool = p + 2u * all;
    g->tiles = (size_t)tiles < all ? tiles : (uint32_t)all;
    g->tiles_full = 0;
    g->width = width;
    g->height = height;
    g->tiles_x = (int32_t)FGS_GRID_TILES_ACROSS(width);
    g->tiles_y = (int32_t)FGS_GRID_TILES_ACROSS(height);
    g->coarse_width = (width + FGS_GRID_COARSE - 1) / FGS_GRID_COARSE;
    g->coarse_height = (height + FGS_GRID_COARSE - 1) / FGS_GRID_COARSE;
    g->resolution_m = resolution_m;
    g->origin_x = origin->x;
    g->origin_y = origin->y;
    kernel_init(g);
    if (!zeroed) {
        for (i = 0; i < all; i++) {
            g->dir[i] = 0;
        }
        for (i = 0; i < FGS_GRID_TILE_BYTES; i++) {
            g->pool[i] = 0; /* the zero tile */
        }
    }
    forget_seen(g);
    return FGS_OK;
}

fgs_result fgs_grid_init(fgs_grid *g, void *buf, size_t bytes, int32_t width, int32_t height,
                         fgs_real resolution_m, const fgs_pose *origin)
{
    if (fgs_grid_bytes_needed(width, height) == 0) {
        return FGS_ERR_ARG;
    }
    return setup(g, buf, bytes, width, height, (uint32_t)extent_tiles(width, height), resolution_m, origin,
                 false);
}

fgs_result fgs_grid_init_zeroed(fgs_grid *g, void *buf, size_t bytes, int32_t width, int32_t height,
                                fgs_real resolution_m, const fgs_pose *origin)
{
    if (fgs_grid_bytes_needed(width, height) == 0) {
        return FGS_ERR_ARG;
    }
    return setup(g, buf, bytes, width, height, (uint32_t)extent_tiles(width, height), resolution_m, origin,
                 true);
}

fgs_result fgs_grid_init_tiled(fgs_grid *g, void *buf, size_t bytes, int32_t width, int32_t height,
                               uint32_t tiles, fgs_real resolution_m, const fgs_pose *origin)
{
    return setup(g, buf, bytes, width, height, tiles, resolution_m, origin, false);
}

fgs_result fgs_grid_init_tiled_zeroed(fgs_grid *g, void *buf, size_t bytes, int32_t width, int32_t height,
                                      uint32_t tiles, fgs_real resolution_m, const fgs_pose *origin)
{
    return setup(g, buf, bytes, width, height, tiles, resolution_m, origin, true);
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
    return cell_get(g, ix, iy);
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
    plane p = fine_field(g);
    return inside(g, ix, iy) ? plane_get(g, &p, ix, iy) : 0;
}

uint8_t fgs_grid_coarse_field(const fgs_grid *g, int32_t cx, int32_t cy)
{
    plane p = coarse_plane(g, FGS_GRID_TILE_CFIELD);
    return cx >= 0 && cy >= 0 && cx < p.w && cy < p.h ? plane_get(g, &p, cx, cy) : 0;
}

uint8_t fgs_grid_coarse_count(const fgs_grid *g, int32_t cx, int32_t cy)
{
    plane p = coarse_plane(g, FGS_GRID_TILE_COUNT);
    return cx >= 0 && cy >= 0 && cx < p.w && cy < p.h ? plane_get(g, &p, cx, cy) : 0;
}

bool fgs_grid_tile_present(const fgs_grid *g, int32_t ix, int32_t iy)
{
    return inside(g, ix, iy) && g->dir[dir_at(g, ix >> TS, iy >> TS)] != 0;
}

/* The part [xa, xb] x [ya, yb] (inside one tile) of a stamp: a tile
 * without a slot gets one only where the kernel reaches it (not at the
 * corners of the stamp's square). */
static void stamp_part(fgs_grid *g, int32_t xa, int32_t xb, int32_t ya, int32_t yb, int32_t cx, int32_t cy,
                       int32_t qx, int32_t qy)
{
    uint8_t *t;
    int32_t x, y;
    if (g->dir[dir_at(g, xa >> TS, ya >> TS)] == 0) {
        uint8_t any = 0;
        for (y = ya; y <= yb; y++) {
            for (x = xa; x <= xb; x++) {
                any |= kernel_at(g, 8 * (x - cx) + 4 - qx, 8 * (y - cy) + 4 - qy);
            }
        }
        if (any == 0) {
            return;
        }
    }
    if ((t = tile_w(g, xa >> TS, ya >> TS)) == NULL) {
        return;
    }
    for (y = ya; y <= yb; y++) {
        uint8_t *row = t + FGS_GRID_TILE_FIELD + ((size_t)(y & TM) << TS);
        for (x = xa; x <= xb; x++) {
            uint8_t k = kernel_at(g, 8 * (x - cx) + 4 - qx, 8 * (y - cy) + 4 - qy);
            if (row[x & TM] < k) {
                row[x & TM] = k;
            }
        }
    }
}

/* Raise the field around an end point at eighth (qx, qy) of cell (cx, cy),
 * one tile's part at a time (most stamps lie in one). */
static void field_stamp(fgs_grid *g, int32_t cx, int32_t cy, int32_t qx, int32_t qy)
{
    int32_t x0 = clamp_cell(cx - R, g->width), x1 = clamp_cell(cx + R, g->width);
    int32_t y0 = clamp_cell(cy - R, g->height), y1 = clamp_cell(cy + R, g->height);
    int32_t xa, ya, xb, yb;
    for (ya = y0; ya <= y1; ya = yb + 1) {
        yb = (ya | TM) < y1 ? (ya | TM) : y1;
        for (xa = x0; xa <= x1; xa = xb + 1) {
            xb = (xa | TM) < x1 ? (xa | TM) : x1;
            stamp_part(g, xa, xb, ya, yb, cx, cy, qx, qy);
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

/* Writes best[][] to the plane's cells around (cx, cy). */
static void store_reached(fgs_grid *g, const plane *p, const uint8_t best[KW][KW], int32_t cx, int32_t cy)
{
    int32_t tx, ty;
    for (ty = cy - R; ty <= cy + R; ty++) {
        if (ty < 0 || ty >= p->h) {
            continue;
        }
        for (tx = cx - R; tx <= cx + R; tx++) {
            if (tx >= 0 && tx < p->w) {
                plane_put(g, p, tx, ty, best[ty - cy + R][tx - cx + R]);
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
    plane p = fine_field(g);
    for (y = y0; y <= y1; y++) {
        for (x = x0; x <= x1; x++) {
            if (cell_get(g, x, y) >= FGS_GRID_OCC_MIN) {
                raise_reached(g, best, x, y, cx, cy);
            }
        }
    }
    store_reached(g, &p, (const uint8_t(*)[KW])best, cx, cy);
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
    plane p = coarse_plane(g, FGS_GRID_TILE_CFIELD);
    for (dy = -R; dy <= R; dy++) {
        int32_t y = cy + dy;
        if (y < 0 || y >= g->coarse_height) continue;
        for (dx = -R; dx <= R; dx++) {
            int32_t x = cx + dx;
            uint8_t k = kernel_at(g, 8 * dx, 8 * dy);
            if (x < 0 || x >= g->coarse_width || k == 0) continue;
            plane_raise(g, &p, x, y, k);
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
    plane count = coarse_plane(g, FGS_GRID_TILE_COUNT), field = coarse_plane(g, FGS_GRID_TILE_CFIELD);
    for (y = y0; y <= y1; y++) {
        for (x = x0; x <= x1; x++) {
            if (plane_get(g, &count, x, y) != 0) {
                raise_reached(g, best, x, y, cx, cy);
            }
        }
    }
    store_reached(g, &field, (const uint8_t(*)[KW])best, cx, cy);
}

/* Writes v into cell (ix, iy) of tile t and keeps fields and occupied count
 * consistent; no bbox update. */
static void cell_write(fgs_grid *g, int32_t ix, int32_t iy, uint8_t *t, uint8_t old, uint8_t v)
{
    nib_put(t, cell_local(ix, iy), v);
    if (old < FGS_GRID_OCC_MIN && v >= FGS_GRID_OCC_MIN) {
        int32_t cx = ix / FGS_GRID_COARSE, cy = iy / FGS_GRID_COARSE;
        uint8_t *c = &t[FGS_GRID_TILE_COUNT + ((size_t)(cy & (FGS_GRID_TILE_COARSE - 1)) << CS) +
                        (size_t)(cx & (FGS_GRID_TILE_COARSE - 1))];
        g->occupied++;
        field_stamp(g, ix, iy, 4, 4);
        if ((*c)++ == 0) coarse_stamp(g, cx, cy);
    } else if (old >= FGS_GRID_OCC_MIN && v < FGS_GRID_OCC_MIN) {
        int32_t cx = ix / FGS_GRID_COARSE, cy = iy / FGS_GRID_COARSE;
        uint8_t *c = &t[FGS_GRID_TILE_COUNT + ((size_t)(cy & (FGS_GRID_TILE_COARSE - 1)) << CS) +
                        (size_t)(cx & (FGS_GRID_TILE_COARSE - 1))];
        g->occupied--;
        field_recompute(g, ix, iy);
        if (--(*c) == 0) coarse_recompute(g, cx, cy);
    }
}

fgs_result fgs_grid_set(fgs_grid *g, int32_t ix, int32_t iy, uint8_t value)
{
    uint8_t *t;
    if (g == NULL || !inside(g, ix, iy) || value > 15) {
        return FGS_ERR_ARG;
    }
    if (value == 0 && g->dir[dir_at(g, ix >> TS, iy >> TS)] == 0) {
        return FGS_OK; /* reads 0 already */
    }
    if ((t = tile_w(g, ix >> TS, iy >> TS)) == NULL) {
        return FGS_ERR_FULL;
    }
    cell_write(g, ix, iy, t, nib_get(t, cell_local(ix, iy)), value);
    if (value != 0) {
        seen(g, ix, iy);
    }
    return FGS_OK;
}

fgs_result fgs_grid_set_field(fgs_grid *g, int32_t ix, int32_t iy, uint8_t value)
{
    uint32_t full;
    plane p;
    if (g == NULL || !inside(g, ix, iy)) {
        return FGS_ERR_ARG;
    }
    full = g->tiles_full;
    p = fine_field(g);
    plane_put(g, &p, ix, iy, value);
    return g->tiles_full == full ? FGS_OK : FGS_ERR_FULL;
}

/* The update of one hit / one pass-through on cell (ix, iy) (in the map). */
static void hit_cell(fgs_grid *g, int32_t ix, int32_t iy)
{
    uint8_t *t = tile_w(g, ix >> TS, iy >> TS), old, v;
    if (t == NULL) {
        return;
    }
    old = nib_get(t, cell_local(ix, iy));
    v = old ? old : FGS_GRID_NEUTRAL;
    v = (uint8_t)(v + FGS_GRID_HIT > 15 ? 15 : v + FGS_GRID_HIT);
    if (v != old) {
        cell_write(g, ix, iy, t, old, v);
    }
}

/* A laser end point at eighth (qx, qy) inside the cell: a hit, and the
 * field learns where in the cell the surface was. */
static void hit_at(fgs_grid *g, int32_t ix, int32_t iy, int32_t qx, int32_t qy)
{
    hit_cell(g, ix, iy);
    if (cell_get(g, ix, iy) >= FGS_GRID_OCC_MIN) {
        field_stamp(g, ix, iy, qx, qy);
    }
}

/* One pass-through on cell (ix, iy) of tile t. */
static void miss_in(fgs_grid *g, uint8_t *t, int32_t ix, int32_t iy)
{
    uint8_t old = nib_get(t, cell_local(ix, iy)), v;
    v = old ? old : FGS_GRID_NEUTRAL;
    v = (uint8_t)(v <= 1 + FGS_GRID_MISS ? 1 : v - FGS_GRID_MISS);
    if (v != old) {
        cell_write(g, ix, iy, t, old, v);
    }
}

static void miss_cell(fgs_grid *g, int32_t ix, int32_t iy)
{
    uint8_t *t = tile_w(g, ix >> TS, iy >> TS);
    if (t != NULL) {
        miss_in(g, t, ix, iy);
    }
}

void fgs_grid_hit(fgs_grid *g, int32_t ix, int32_t iy)
{
    if (inside(g, ix, iy)) {
        hit_cell(g, ix, iy);
        seen(g, ix, iy);
    }
}

void fgs_grid_miss(fgs_grid *g, int32_t ix, int32_t iy)
{
    if (inside(g, ix, iy)) {
        miss_cell(g, ix, iy);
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
    int32_t n, tx = -1, ty = -1;
    uint8_t *t = NULL;
    for (n = 0; n < steps - (hit ? 1 : 0); n++) {
        int32_t e2 = 2 * err;
        if ((x0 >> TS) != tx || (y0 >> TS) != ty || t == NULL) {
            /* a new tile (a full pool: asked, and counted, cell by cell) */
            tx = x0 >> TS;
            ty = y0 >> TS;
            t = tile_w(g, tx, ty);
        }
        if (t != NULL) {
            miss_in(g, t, x0, y0);
        }
        if (e2 > -dy) {
            err -= dy;
            x0 += sx;
        }
        if (e2 < dx) {
            err += dx;
            y0 += sy;
        }
    }
    if (hit) {
        hit_at(g, x1, y1, qx, qy);
    }
}

static bool geometry_bad(const fgs_scan *scan) { return fgs_scan_check(scan) != FGS_OK; }

fgs_result fgs_grid_add_scan(fgs_grid *g, const fgs_pose *pose, const fgs_scan *scan,
                             fgs_grid_update_stats *stats)
{
    fgs_grid_update_stats st = {0, 0, 0, 0};
    uint32_t full;
    fgs_pose laser;
    fgs_real inv_res, lx, ly, c, s;
    fgs_real w, h;
    uint16_t i;
    if (g == NULL || pose == NULL || scan == NULL || geometry_bad(scan) ||
        fgs_is_bad(pose->x) || fgs_is_bad(pose->y) || fgs_is_bad(pose->theta)) {
        return FGS_ERR_ARG;
    }
    fgs_pose_compose(pose, &scan->mount, &laser);
    full = g->tiles_full;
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
    st.writes_dropped = g->tiles_full - full;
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
        hit_at(g, ix, iy, FGS_TO_INT(FGS_MUL(x - FGS_I(ix), FGS_I(8))), FGS_TO_INT(FGS_MUL(y - FGS_I(iy), FGS_I(8))));
        seen(g, ix, iy);
    }
    return FGS_OK;
}

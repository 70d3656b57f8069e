/* Scan likelihood in the map: the GA's hot path. */
#include "fgslam/fitness.h"

#define SCALE 16 /* end-point score per beam: field byte (0..255) x SCALE */
#define PROBE_EVERY 4
#define PROBE_SHORT_CELLS 6 /* last probe this far before the end point */
#define MATCH_FIELD 100     /* field value counted as "on structure" (~2 cells) */

#if FGS_FIXED
#define TRUNC(v) ((int32_t)((v) >> 16))
#define FRAC(v) ((v) & 0xFFFF)
#else
#define TRUNC(v) ((int32_t)(v))
#define FRAC(v) ((v) - (fgs_real)(int32_t)(v))
#endif

/* Reads through the grid's tiles (grid.h): the directory gives a cell's
 * tile, slot 0 being a tile of zeros. The readers of the hot loops take
 * the plane (tile shift, offset) as constants and are forced inline where
 * the compiler allows, so each loop reads one plane with no variable
 * shift (measured: +55 % instructions a scan when gcc kept field_at a call). */
#define TS FGS_GRID_TILE_SHIFT
#define TM (FGS_GRID_TILE - 1)
#define CS (FGS_GRID_TILE_SHIFT - FGS_GRID_COARSE_SHIFT)
#if defined(__GNUC__)
#define HOT static inline __attribute__((always_inline))
#else
#define HOT static inline
#endif

/* The grid's directory and pool, copied into locals by each loop so that
 * they stay in registers. */
typedef struct tiles {
    const uint16_t *dir;
    const uint8_t *pool;
    size_t across;
} tiles;

HOT tiles tiles_of(const fgs_grid *g)
{
    tiles t;
    t.dir = g->dir;
    t.pool = g->pool;
    t.across = (size_t)g->tiles_x;
    return t;
}

HOT const uint8_t *tile_of(tiles t, int32_t ix, int32_t iy, int32_t shift)
{
    return t.pool + (size_t)t.dir[(size_t)(iy >> shift) * t.across + (size_t)(ix >> shift)] * FGS_GRID_TILE_BYTES;
}

HOT size_t cell_local(int32_t ix, int32_t iy) { return ((size_t)(iy & TM) << TS) + (size_t)(ix & TM); }

/* Counter of cell (ix, iy), in the map. */
HOT uint8_t cell_at(tiles t, int32_t ix, int32_t iy)
{
    size_t li = cell_local(ix, iy);
    return (uint8_t)((tile_of(t, ix, iy, TS)[li >> 1] >> ((li & 1u) * 4u)) & 0x0Fu);
}

/* Byte of plane (sh, off) at (ix, iy), in the plane. */
HOT uint8_t plane_at(tiles t, int32_t ix, int32_t iy, int32_t sh, size_t off)
{
    int32_t m = (1 << sh) - 1;
    return tile_of(t, ix, iy, sh)[off + ((size_t)(iy & m) << sh) + (size_t)(ix & m)];
}

/* The tile of the last read of one plane, for a run of reads that mostly
 * stay in one tile (neighbouring beams' end points): a read in it costs no
 * directory look-up and no bound check. It holds only tiles that lie
 * wholly inside the plane (x0 + tile side <= w, likewise y): then a nearest
 * read anywhere in the tile, and a bilinear block whose corner is not on
 * the tile's last column or row, is inside the plane (ix <= w - 1, resp.
 * ix + 1 <= w - 1). x0, y0: the tile's first cell, unsigned so that an
 * empty cache (2^31) is missed by every cell. Local to one loop: the grid
 * may change between evaluations. */
typedef struct tile_cache {
    const uint8_t *base; /* the tile's bytes of the plane */
    uint32_t x0, y0;
} tile_cache;

#define CACHE_EMPTY 0x80000000u

HOT void cache_init(tile_cache *c)
{
    c->base = NULL;
    c->x0 = c->y0 = CACHE_EMPTY;
}

/* Plane bytes of the tile of (ix, iy) (in the plane), remembered in c if
 * the whole tile is inside. */
HOT const uint8_t *cache_fill(tiles t, tile_cache *c, int32_t ix, int32_t iy, int32_t w, int32_t h, int32_t sh,
                              size_t off)
{
    int32_t m = (1 << sh) - 1;
    const uint8_t *base = tile_of(t, ix, iy, sh) + off;
    if ((ix | m) < w && (iy | m) < h) {
        c->base = base;
        c->x0 = (uint32_t)(ix & ~m);
        c->y0 = (uint32_t)(iy & ~m);
    }
    return base;
}

/* Byte of plane (sh, off), w x h, at (ix, iy) >= 0 through c; -1 outside. */
HOT int32_t cached_at(tiles t, tile_cache *c, int32_t ix, int32_t iy, int32_t w, int32_t h, int32_t sh, size_t off)
{
    uint32_t m = (1u << sh) - 1u, lx = (uint32_t)ix - c->x0, ly = (uint32_t)iy - c->y0;
    if (lx <= m && ly <= m) {
        return c->base[((size_t)ly << sh) + lx];
    }
    if (ix >= w || iy >= h) {
        return -1;
    }
    return cache_fill(t, c, ix, iy, w, h, sh, off)[((size_t)((uint32_t)iy & m) << sh) + ((uint32_t)ix & m)];
}

static fgs_result prepare(fgs_fitness *f, const fgs_grid *grid, const fgs_scan *scan, uint16_t stride, bool coarse)
{
    fgs_real inv_res, ox, oy;
    uint16_t i, used = 0, seen = 0, probes = 0;
    if (f == NULL || grid == NULL || scan == NULL || stride == 0 || scan->count > FGS_MAX_BEAMS) {
        return FGS_ERR_ARG;
    }
    f->coarse = coarse;
    if (coarse) {
        f->field_width = grid->coarse_width;
        f->field_height = grid->coarse_height;
        f->cell_m = FGS_MUL(grid->resolution_m, FGS_I(FGS_GRID_COARSE));
    } else {
        f->field_width = grid->width;
        f->field_height = grid->height;
        f->cell_m = grid->resolution_m;
    }
    inv_res = FGS_DIV(FGS_ONE, f->cell_m);
    ox = FGS_MUL(scan->mount.x, inv_res); /* laser origin, robot frame, cells */
    oy = FGS_MUL(scan->mount.y, inv_res);
    for (i = 0; i < scan->count; i++) {
        fgs_real a, r, lx, ly;
        if (scan->range_mm[i] == FGS_RANGE_NONE) {
            continue;
        }
        if ((seen++ % stride) != 0) {
            continue;
        }
        a = scan->mount.theta + scan->angle_min_rad + FGS_MUL(FGS_I(i), scan->angle_step_rad);
        r = FGS_MUL(FGS_MM(scan->range_mm[i]), inv_res);
        lx = FGS_MUL(r, fgs_cos(a));
        ly = FGS_MUL(r, fgs_sin(a));
        f->ex[used] = ox + lx;
        f->ey[used] = oy + ly;
        if (!coarse && (used % PROBE_EVERY) == 0 && r > FGS_I(2 * PROBE_SHORT_CELLS)) {
            fgs_real t = FGS_DIV(r - FGS_I(PROBE_SHORT_CELLS), r);
            f->px[probes][0] = ox + lx / 2;
            f->py[probes][0] = oy + ly / 2;
            f->px[probes][1] = ox + FGS_MUL(lx, t);
            f->py[probes][1] = oy + FGS_MUL(ly, t);
            probes++;
        }
        used++;
    }
    f->grid = grid;
    f->count = used;
    f->probe_count = probes;
    f->free_penalty = 64 * SCALE;
    f->opaque_penalty = 128 * SCALE;
    f->prior_k_xy = 0;
    f->prior_k_theta = 0;
    f->prior_weight = 0;
    return FGS_OK;
}

fgs_result fgs_fitness_prepare(fgs_fitness *f, const fgs_grid *grid, const fgs_scan *scan, uint16_t stride)
{
    return prepare(f, grid, scan, stride, false);
}

fgs_result fgs_fitness_prepare_coarse(fgs_fitness *f, const fgs_grid *grid, const fgs_scan *scan, uint16_t stride)
{
    return prepare(f, grid, scan, stride, true);
}

void fgs_fitness_set_prior(fgs_fitness *f, const fgs_pose *center, fgs_real r_s_m, fgs_real r_theta_rad,
                           int32_t weight)
{
    f->prior = *center;
    if (weight <= 0 || r_s_m <= 0 || r_theta_rad <= 0) {
        f->prior_k_xy = 0;
        f->prior_k_theta = 0;
        f->prior_weight = 0;
        return;
    }
#if FGS_FIXED
    f->prior_k_xy = fgs_div_sat(FGS_ONE, r_s_m);
    f->prior_k_theta = fgs_div_sat(FGS_ONE, r_theta_rad);
#else
    f->prior_k_xy = FGS_DIV(FGS_DIV(FGS_I(weight), r_s_m), r_s_m);
    f->prior_k_theta = FGS_DIV(FGS_DIV(FGS_I(weight), r_theta_rad), r_theta_rad);
#endif
    f->prior_weight = weight;
}

/* weight * ((dx^2 + dy^2) / r_s^2 + dtheta^2 / r_theta^2), at most
 * FGS_FITNESS_PRIOR_MAX (so GA fitness sums stay far from int32 limits). */
static int32_t prior_penalty(const fgs_fitness *f, const fgs_pose *pose)
{
#if FGS_FIXED
    /* (d / r)^2 in Q16.16, saturated, then the weight in 64 bits, rounded */
    fgs_real u = fgs_mul_sat(fgs_sub_sat(pose->x, f->prior.x), f->prior_k_xy);
    fgs_real v = fgs_mul_sat(fgs_sub_sat(pose->y, f->prior.y), f->prior_k_xy);
    fgs_real w = fgs_mul_sat(fgs_angle_wrap(fgs_sub_sat(pose->theta, f->prior.theta)), f->prior_k_theta);
    fgs_real q = fgs_add_sat(fgs_add_sat(fgs_mul_sat(u, u), fgs_mul_sat(v, v)), fgs_mul_sat(w, w));
    int64_t p = ((int64_t)f->prior_weight * q + 32768) >> 16;
#else
    fgs_real dx = pose->x - f->prior.x, dy = pose->y - f->prior.y;
    fgs_real dt = fgs_angle_wrap(pose->theta - f->prior.theta);
    fgs_real p = FGS_MUL(f->prior_k_xy, FGS_MUL(dx, dx) + FGS_MUL(dy, dy)) +
                 FGS_MUL(f->prior_k_theta, FGS_MUL(dt, dt));
#endif
    return p >= FGS_FITNESS_PRIOR_MAX ? FGS_FITNESS_PRIOR_MAX : (int32_t)p;
}

/* Map origin and pose in cell units, shifted half a cell so that bilinear
 * interpolation runs between cell centres. */
static void frame(const fgs_fitness *f, const fgs_pose *pose, fgs_real *c, fgs_real *s, fgs_real *tx,
                  fgs_real *ty)
{
    const fgs_grid *g = f->grid;
    fgs_real inv_res = FGS_DIV(FGS_ONE, f->cell_m);
    *c = fgs_cos(pose->theta);
    *s = fgs_sin(pose->theta);
    *tx = fgs_grid_cell_coord(pose->x, g->origin_x, inv_res) - FGS_ONE / 2;
    *ty = fgs_grid_cell_coord(pose->y, g->origin_y, inv_res) - FGS_ONE / 2;
}

/* Field of plane (sh, off), w x h, at a point (cell units, already
 * half-cell shifted), x SCALE; -1 outside. c: the plane's tile cache. */
HOT int32_t field_at(tiles g, tile_cache *c, fgs_real wx, fgs_real wy, int32_t w, int32_t h, int32_t sh, size_t off)
{
    uint32_t lx, ly, m = (1u << sh) - 1u;
    int32_t ix, iy;
    fgs_real fx, fy, top, bot, v;
    int32_t p0, p1, p2, p3;
    const uint8_t *p;
    if (wx < 0 || wy < 0) {
        return -1;
    }
    ix = TRUNC(wx);
    iy = TRUNC(wy);
    fx = FRAC(wx);
    fy = FRAC(wy);
    lx = (uint32_t)ix - c->x0;
    ly = (uint32_t)iy - c->y0;
    if (lx < m && ly < m) {
        /* the four corners in the cached tile (inside the plane) */
        p = c->base + ((size_t)ly << sh) + lx;
        p0 = p[0];
        p1 = p[1];
        p2 = p[(size_t)1 << sh];
        p3 = p[((size_t)1 << sh) + 1u];
    } else {
        if (ix >= w - 1 || iy >= h - 1) {
            return -1;
        }
        lx = (uint32_t)ix & m;
        ly = (uint32_t)iy & m;
        p = cache_fill(g, c, ix, iy, w, h, sh, off) + ((size_t)ly << sh) + lx;
        p0 = p[0];
        if (lx != m && ly != m) {
            /* the four corners in one tile */
            p1 = p[1];
            p2 = p[(size_t)1 << sh];
            p3 = p[((size_t)1 << sh) + 1u];
        } else {
            p1 = plane_at(g, ix + 1, iy, sh, off);
            p2 = plane_at(g, ix, iy + 1, sh, off);
            p3 = plane_at(g, ix + 1, iy + 1, sh, off);
        }
    }
    top = FGS_I(p0) + FGS_MUL(fx, FGS_I(p1 - p0));
    bot = FGS_I(p2) + FGS_MUL(fx, FGS_I(p3 - p2));
    v = top + FGS_MUL(fy, bot - top);
    return TRUNC(v * SCALE);
}

/* The end points' score on the fine or the coarse plane (a constant). */
HOT int32_t end_points(const fgs_fitness *f, fgs_real c, fgs_real s, fgs_real tx, fgs_real ty, bool coarse)
{
    const tiles g = tiles_of(f->grid);
    const int32_t w = f->field_width, h = f->field_height;
    int32_t score = 0;
    uint16_t i;
    tile_cache tc;
    cache_init(&tc);
    for (i = 0; i < f->count; i++) {
        fgs_real wx = FGS_MUL(c, f->ex[i]) - FGS_MUL(s, f->ey[i]) + tx;
        fgs_real wy = FGS_MUL(s, f->ex[i]) + FGS_MUL(c, f->ey[i]) + ty;
        int32_t v = coarse ? field_at(g, &tc, wx, wy, w, h, CS, FGS_GRID_TILE_CFIELD)
                           : field_at(g, &tc, wx, wy, w, h, TS, FGS_GRID_TILE_FIELD);
        if (v > 0) {
            score += v;
        } else if (v == 0 && !coarse) {
            /* nothing near: penalise only if the map has seen this space
             * free (the interpolation's corner cell) */
            uint8_t n = cell_at(g, TRUNC(wx), TRUNC(wy));
            if (n != 0 && n <= FGS_GRID_FREE_MAX) {
                score -= f->free_penalty;
            }
        }
    }
    return score;
}

/* f's plane at a point, as field_at. */
static int32_t field_of(const fgs_fitness *f, tile_cache *c, fgs_real wx, fgs_real wy)
{
    return f->coarse
               ? field_at(tiles_of(f->grid), c, wx, wy, f->field_width, f->field_height, CS, FGS_GRID_TILE_CFIELD)
               : field_at(tiles_of(f->grid), c, wx, wy, f->field_width, f->field_height, TS, FGS_GRID_TILE_FIELD);
}

int32_t fgs_fitness_eval(const fgs_fitness *f, const fgs_pose *pose)
{
    const fgs_grid *g = f->grid;
    fgs_real c, s, tx, ty;
    int32_t score = 0;
    uint16_t i;
    int k;
    const tiles t = tiles_of(g);
    const int32_t w = g->width, h = g->height;
    frame(f, pose, &c, &s, &tx, &ty);
    score = f->coarse ? end_points(f, c, s, tx, ty, true) : end_points(f, c, s, tx, ty, false);
    /* one pass per probe of a beam (mid-beams, then near-ends), each with its
     * tile cache: the points of one pass lie along the scan */
    for (k = 0; k < FGS_FITNESS_PROBES; k++) {
        tile_cache tc;
        cache_init(&tc);
        for (i = 0; i < f->probe_count; i++) {
            /* +0.5 undoes the half-cell shift: nearest cell, no interpolation */
            fgs_real wx = FGS_MUL(c, f->px[i][k]) - FGS_MUL(s, f->py[i][k]) + tx + FGS_ONE / 2;
            fgs_real wy = FGS_MUL(s, f->px[i][k]) + FGS_MUL(c, f->py[i][k]) + ty + FGS_ONE / 2;
            if (wx < 0 || wy < 0) {
                continue;
            }
            if (cached_at(t, &tc, TRUNC(wx), TRUNC(wy), w, h, TS, FGS_GRID_TILE_FIELD) == 255) {
                score -= f->opaque_penalty;
            }
        }
    }
    if (f->prior_weight > 0) {
        score -= prior_penalty(f, pose);
    }
    return score;
}

/* End points on structure; with known != NULL also those in known map
 * (on structure or in a seen cell). */
static uint16_t count_hits(const fgs_fitness *f, const fgs_pose *pose, uint16_t *known)
{
    const fgs_grid *g = f->grid;
    fgs_real c, s, tx, ty;
    uint16_t i, hits = 0, seen = 0;
    tile_cache tc;
    cache_init(&tc);
    frame(f, pose, &c, &s, &tx, &ty);
    for (i = 0; i < f->count; i++) {
        fgs_real wx = FGS_MUL(c, f->ex[i]) - FGS_MUL(s, f->ey[i]) + tx;
        fgs_real wy = FGS_MUL(s, f->ex[i]) + FGS_MUL(c, f->ey[i]) + ty;
        int32_t v = field_of(f, &tc, wx, wy);
        if (v >= MATCH_FIELD * SCALE) {
            hits++;
            seen++;
        } else if (v >= 0 && known != NULL) {
            /* the cell the end point falls in (idx is the interpolation's corner) */
            int32_t ix = TRUNC(wx + FGS_ONE / 2), iy = TRUNC(wy + FGS_ONE / 2);
            if (ix >= g->width || iy >= g->height) continue;
            seen = (uint16_t)(seen + (cell_at(tiles_of(g), ix, iy) != 0));
        }
    }
    if (known != NULL) *known = seen;
    return hits;
}

fgs_real fgs_fitness_match(const fgs_fitness *f, const fgs_pose *pose)
{
    if (f->count == 0) {
        return 0;
    }
    return FGS_DIV(FGS_I(count_hits(f, pose, NULL)), FGS_I(f->count));
}

fgs_real fgs_fitness_known_match(const fgs_fitness *f, const fgs_pose *pose, fgs_real *known_share)
{
    uint16_t hits, known = 0;
    *known_share = 0;
    if (f->count == 0 || f->coarse) {
        return 0;
    }
    hits = count_hits(f, pose, &known);
    *known_share = FGS_DIV(FGS_I(known), FGS_I(f->count));
    return known == 0 ? 0 : FGS_DIV(FGS_I(hits), FGS_I(known));
}

bool fgs_fitness_same_basin(const fgs_fitness_sweep_config *cfg, const fgs_pose *a, const fgs_pose *b)
{
    return fgs_abs(a->x - b->x) <= cfg->step_m && fgs_abs(a->y - b->y) <= cfg->step_m &&
           fgs_abs(fgs_angle_wrap(a->theta - b->theta)) <= cfg->angle_step_rad;
}

/* Keeps best[] sorted, best first. A pose in the same basin as a kept
 * entry replaces the first such entry if it beats it,
 * else it is dropped; a second neighbour may stay, so basins can lie side
 * by side where the fit is good. (Removing every neighbour measured worse:
 * over data seeds 1-10, 3 of 10 aces severe runs lost instead of 1: the
 * recovery and the loop search seed the GA from these basins.) */
static void keep_best(const fgs_fitness_sweep_config *cfg, const fgs_pose *p, int32_t v, fgs_pose *best,
                      int32_t *bf, size_t cap, size_t *n)
{
    size_t i, at;
    if (*n == cap && bf[cap - 1] >= v) {
        return; /* below every kept entry: no neighbour of it is worse either */
    }
    for (i = 0; i < *n; i++) {
        if (fgs_fitness_same_basin(cfg, &best[i], p)) {
            if (bf[i] >= v) {
                return; /* a better neighbour is kept already */
            }
            /* replace the neighbour: remove it, insert below */
            for (; i + 1 < *n; i++) {
                best[i] = best[i + 1];
                bf[i] = bf[i + 1];
            }
            (*n)--;
            break;
        }
    }
    at = *n < cap ? *n : cap - 1;
    while (at > 0 && bf[at - 1] < v) {
        best[at] = best[at - 1];
        bf[at] = bf[at - 1];
        at--;
    }
    best[at] = *p;
    bf[at] = v;
    if (*n < cap) {
        (*n)++;
    }
}

/* The sweep's score of the rotated end points (rx, ry) at lattice point
 * (tx, ty): nearest cell, no interpolation (the lattice is as coarse as the
 * plane); -1 as soon as it cannot beat to_beat (keep_best would drop it). */
HOT int32_t lattice_score(const fgs_fitness *f, fgs_real tx, fgs_real ty, int32_t to_beat, bool coarse)
{
    const tiles t = tiles_of(f->grid);
    const int32_t w = f->field_width, h = f->field_height;
    int32_t v = 0;
    uint16_t i;
    tile_cache tc;
    cache_init(&tc);
    for (i = 0; i < f->count; i++) {
        fgs_real wx = f->rx[i] + tx, wy = f->ry[i] + ty;
        int32_t b;
        if ((i & 3u) == 3u && v + 255 * (int32_t)(f->count - i) <= to_beat) {
            return -1;
        }
        if (wx < 0 || wy < 0) continue;
        b = coarse ? cached_at(t, &tc, TRUNC(wx), TRUNC(wy), w, h, CS, FGS_GRID_TILE_CFIELD)
                   : cached_at(t, &tc, TRUNC(wx), TRUNC(wy), w, h, TS, FGS_GRID_TILE_FIELD);
        v += b > 0 ? b : 0;
    }
    return v;
}

fgs_result fgs_fitness_sweep(fgs_fitness *f, const fgs_pose *center, const fgs_fitness_sweep_config *cfg,
                             fgs_pose *best, int32_t *best_fitness, size_t capacity, size_t *count)
{
    fgs_real inv_res, a;
    fgs_real *rx, *ry;
    int32_t steps, ia, na;
    size_t n = 0;
    if (f == NULL || center == NULL || cfg == NULL || best == NULL || best_fitness == NULL || count == NULL ||
        capacity == 0 || cfg->step_m <= 0 || cfg->angle_step_rad <= 0 || cfg->radius_m < 0 ||
        cfg->half_angle_rad < 0) {
        return FGS_ERR_ARG;
    }
    rx = f->rx;
    ry = f->ry;
    inv_res = FGS_DIV(FGS_ONE, f->cell_m);
    steps = FGS_TO_INT(FGS_DIV(cfg->radius_m, cfg->step_m));
    na = FGS_TO_INT(FGS_DIV(cfg->half_angle_rad, cfg->angle_step_rad));
    if (cfg->half_angle_rad >= FGS_PI) {
        na = FGS_TO_INT(FGS_DIV(FGS_PI, cfg->angle_step_rad)); /* all round, no double count */
    }
    for (ia = -na; ia <= na; ia++) {
        fgs_real c, s;
        int32_t ix, iy;
        uint16_t i;
        if (cfg->half_angle_rad >= FGS_PI && ia == na && na > 0) {
            break; /* -pi and +pi are one heading */
        }
        a = fgs_angle_wrap(center->theta + FGS_MUL(FGS_I(ia), cfg->angle_step_rad));
        c = fgs_cos(a);
        s = fgs_sin(a);
        for (i = 0; i < f->count; i++) {
            rx[i] = FGS_MUL(c, f->ex[i]) - FGS_MUL(s, f->ey[i]);
            ry[i] = FGS_MUL(s, f->ex[i]) + FGS_MUL(c, f->ey[i]);
        }
        for (iy = -steps; iy <= steps; iy++) {
            for (ix = -steps; ix <= steps; ix++) {
                fgs_pose p;
                fgs_real tx, ty;
                int32_t v, to_beat;
                p.x = center->x + FGS_MUL(FGS_I(ix), cfg->step_m);
                p.y = center->y + FGS_MUL(FGS_I(iy), cfg->step_m);
                p.theta = a;
                if (FGS_MUL(FGS_I(ix * ix + iy * iy), FGS_MUL(cfg->step_m, cfg->step_m)) >
                    FGS_MUL(cfg->radius_m, cfg->radius_m)) {
                    continue;
                }
                /* nearest cell, no interpolation: the lattice is as coarse as the plane */
                tx = fgs_grid_cell_coord(p.x, f->grid->origin_x, inv_res);
                ty = fgs_grid_cell_coord(p.y, f->grid->origin_y, inv_res);
                /* a full list drops a pose that cannot beat its last entry */
                to_beat = n == capacity ? best_fitness[capacity - 1] : -1;
                v = f->coarse ? lattice_score(f, tx, ty, to_beat, true) : lattice_score(f, tx, ty, to_beat, false);
                if (v >= 0) {
                    keep_best(cfg, &p, v, best, best_fitness, capacity, &n);
                }
            }
        }
    }
    *count = n;
    return FGS_OK;
}

fgs_real fgs_fitness_contradiction(const fgs_fitness *f, const fgs_pose *pose)
{
    const fgs_grid *g = f->grid;
    fgs_real c, s, tx, ty;
    uint16_t i, bad = 0;
    if (f->count == 0 || f->coarse) {
        return 0;
    }
    frame(f, pose, &c, &s, &tx, &ty);
    for (i = 0; i < f->count; i++) {
        fgs_real wx = FGS_MUL(c, f->ex[i]) - FGS_MUL(s, f->ey[i]) + tx + FGS_ONE / 2;
        fgs_real wy = FGS_MUL(s, f->ex[i]) + FGS_MUL(c, f->ey[i]) + ty + FGS_ONE / 2;
        int32_t ix, iy;
        const uint8_t *t;
        size_t li;
        uint8_t n;
        if (wx < 0 || wy < 0) continue;
        ix = TRUNC(wx);
        iy = TRUNC(wy);
        if (ix >= g->width || iy >= g->height) continue;
        t = tile_of(tiles_of(g), ix, iy, TS);
        li = cell_local(ix, iy);
        n = (uint8_t)((t[li >> 1] >> ((li & 1u) * 4u)) & 0x0Fu);
        if (n != 0 && n <= FGS_GRID_FREE_MAX && t[FGS_GRID_TILE_FIELD + li] < 50) {
            bad++;
        }
    }
    return FGS_DIV(FGS_I(bad), FGS_I(f->count));
}

uint16_t fgs_fitness_stride(const fgs_scan *scan, uint16_t beams)
{
    uint16_t i, returns = 0;
    for (i = 0; i < scan->count; i++) {
        returns = (uint16_t)(returns + (scan->range_mm[i] != FGS_RANGE_NONE));
    }
    return (uint16_t)(returns <= beams ? 1 : (returns + beams - 1) / beams);
}

int32_t fgs_fitness_ga_cb(void *ctx, const fgs_pose *pose) { return fgs_fitness_eval((const fgs_fitness *)ctx, pose); }

/*
 * fgs_grid: bounded, bit-packed occupancy grid with a likelihood field,
 * stored in tiles that are taken from the caller's buffer as scans reach
 * new space.
 *
 * Each cell is a 4-bit evidence counter, two cells per byte: 0 = never seen,
 * 1..15 = seen, where a laser hit adds FGS_GRID_HIT and a pass-through takes
 * FGS_GRID_MISS, saturating. States: occupied if >= FGS_GRID_OCC_MIN, free if
 * <= FGS_GRID_FREE_MAX, otherwise (and 0) unknown.
 *
 * Beside the counters, one byte per cell holds the likelihood field the
 * fitness reads: 255 at a laser end point, falling with the distance from a
 * cell's centre to the nearest end point on an occupied cell (Gaussian,
 * sigma 1.75 cells), 0 beyond FGS_GRID_FIELD_RADIUS cells. End points keep
 * their position inside the cell (to 1/8 cell) in the field: snapping walls
 * to cell centres would bias registration by up to half a cell. When a cell
 * stops being occupied its neighbourhood is recomputed from cell centres.
 *
 * A second, coarse field (one byte per FGS_GRID_COARSE^2 cells, same kernel
 * in coarse cells) gives wide searches a basin of attraction of about a
 * metre: the recovery after a push and the loop-closure search use it.
 *
 * Tiles. The map has a fixed extent of width x height cells (it can be
 * large: 16384 x 16384 cells is 819 m at 5 cm) cut into tiles of
 * FGS_GRID_TILE x FGS_GRID_TILE cells (config.h). A directory holds one
 * uint16 slot number per tile of the extent; a tile gets a slot from the
 * pool the first time something is written into it (a cell, or the field
 * or coarse field of a wall near its border: the fields are the same as on
 * one flat plane, across tile borders). Slot 0 is a tile of zeros no write
 * reaches: a tile without a slot reads 0 (unknown, field 0). When every slot
 * is taken, writes into tiles without one are dropped and counted in
 * tiles_full; mapping goes on in the tiles that exist, nothing is ever
 * written outside the buffer. Memory therefore grows with the explored area.
 * A tile holds its cells, field, coarse counts and coarse field
 * (FGS_GRID_TILE_BYTES, 6656 at 64 cells).
 *
 * Usage:
 *   size_t n = fgs_grid_tiled_bytes_needed(16384, 16384, 3000); // caller owns storage
 *   fgs_grid g;
 *   fgs_grid_init_tiled(&g, mem, n, 16384, 16384, 3000, FGS_R(0.05), &origin);
 *   fgs_grid_add_scan(&g, &pose, &scan, &stats);
 *   if (g.tiles_full) ... the pool ran out: part of what was seen is not in the map
 * or, with a slot for every tile of the extent (never full):
 *   fgs_grid_init(&g, mem, fgs_grid_bytes_needed(1024, 1024), 1024, 1024, FGS_R(0.05), &origin);
 *
 * Memory: FGS_GRID_TILED_BYTES(w, h, tiles): the directory (2 bytes per
 * tile of the extent) + (tiles + 1) x FGS_GRID_TILE_BYTES; a fully backed
 * 1024 x 1024 grid: 1.63 MiB. Cell (ix, iy) covers
 * world x in [origin.x + ix*res, origin.x + (ix+1)*res), likewise y; iy grows
 * with y (export flips rows for images). Beams leaving the map are clipped at
 * its edge and counted, never written outside.
 */
#ifndef FGS_GRID_H
#define FGS_GRID_H

#include "common.h"

#define FGS_GRID_HIT 3
#define FGS_GRID_MISS 1
#define FGS_GRID_NEUTRAL 8   /* first observation starts from here */
#define FGS_GRID_OCC_MIN 10  /* >= : occupied */
#define FGS_GRID_FREE_MAX 7  /* <= : free (and > 0) */
#define FGS_GRID_FIELD_RADIUS 4
#define FGS_GRID_FIELD_SIGMA_8TH 14 /* kernel sigma: 1.75 cells, in 1/8 cell */
#define FGS_GRID_COARSE 4 /* coarse field: one cell per 4 x 4 cells */
/* Limits of a grid. Fixed build: cell coordinates are Q16.16 too, so a side
 * is at most 16384 cells and a cell at least 5 mm (a 65.5 m beam is then
 * 13107 cells: any point the core computes stays inside +-32768 cells). */
#if FGS_FIXED
#define FGS_GRID_MAX_SIDE 16384
#define FGS_GRID_MIN_RESOLUTION FGS_R(0.005)
#else
#define FGS_GRID_MAX_SIDE 32768
#define FGS_GRID_MIN_RESOLUTION FGS_R(0.001)
#endif
/* Tile layout: cells (nibbles), field, coarse counts, coarse field; rows
 * from y = 0. */
#define FGS_GRID_COARSE_SHIFT 2 /* log2 FGS_GRID_COARSE */
#define FGS_GRID_TILE_COARSE (FGS_GRID_TILE / FGS_GRID_COARSE) /* coarse cells a tile side */
#define FGS_GRID_TILE_FIELD ((size_t)FGS_GRID_TILE * FGS_GRID_TILE / 2u)  /* offset of the field */
#define FGS_GRID_TILE_COUNT (FGS_GRID_TILE_FIELD + (size_t)FGS_GRID_TILE * FGS_GRID_TILE)
#define FGS_GRID_TILE_CFIELD (FGS_GRID_TILE_COUNT + (size_t)FGS_GRID_TILE_COARSE * FGS_GRID_TILE_COARSE)
#define FGS_GRID_TILE_BYTES (FGS_GRID_TILE_CFIELD + (size_t)FGS_GRID_TILE_COARSE * FGS_GRID_TILE_COARSE)
#define FGS_GRID_MAX_TILES 65535u /* slots a pool can hold (uint16 directory, slot 0 the zero tile) */
/* Tiles across n cells. */
#define FGS_GRID_TILES_ACROSS(n) (((size_t)(n) + FGS_GRID_TILE - 1u) >> FGS_GRID_TILE_SHIFT)
/* Bytes of a w x h grid with a pool of `tiles` (valid arguments; the
 * functions below check them): alignment slack, directory, zero tile and
 * pool. A compile-time constant for constant arguments. */
#define FGS_GRID_TILED_BYTES(w, h, tiles) \
    (1u + 2u * FGS_GRID_TILES_ACROSS(w) * FGS_GRID_TILES_ACROSS(h) + ((size_t)(tiles) + 1u) * FGS_GRID_TILE_BYTES)
/* The same with a slot for every tile of the extent. */
#define FGS_GRID_BYTES(w, h) FGS_GRID_TILED_BYTES(w, h, FGS_GRID_TILES_ACROSS(w) * FGS_GRID_TILES_ACROSS(h))
#define FGS_GRID_KERNEL_TABLE (2 * (8 * FGS_GRID_FIELD_RADIUS + 8) * (8 * FGS_GRID_FIELD_RADIUS + 8) + 1)

typedef enum fgs_cell_state {
    FGS_CELL_UNKNOWN = 0,
    FGS_CELL_FREE = 1,
    FGS_CELL_OCCUPIED = 2
} fgs_cell_state;

typedef struct fgs_grid {
    uint8_t *mem;       /* the caller's buffer (mem_bytes of it are the grid's) */
    size_t mem_bytes;
    uint16_t *dir;      /* tiles_x * tiles_y slot numbers, rows from y = 0; 0 = no slot yet */
    uint8_t *pool;      /* tiles + 1 slots of FGS_GRID_TILE_BYTES; slot 0 stays all zero */
    uint32_t tiles;     /* slots for tiles */
    uint32_t tiles_used; /* slots taken */
    uint32_t tiles_full; /* cell and field writes dropped for want of a slot, since init */
    int32_t tiles_x;    /* tiles across the extent */
    int32_t tiles_y;
    int32_t tile_min_x, tile_min_y, tile_max_x, tile_max_y; /* box of tiles with a slot; min > max when none */
    int32_t coarse_width;  /* coarse cells: ceil(width / FGS_GRID_COARSE) */
    int32_t coarse_height;
    int32_t width;      /* cells */
    int32_t height;     /* cells */
    fgs_real resolution_m;
    fgs_real origin_x;  /* world position of cell (0,0)'s lower-left corner */
    fgs_real origin_y;
    int32_t seen_min_x, seen_min_y, seen_max_x, seen_max_y; /* bounding box of seen cells; min > max when none */
    uint32_t occupied;  /* cells currently occupied */
    uint8_t kernel[FGS_GRID_KERNEL_TABLE]; /* field value by squared distance, 1/8-cell units */
} fgs_grid;

typedef struct fgs_grid_update_stats {
    uint32_t beams_used;    /* beams traced */
    uint32_t beams_clipped; /* beams cut at the map edge */
    uint32_t beams_none;    /* no-return beams, not traced */
    uint32_t writes_dropped; /* cell and field writes dropped: no tile slot left (tiles_full grew by this) */
} fgs_grid_update_stats;

/* Bytes of caller storage for a width x height grid with a slot for each
 * of its tiles (0 if a side is not 1..FGS_GRID_MAX_SIDE or the extent has
 * more than FGS_GRID_MAX_TILES tiles). */
FGS_API size_t fgs_grid_bytes_needed(int32_t width, int32_t height);
/* Bytes for a width x height extent with a pool of `tiles` slots (0 on a bad
 * side, tiles 0 or above FGS_GRID_MAX_TILES); a pool larger than the
 * extent's tile count is cut to it. */
FGS_API size_t fgs_grid_tiled_bytes_needed(int32_t width, int32_t height, uint32_t tiles);

/* Initialises an empty grid over buf; origin is the world position of the
 * map's lower-left corner (origin->theta ignored). FGS_ERR_SIZE if bytes is
 * short, FGS_ERR_ARG on a bad size or a resolution below
 * FGS_GRID_MIN_RESOLUTION. */
FGS_API fgs_result fgs_grid_init(fgs_grid *g, void *buf, size_t bytes, int32_t width, int32_t height,
                                 fgs_real resolution_m, const fgs_pose *origin);

/* The same over a buffer the caller guarantees is all zero (static
 * storage, calloc): nothing is written, so map pages never seen stay
 * untouched (and off a host's resident memory). */
FGS_API fgs_result fgs_grid_init_zeroed(fgs_grid *g, void *buf, size_t bytes, int32_t width, int32_t height,
                                        fgs_real resolution_m, const fgs_pose *origin);

/* A grid over a pool of `tiles` slots (fgs_grid_tiled_bytes_needed); the
 * zeroed variant as fgs_grid_init_zeroed. Same errors as fgs_grid_init,
 * FGS_ERR_ARG also for tiles 0 or above FGS_GRID_MAX_TILES. */
FGS_API fgs_result fgs_grid_init_tiled(fgs_grid *g, void *buf, size_t bytes, int32_t width, int32_t height,
                                       uint32_t tiles, fgs_real resolution_m, const fgs_pose *origin);
FGS_API fgs_result fgs_grid_init_tiled_zeroed(fgs_grid *g, void *buf, size_t bytes, int32_t width, int32_t height,
                                              uint32_t tiles, fgs_real resolution_m, const fgs_pose *origin);

/* Forgets every observation and gives every slot back (keeps geometry,
 * storage and tiles_full). */
FGS_API void fgs_grid_clear(fgs_grid *g);

/* World -> cell; returns false (cell still written) when outside the map. */
FGS_API bool fgs_grid_world_to_cell(const fgs_grid *g, fgs_real x, fgs_real y, int32_t *ix, int32_t *iy);
/* (v - origin) * inv_cell: a world coordinate in cells of size 1 / inv_cell,
 * saturated to +-FGS_GRID_MAX_SIDE (a point that far is off every map), so
 * sums with beam lengths never overflow in the fixed build. */
FGS_API fgs_real fgs_grid_cell_coord(fgs_real v, fgs_real origin, fgs_real inv_cell);
/* Centre of a cell in world coordinates. */
FGS_API void fgs_grid_cell_to_world(const fgs_grid *g, int32_t ix, int32_t iy, fgs_real *x, fgs_real *y);

/* Evidence counter 0..15 (0 = never seen); 0 outside the map. */
FGS_API uint8_t fgs_grid_get(const fgs_grid *g, int32_t ix, int32_t iy);
/* Sets a counter directly (tests, snapshot loading); keeps the field and
 * bounding box consistent. FGS_ERR_ARG outside the map or value > 15,
 * FGS_ERR_FULL when the cell's tile has no slot and none is left (counted in
 * tiles_full; setting 0 there is a no-op). */
FGS_API fgs_result fgs_grid_set(fgs_grid *g, int32_t ix, int32_t iy, uint8_t value);
/* Sets a field byte directly (snapshot loading: a stored field replaces
 * the recomputed one). FGS_ERR_ARG outside the map, FGS_ERR_FULL as
 * fgs_grid_set. */
FGS_API fgs_result fgs_grid_set_field(fgs_grid *g, int32_t ix, int32_t iy, uint8_t value);
FGS_API fgs_cell_state fgs_grid_state(const fgs_grid *g, int32_t ix, int32_t iy);
/* Likelihood field byte; 0 outside the map. */
FGS_API uint8_t fgs_grid_field(const fgs_grid *g, int32_t ix, int32_t iy);
/* Coarse field byte of coarse cell (cx, cy) and its count of occupied
 * cells; 0 outside. */
FGS_API uint8_t fgs_grid_coarse_field(const fgs_grid *g, int32_t cx, int32_t cy);
FGS_API uint8_t fgs_grid_coarse_count(const fgs_grid *g, int32_t cx, int32_t cy);
/* Whether the tile holding cell (ix, iy) has a slot (false outside). */
FGS_API bool fgs_grid_tile_present(const fgs_grid *g, int32_t ix, int32_t iy);

/* One hit at a cell / one pass-through: the primitives of the ray update. */
FGS_API void fgs_grid_hit(fgs_grid *g, int32_t ix, int32_t iy);
FGS_API void fgs_grid_miss(fgs_grid *g, int32_t ix, int32_t iy);

/* Integrates a scan taken at robot pose `pose`: every returned beam marks the
 * cells from the laser to its end free and the end cell hit. stats may be
 * NULL. FGS_ERR_ARG on NULL or a bad pose. */
FGS_API fgs_result fgs_grid_add_scan(fgs_grid *g, const fgs_pose *pose, const fgs_scan *scan,
                                     fgs_grid_update_stats *stats);

/* Marks only the end points of a scan as hits (no free space traced): a
 * fast local map for verifying a loop closure. */
FGS_API fgs_result fgs_grid_add_hits(fgs_grid *g, const fgs_pose *pose, const fgs_scan *scan);

#endif /* FGS_GRID_H */

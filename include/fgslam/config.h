/*
 * fgslam compile-time configuration: the number type and every capacity.
 *
 * Each option can be overridden with -DNAME=VALUE (or by editing this file).
 * Capacities are what static storage is sized by; the byte cost of each is
 * given beside it so a board can budget RAM. Run-time sizes (map width and
 * height, keyframe count) come from the caller's buffer, see slam.h.
 */
#ifndef FGS_CONFIG_H
#define FGS_CONFIG_H

#define FGS_VERSION_MAJOR 0
#define FGS_VERSION_MINOR 1
#define FGS_VERSION_PATCH 0
#define FGS_VERSION_STRING "0.1.0"

/* ---- Number type --------------------------------------------------------
 * FGS_FIXED 0: fgs_real is float (PC104 x87, Cortex-M4F).
 * FGS_FIXED 1: fgs_real is int32 Q16.16 (boards without an FPU).
 */
#if !defined(FGS_FIXED)
#define FGS_FIXED 0
#endif
#if FGS_FIXED != 0 && FGS_FIXED != 1
#error "FGS_FIXED must be 0 (float) or 1 (Q16.16)"
#endif

/* FGS_LIBM (float build only): 1 takes sin, cos, atan2, sqrt and floor from
 * the C library (hosted default: correctly rounded, and what the reference
 * results were produced with); 0 uses the core's own polynomials and links
 * no libm at all (default when freestanding, i.e. -ffreestanding). The fixed
 * build never uses libm. */
#if !defined(FGS_LIBM)
#if defined(__STDC_HOSTED__) && __STDC_HOSTED__ && !FGS_FIXED
#define FGS_LIBM 1
#else
#define FGS_LIBM 0
#endif
#endif

/* ---- Laser scans --------------------------------------------------------- */
/* Beams per scan (LMS200: 101..401, 181, 361; URG: 682). Cost: 2 bytes per
 * beam per stored keyframe, plus ~16 bytes per beam of per-scan work state. */
#if !defined(FGS_MAX_BEAMS)
#define FGS_MAX_BEAMS 721
#endif

/* ---- Fuzzy engine (fuzzy.h) ---------------------------------------------- */
#if !defined(FGS_FUZZY_MAX_VARS)
#define FGS_FUZZY_MAX_VARS 12 /* inputs + outputs of one engine */
#endif
#if !defined(FGS_FUZZY_MAX_TERMS)
#define FGS_FUZZY_MAX_TERMS 7 /* terms per variable */
#endif
#if !defined(FGS_FUZZY_MAX_RULES)
#define FGS_FUZZY_MAX_RULES 128 /* rules per engine: ~24 bytes each */
#endif
#if !defined(FGS_FUZZY_MAX_RESOLUTION)
#define FGS_FUZZY_MAX_RESOLUTION 1000 /* centroid points: no storage cost */
#endif

/* ---- Island GA (ga.h) ---------------------------------------------------- */
#if !defined(FGS_GA_MAX_POP)
#define FGS_GA_MAX_POP 256 /* chromosomes: 24 bytes each, x3 working sets */
#endif
#if !defined(FGS_GA_MAX_ISLANDS)
#define FGS_GA_MAX_ISLANDS 16
#endif
#if !defined(FGS_GA_MEMO)
#define FGS_GA_MEMO 1024 /* scored poses one GA run remembers (power of two, 0 = none): 16 bytes each */
#endif
#if !defined(FGS_KEYFRAME_ELITE)
#define FGS_KEYFRAME_ELITE 8 /* terminating-generation chromosomes kept per keyframe */
#endif

/* ---- Loop closure (graph.h, loop.h) -------------------------------------- */
#if !defined(FGS_GRAPH_MAX_EDGES)
#define FGS_GRAPH_MAX_EDGES 512 /* loop edges: 32 bytes each */
#endif
#if !defined(FGS_LOOP_MAP_CELLS)
#define FGS_LOOP_MAP_CELLS 256 /* side of the local map loops are verified in: 1.6 bytes/cell */
#endif

/* ---- Map tiles (grid.h) ------------------------------------------------- */
/* The grid stores its cells in square tiles of 2^FGS_GRID_TILE_SHIFT cells a
 * side, taken from the caller's buffer as scans reach them. 6 (64 cells,
 * 3.2 m at 5 cm): 6656 bytes a tile (1.5 bytes a cell + 2 bytes per 4 x 4
 * cells for the coarse field), plus 2 bytes of directory per tile of the
 * map's extent. Smaller tiles follow the explored area closer and cost
 * more directory; 3..8. */
#if !defined(FGS_GRID_TILE_SHIFT)
#define FGS_GRID_TILE_SHIFT 6
#endif
#if FGS_GRID_TILE_SHIFT < 3 || FGS_GRID_TILE_SHIFT > 8
#error "FGS_GRID_TILE_SHIFT must be 3..8"
#endif
#define FGS_GRID_TILE (1 << FGS_GRID_TILE_SHIFT) /* cells a tile side */

#endif /* FGS_CONFIG_H */

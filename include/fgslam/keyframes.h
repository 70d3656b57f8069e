/*
 * fgs_kf: the keyframe store: every keyframe of a run, its scan, its pose,
 * and a spatial index, in the caller's buffer. Registration adds to it and
 * renders its recent keyframes; loop closure looks old ones up by place and
 * rebuilds the map from it. Neither owns it: both use this module.
 *
 * Usage:
 *   size_t n = fgs_kf_bytes_needed(4096);     // caller owns storage
 *   fgs_kf_store st;  fgs_kf_init(&st, buf, n, 4096);
 *   fgs_keyframe *k = fgs_kf_push(&st);        // NULL when full: fgs_kf_thin
 *   ... fill k (pose, ranges into k->range_mm) ..., fgs_kf_index_add(&st);
 *   fgs_kf_query q; uint32_t i;
 *   fgs_kf_query_start(&st, &pose, radius, &q);
 *   while (fgs_kf_query_next(&st, &q, &i)) ... fgs_kf_at(&st, i) ...
 *
 * Keyframes are kept oldest first, ids strictly increasing (an id is the
 * scan index the keyframe came from), so fgs_kf_find is a binary search.
 * The index hashes keyframe positions into FGS_KF_CELL_M square cells; after
 * poses move (a loop correction) fgs_kf_reindex rebuilds it, O(count).
 *
 * A full store is never overwritten. fgs_kf_thin drops keyframes whose
 * place other keyframes cover, oldest first: first those with at least
 * FGS_KF_THIN_COVER others within FGS_KF_THIN_RADIUS_M and
 * FGS_KF_THIN_ANGLE_RAD (a place visited again and again), else those with
 * one within twice, then four times that radius (a path kept at a coarser
 * spacing); what covers a dropped keyframe is kept. The map they drew is
 * drawn by those others too. The first keyframe and the newest keep_newest
 * are never dropped; when nothing can be, the store stays full and the
 * caller counts the keyframes it could not add.
 *
 * Memory: fgs_kf_bytes_needed(n) = n * (sizeof(fgs_keyframe) + 2 *
 * FGS_MAX_BEAMS + 8) + slack: about 1.7 KiB a keyframe at the defaults.
 */
#ifndef FGS_KEYFRAMES_H
#define FGS_KEYFRAMES_H

#include "common.h"
#include "ga.h"
#include "graph.h"
#include "grid.h"

#define FGS_KF_CELL_M FGS_R(2.0)       /* spatial index cell */
#define FGS_KF_THIN_RADIUS_M FGS_R(0.5)
#define FGS_KF_THIN_ANGLE_RAD FGS_DEG(30.0)
#define FGS_KF_THIN_COVER 3
#define FGS_KF_NONE UINT32_MAX

typedef struct fgs_keyframe {
    uint32_t id;                /* scan index since init */
    fgs_pose pose;              /* current estimate (corrected after a loop) */
    fgs_pose odom;              /* odometry pose the scan came with */
    int64_t stamp_us;
    uint16_t generations;       /* GA terminating generation */
    int32_t fitness;
    uint16_t elite_count;
    fgs_ga_chromosome elite[FGS_KEYFRAME_ELITE]; /* terminating generation's best */
    fgs_pose rel_prev;          /* pose in the previous keyframe's frame, as registered */
    fgs_real path_m;            /* path length from the first keyframe */
    fgs_real heading_sum_rad;   /* summed heading changes (unwrapped), thesis 3.5.3 */
    uint16_t count;             /* scan geometry */
    fgs_real angle_min_rad;
    fgs_real angle_step_rad;
    fgs_real range_max_m;
    fgs_pose mount;
    uint16_t *range_mm;         /* count ranges, inside the caller's buffer */
    uint8_t thin;               /* fgs_kf_thin's mark */
    bool in_map;                /* drawn into the map (a rebuild re-adds those that are not) */
} fgs_keyframe;

typedef struct fgs_kf_store {
    fgs_keyframe *kf;           /* count keyframes, oldest first */
    uint32_t *next;             /* index chain per bucket */
    uint32_t *bucket;           /* first keyframe index per hash bucket */
    uint32_t buckets;           /* power of two */
    uint32_t capacity;
    uint32_t count;
    uint32_t thinned;           /* keyframes dropped by fgs_kf_thin */
} fgs_kf_store;

typedef struct fgs_kf_query {
    fgs_pose at;
    fgs_real radius_m;
    int32_t cx0, cx1, cy0, cy1, cx, cy;
    uint32_t link;
} fgs_kf_query;

/* Bytes for a store of `capacity` keyframes (0 when capacity is 0). */
FGS_API size_t fgs_kf_bytes_needed(uint32_t capacity);
/* FGS_ERR_ARG on NULL or capacity 0, FGS_ERR_SIZE if bytes is short. */
FGS_API fgs_result fgs_kf_init(fgs_kf_store *st, void *buf, size_t bytes, uint32_t capacity);
FGS_API uint32_t fgs_kf_count(const fgs_kf_store *st);
/* Keyframe i (0 = oldest); NULL past the end. */
FGS_API fgs_keyframe *fgs_kf_at(const fgs_kf_store *st, uint32_t i);
FGS_API const fgs_keyframe *fgs_kf_newest(const fgs_kf_store *st);
/* Index of the keyframe with this id, FGS_KF_NONE if the store holds none. */
FGS_API uint32_t fgs_kf_find(const fgs_kf_store *st, uint32_t id);
/* The slot after the newest (ranges storage attached, nothing else set);
 * NULL when the store is full. Call fgs_kf_index_add once it is filled. */
FGS_API fgs_keyframe *fgs_kf_push(fgs_kf_store *st);
FGS_API void fgs_kf_index_add(fgs_kf_store *st);
/* Rebuilds the spatial index from the current poses. */
FGS_API void fgs_kf_reindex(fgs_kf_store *st);
/* Keyframes whose position lies within radius of at (any order). */
FGS_API void fgs_kf_query_start(const fgs_kf_store *st, const fgs_pose *at, fgs_real radius_m, fgs_kf_query *q);
FGS_API bool fgs_kf_query_next(const fgs_kf_store *st, fgs_kf_query *q, uint32_t *index);
/* Drops up to `want` covered keyframes, never the first nor the newest
 * `keep_newest`; the successor of each takes over its chain edge, and its
 * loop edges in g (may be NULL) are re-anchored there. Returns how many
 * were dropped. */
FGS_API uint32_t fgs_kf_thin(fgs_kf_store *st, uint32_t want, uint32_t keep_newest, fgs_graph *g);
/* A keyframe as a scan (geometry and ranges); out must hold FGS_MAX_BEAMS. */
FGS_API void fgs_kf_scan(const fgs_keyframe *k, fgs_scan *out);
/* The other way: a scan's geometry, stamp and ranges into keyframe k. */
FGS_API void fgs_kf_set_scan(fgs_keyframe *k, const fgs_scan *scan);
/* Adds the end points (hits only) of keyframes [from, to) within radius_m
 * of center (radius 0: all of them) to g. scratch: a scan buffer. */
FGS_API void fgs_kf_render_hits(const fgs_kf_store *st, uint32_t from, uint32_t to, const fgs_pose *center,
                                fgs_real radius_m, fgs_grid *g, fgs_scan *scratch);
/* A local map: g emptied and centred on center (origin moved; its size
 * stays), then fgs_kf_render_hits of keyframes [from, to). */
FGS_API void fgs_kf_local_map(const fgs_kf_store *st, uint32_t from, uint32_t to, const fgs_pose *center,
                              fgs_real radius_m, fgs_grid *g, fgs_scan *scratch);

#endif /* FGS_KEYFRAMES_H */

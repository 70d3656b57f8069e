/*
 * fgs_slam: one registration step per scan: odometry delta -> Fuzzy
 * Predictor -> island GA -> map update, plus the keyframe store a later
 * correction rebuilds the map from.
 *
 * Usage:
 *   fgs_slam_config cfg; fgs_slam_config_default(&cfg);
 *   cfg.map_tiles = 1024;      // map tiles the buffer holds (grid.h)
 *   static uint8_t mem[...];   // >= fgs_slam_bytes_needed(&cfg)
 *   static fgs_slam slam;      // ~ 250 KiB of work state: make it static
 *   fgs_slam_init(&slam, &cfg, mem, sizeof mem);
 *   for each scan: fgs_slam_update(&slam, &odometry_pose, &scan, &pose);
 *   fgs_slam_map(&slam) is the occupancy grid.
 *   fgs_slam_last_step(&slam): what the last update did; fgs_slam_get_stats:
 *   counters since init (keyframes thinned, map tiles, loops closed).
 *
 * The first scan seeds the map with the robot at the origin of the map frame
 * (the map's centre); every later pose is in that frame. A rejected input
 * (NaN, odometry that jumps further than cfg.max_step_m) returns
 * FGS_ERR_RANGE and leaves the map and the pose as they were. After a jump,
 * a reading near the old odometry continues from it (a spike); a reading near
 * the jumped value re-anchors the odometry there (a reset of the robot's
 * counters), so one bad packet never blocks the updates that follow.
 *
 * Keyframes: every scan is registered and gets a pose, but only a scan
 * after the robot moved keyframe_m or turned keyframe_rad since the last
 * keyframe (or whose registration moved it loop.snap_m off the odometry's
 * prediction) is stored and written into the map. Every other scan's pose
 * is kept relative to its keyframe (step info anchor_id, anchor_rel), so a
 * loop correction moves it too: fgs_slam_scan_pose gives its final pose.
 *
 * Memory: the caller's buffer holds the grid, the keyframe store
 * (fgs_kf_bytes_needed: about 2 * FGS_MAX_BEAMS + 260 bytes each) and the
 * pose graph's nodes (44 bytes a keyframe). The grid covers map_width x
 * map_height cells (the extent: 819 m square by default) but stores only
 * the tiles scans reach, up to map_tiles of FGS_GRID_TILE_BYTES (6656 at
 * 64 x 64 cells: 3.2 m square at 5 cm); when they are all taken the map
 * goes on in them and the grid counts what it drops (fgs_slam_map()->
 * tiles_full, fgs_slam_step_info.map.writes_dropped).
 */
#ifndef FGS_SLAM_H
#define FGS_SLAM_H

#include "common.h"
#include "ga.h"
#include "grid.h"
#include "keyframes.h"
#include "loop.h"
#include "predictor.h"

typedef struct fgs_slam_config {
    int32_t map_width;          /* cells: the map's extent (robot at its centre) */
    int32_t map_height;
    uint32_t map_tiles;         /* tile slots in the buffer (grid.h), 1..FGS_GRID_MAX_TILES; 0: every tile of the extent */
    fgs_real resolution_m;
    uint32_t keyframes;         /* keyframe store capacity (full: fgs_kf_thin's policy, never overwritten) */
    fgs_real keyframe_m;        /* a scan becomes a keyframe when the robot moved this far ... */
    fgs_real keyframe_rad;      /* ... or turned this much since the last keyframe */
    uint32_t seed;              /* GA random seed */
    bool odometry_only;         /* map at the odometry poses, no search */
    bool zeroed_buffer;         /* the caller's buffer is all zero (static or calloc): init skips clearing it */
    fgs_real max_step_m;        /* a larger odometry jump is rejected */
    fgs_real min_match;         /* match share at or above which the predictor resets */
    uint16_t fitness_beams;     /* beams the fitness uses at most (stride chosen per scan) ... */
    uint16_t search_beams;      /* ... and the GA's generations (fewer: cheaper), the polish all of them */
    int32_t prior_weight;       /* motion prior (fitness units) at prior_sigma from the odometry; 0 = off */
    fgs_real prior_sigma_m;     /* a weak tie-breaker, not the predictor's radii: */
    fgs_real prior_sigma_rad;   /* it must not pull a good match back to odometry */
    /* Recovery (an unrecorded push, thesis test 1): when the best match of
     * the regular search is below recover_match, a second GA starts from a
     * cloud of recover_r_s / recover_r_theta around the odometry with coarse
     * fitness and wider mutations; its result is kept if it matches better. */
    fgs_real recover_match;     /* 0 disables recovery */
    fgs_real recover_contradiction; /* ... and at least this share of end points on known-free space */
    fgs_real recover_r_s_m;
    fgs_real recover_r_theta_rad;
    uint16_t recover_beams;     /* beams of the coarse fitness */
    fgs_real turn_check_match;  /* below it, headings +-45 deg around the best pose are tried */
    fgs_real write_min_match;   /* below it (and contradicting free space) a scan is not written to the map */
    /* Second opinion (a push the odometry prior held back): below
     * shift_match, where the recovery is not tried, its all-round sweep runs
     * anyway (and stops there when its best basin is the registered pose's:
     * nothing to give a second opinion on). A pose turned less than
     * shift_turn from the registered one is taken when it matches shift_gain
     * better with no more contradiction; one turned further by the
     * recovery's own rule. 0 disables it. A pose
     * either takes must also fit the last shift_recent scans at least as
     * well as the registered pose (0: no such check): an old part of the map
     * that drifted from the recent scans is the loop closure's to correct.
     * A second opinion that moves the pose 0.25 m or more with (almost) no
     * turn (under 5 deg) must fit them shift_recent_margin better: a push
     * moves the robot off the recent scans' map, while a jump the recent
     * scans cannot tell from the registered pose came from older map. */
    fgs_real shift_match;
    fgs_real shift_gain;
    fgs_real shift_turn_rad;
    uint16_t shift_recent;
    fgs_real shift_recent_margin;
    /* When the recovery's pose turns over 90 deg from the last registered
     * heading (a corridor the wrong way round, mostly: a push turns the robot
     * 40 deg at most), the best pose within 90 deg is taken instead if it
     * matches at most this much less. */
    fgs_real recover_near_slack;
    fgs_predictor_config predictor;
    fgs_ga_config ga;
    fgs_loop_config loop;
} fgs_slam_config;

typedef struct fgs_slam_step_info {
    uint32_t id;                /* scan index */
    fgs_pose pose;              /* registered pose */
    fgs_pose predicted;         /* odometry's prediction, where the search started */
    fgs_prediction prediction;
    uint16_t samples;           /* initial population size */
    uint16_t generations;
    uint32_t evaluations;
    int32_t best_fitness;
    fgs_real match;             /* share of beams ending on mapped structure, 0..1 */
    bool recovery_tried;        /* the regular match was poor */
    bool recovered;             /* the recovery search's pose was taken */
    bool map_skipped;           /* the scan contradicted the map and was not written into it */
    bool keyframe;              /* the scan became a keyframe (and went into the map) */
    uint32_t anchor_id;         /* the keyframe this scan's pose is kept relative to ... */
    fgs_pose anchor_rel;        /* ... and the pose in that keyframe's frame: fgs_slam_scan_pose */
    fgs_grid_update_stats map;  /* what the map update did */
    fgs_loop_event loop;        /* loop closure this scan */
} fgs_slam_step_info;

/* Counters since fgs_slam_init (fgs_slam_get_stats). */
typedef struct fgs_slam_stats {
    uint32_t scans;             /* updates accepted */
    uint32_t rejected;          /* updates refused for absurd odometry (FGS_ERR_RANGE) */
    uint32_t keyframes;         /* keyframes in the store now (fgs_slam_keyframe_count) ... */
    uint32_t keyframe_capacity; /* ... of cfg.keyframes */
    uint32_t keyframes_thinned; /* dropped from the full store as covered by others (keyframes.h) */
    uint32_t keyframes_refused; /* not stored: the store was full and nothing in it was covered */
    uint32_t map_tiles;         /* tile slots of the map (cfg.map_tiles, cut to the extent) ... */
    uint32_t map_tiles_used;    /* ... taken */
    uint32_t map_writes_dropped; /* cell and field writes dropped for want of a tile slot */
    fgs_loop_stats loop;        /* loop candidates, verdicts and corrections (loop.h) */
} fgs_slam_stats;

/* The SLAM state: ~250 KiB at the default capacities (Memory, above),
 * allocated by the caller, best static. Its fields are no API (the layout
 * is in internal/slam_state.h only so that the type is complete): read it
 * through the functions below. */
typedef struct fgs_slam fgs_slam;
#include "internal/slam_state.h"

FGS_API void fgs_slam_config_default(fgs_slam_config *cfg);
/* 0 when the configuration is invalid. */
FGS_API size_t fgs_slam_bytes_needed(const fgs_slam_config *cfg);
FGS_API fgs_result fgs_slam_init(fgs_slam *s, const fgs_slam_config *cfg, void *buf, size_t bytes);
/* Registers one scan taken at odometry pose `odom` (any frame; only deltas
 * are used). pose_out (may be NULL) gets the estimate in the map frame. */
FGS_API fgs_result fgs_slam_update(fgs_slam *s, const fgs_pose *odom, const fgs_scan *scan, fgs_pose *pose_out);
FGS_API const fgs_grid *fgs_slam_map(const fgs_slam *s);
/* Details of the last accepted update. */
FGS_API const fgs_slam_step_info *fgs_slam_last_step(const fgs_slam *s);
/* Keyframes in the store, 0 = oldest. NULL past the end. */
FGS_API uint32_t fgs_slam_keyframe_count(const fgs_slam *s);
FGS_API const fgs_keyframe *fgs_slam_keyframe(const fgs_slam *s, uint32_t i);
/* The current (corrected) pose of a scan from its step info's anchor_id and
 * anchor_rel: the anchor keyframe's pose composed with the relative pose.
 * FGS_ERR_STATE when the store no longer holds that keyframe (thinned): the
 * caller keeps the pose it had. */
FGS_API fgs_result fgs_slam_scan_pose(const fgs_slam *s, uint32_t anchor_id, const fgs_pose *anchor_rel,
                                      fgs_pose *out);
/* Runs any loop correction and map rebuild still pending to the end (before
 * saving or exporting the map, or at the end of a log). */
FGS_API void fgs_slam_finish(fgs_slam *s);
/* True while a correction or rebuild is under way (the map is partial). */
FGS_API bool fgs_slam_busy(const fgs_slam *s);
/* Surface type for the following scans (0 slippery .. 1 rough). */
FGS_API fgs_result fgs_slam_set_surface(fgs_slam *s, fgs_real surface);
/* The counters since init into *out (both must not be NULL). */
FGS_API void fgs_slam_get_stats(const fgs_slam *s, fgs_slam_stats *out);
/* The Fuzzy Predictor the step uses (s must not be NULL): after
 * fgs_slam_init, give it another model with fgs_predictor_set_engine or
 * fgs_predictor_load (predictor.h). */
FGS_API fgs_predictor *fgs_slam_predictor(fgs_slam *s);

#endif /* FGS_SLAM_H */

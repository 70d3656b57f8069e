/*
 * NOT API: the layout of fgs_slam, here only so that a program can allocate
 * one itself (static fgs_slam slam;) with no heap. Every field may change,
 * move or go in any release; nothing outside the library reads or writes
 * them. What a program needs of the state is in slam.h: fgs_slam_last_step,
 * fgs_slam_map, fgs_slam_keyframe, fgs_slam_get_stats, fgs_slam_predictor.
 * Included by slam.h; never include it yourself.
 */
#ifndef FGS_INTERNAL_SLAM_STATE_H
#define FGS_INTERNAL_SLAM_STATE_H

#include "../fitness.h"
#include "../ga.h"
#include "../graph.h"
#include "../grid.h"
#include "../keyframes.h"
#include "../loop.h"
#include "../predictor.h"

/* the local map's buffer: a fully backed FGS_LOOP_MAP_CELLS square grid */
#define FGS_LOOP_MAP_BYTES FGS_GRID_BYTES(FGS_LOOP_MAP_CELLS, FGS_LOOP_MAP_CELLS)

typedef enum fgs_loop_phase {
    FGS_LOOP_IDLE = 0,
    FGS_LOOP_RELAX = 1,
    FGS_LOOP_BACKWARD = 2,
    FGS_LOOP_REBUILD = 3
} fgs_loop_phase;

/* Loop-closure state, see loop.h. */
typedef struct fgs_slam_loop {
    fgs_graph graph;
    fgs_graph_nodes nodes;      /* relaxation work copy of the keyframe poses (caller's buffer) */
    fgs_fitness fitness;        /* the loop's own fitness objects: the registration's stay as they were */
    fgs_fitness coarse;
    fgs_pose samples[FGS_GA_MAX_POP];
    fgs_loop_phase phase;
    uint16_t sweeps_left;
    uint32_t cursor;            /* backward correction position (node index) */
    uint32_t loop_from;         /* node indices of the loop being corrected */
    uint32_t loop_to;
    uint32_t rebuild_next;      /* next keyframe index the rebuild's pass looks at (FGS_KF_NONE: done) */
    bool pending;
    uint32_t pending_scan;
    uint32_t pending_match;
    fgs_pose pending_correction;
    uint32_t last_verify;       /* keyframes_seen at the last verification */
    uint32_t keyframes_seen;    /* keyframes since init */
    fgs_loop_stats stats;
} fgs_slam_loop;

struct fgs_slam {
    fgs_slam_config cfg;
    fgs_grid grid;
    fgs_predictor predictor;
    fgs_fitness fitness;
    fgs_fitness coarse;         /* few beams, for the recovery search */
    fgs_ga_workspace ga;
    fgs_rng rng;
    fgs_pose samples[FGS_GA_MAX_POP];
    fgs_kf_store kf;            /* every keyframe, inside the caller's buffer */
    uint32_t kf_refused;        /* keyframes not stored: the store was full and nothing in it covered */
    uint32_t last_kf_id;        /* the newest keyframe's id (the anchor of the scans after it) */
    uint32_t scans;             /* scans accepted */
    fgs_pose pose;              /* last registered pose */
    fgs_pose last_odom;
    int64_t last_stamp_us;
    fgs_pose jump_odom;         /* odometry of the last rejected jump */
    bool jump_pending;
    uint32_t rejected;          /* updates refused for absurd odometry */
    fgs_slam_step_info last;
    /* scratch of the registration and the loop closure alike, each renders
     * it before use: a local map of a few keyframes, and a keyframe's scan */
    fgs_grid local;
    uint8_t local_mem[FGS_LOOP_MAP_BYTES];
    fgs_scan scan;
    fgs_slam_loop loop;
};

#endif /* FGS_INTERNAL_SLAM_STATE_H */

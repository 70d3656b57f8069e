/*
 * fgs_loop: loop closure for fgs_slam: detection, verification, correction
 * and map rebuild, all in bounded slices of work per scan.
 *
 * Detection (cfg.detector):
 *  - FGS_LOOP_DETECT_HEADING, the thesis' detector (3.5.3): along the graph
 *    of registered poses, the heading changes summed since an earlier node m
 *    lie in (250, 300] deg ("possibly closing") and the distance to m has
 *    fallen over the last scans ("certainly closing"). Blind to a corridor
 *    walked back and forth and to nested loops, as the thesis says.
 *  - FGS_LOOP_DETECT_GEOMETRIC: an earlier keyframe, not among the recent
 *    ones (min_gap keyframes and min_path_m of travel back), within reach of
 *    the current pose (reach grows with the path travelled since it).
 * Either way the candidate is verified: the current scan is matched against
 * a local map rendered from the old keyframes around the candidate only
 * (the coarse sweep, then the GA), over the wider region. It is accepted
 * when the match is strong (>= min_match), unambiguous (no second basin
 * scoring within `ambiguity` of the best) and the same correction is found
 * on two consecutive verified scans. Rejections are counted by reason.
 *
 * Correction (cfg.correction):
 *  - FGS_LOOP_CORRECT_GRAPH: the loop edge joins the pose graph (graph.h);
 *    the error is spread along the chain, then Gauss-Seidel sweeps run,
 *    sweeps_per_step per scan.
 *  - FGS_LOOP_CORRECT_BACKWARD, the thesis' backward correction: after the
 *    spread, each pose of the loop, newest first, is searched again by the
 *    GA starting from its remembered terminating generation, against a local
 *    map of its neighbours on the loop (one pose per scan).
 * Then the grid is cleared and rebuilt from the stored keyframes,
 * rebuild_per_step keyframes per scan: in each step those still missing
 * within rebuild_near_m of where the robot is then (the next scans are
 * matched there, and the robot moves on while the rebuild runs), then the
 * rest, newest first; the first
 * slice in the step that clears, so no scan is matched against an empty map
 * (that step does its last sweeps or pose search and one slice).
 * fgs_slam_finish runs what is left at once.
 */
#ifndef FGS_LOOP_H
#define FGS_LOOP_H

#include "common.h"

typedef enum fgs_loop_detector {
    FGS_LOOP_DETECT_GEOMETRIC = 1,
    FGS_LOOP_DETECT_HEADING = 2,
    FGS_LOOP_DETECT_BOTH = 3
} fgs_loop_detector;

typedef enum fgs_loop_correction {
    FGS_LOOP_CORRECT_GRAPH = 0,
    FGS_LOOP_CORRECT_BACKWARD = 1
} fgs_loop_correction;

typedef struct fgs_loop_config {
    bool enabled;
    fgs_loop_detector detector;
    fgs_loop_correction correction;
    uint16_t min_gap;           /* keyframes back before one is a candidate */
    fgs_real min_path_m;        /* and at least this much travel back */
    fgs_real reach_m;           /* candidate radius at zero travel ... */
    fgs_real reach_per_m;       /* ... growing with the travel since it ... */
    fgs_real reach_max_m;       /* ... up to this */
    fgs_real search_rad;        /* heading range of the verification search */
    uint16_t verify_every;      /* scans between verifications of the same loop */
    uint16_t verify_after_ok;   /* extra scans of rest after a loop that needed no correction */
    uint16_t render_keyframes;  /* old keyframes either side of the candidate in the local map */
    fgs_real render_radius_m;
    fgs_real min_match;         /* share of beams on the old structure */
    fgs_real confirm_slack;     /* ... less this for the scan that confirms a pending correction */
    fgs_real ambiguity;         /* a second basin scoring >= this share of the best rejects */
    fgs_real min_self_constraint; /* the scan's self-fit must fall by this share when shifted 0.3 m (corridors) */
    fgs_real agree_m;           /* two consecutive corrections agree within ... */
    fgs_real agree_rad;
    fgs_real min_correction_m;  /* smaller corrections add the edge but move nothing */
    fgs_real min_correction_rad;
    fgs_real weight;            /* loop edge weight against one chain edge */
    uint16_t joint_keyframes;   /* the last keyframes that must fit the old map at the correction ... */
    fgs_real joint_gain;        /* ... with a mean match this much better than without it */
    uint16_t sweeps;            /* relaxation sweeps per correction */
    uint16_t sweeps_per_step;
    uint16_t rebuild_per_step;  /* keyframes re-added to the map per scan ... */
    fgs_real rebuild_near_m;    /* ... those within this of the robot first */
    /* A registration that lands this far from the odometry's prediction,
     * near keyframes at least min_gap back, has closed a loop itself (the
     * scan found the old map): the jump is spread along the loop like a
     * verified correction instead of staying one kink. 0 = off. */
    fgs_real snap_m;
    fgs_real snap_max_rad;      /* a jump that also turns more is a turn re-registered, not drift */
    fgs_real snap_push_margin;  /* a push: the scan fits the recent keyframes this much better where it jumped */
    fgs_real snap_min_match;    /* the old keyframes' map must fit the jumped pose this well ... */
    fgs_real snap_gain;         /* ... and this much better than the odometry's */
} fgs_loop_config;

typedef enum fgs_loop_verdict {
    FGS_LOOP_NONE = 0,          /* no candidate this scan */
    FGS_LOOP_PENDING = 1,       /* verified once, waiting for agreement */
    FGS_LOOP_ACCEPTED = 2,
    FGS_LOOP_REJECT_WEAK = 3,   /* match below min_match */
    FGS_LOOP_REJECT_AMBIGUOUS = 4,
    FGS_LOOP_REJECT_DISAGREE = 5, /* second scan's correction differs */
    FGS_LOOP_SNAPPED = 6        /* the registration jumped onto the old map: spread as a loop */
} fgs_loop_verdict;

typedef struct fgs_loop_event {
    fgs_loop_verdict verdict;
    uint32_t scan_id;           /* the current keyframe */
    uint32_t matched_id;        /* the old keyframe */
    fgs_pose correction;        /* current pose -> corrected pose, in the current pose's frame */
    fgs_real match;             /* share of beams on the old structure */
    bool heading_detector;      /* found by the thesis' detector */
} fgs_loop_event;

typedef struct fgs_loop_stats {
    uint32_t candidates, accepted, rejected_weak, rejected_ambiguous, rejected_disagree;
    uint32_t corrections;       /* accepted loops that moved poses */
} fgs_loop_stats;

FGS_API void fgs_loop_config_default(fgs_loop_config *cfg);

#endif /* FGS_LOOP_H */

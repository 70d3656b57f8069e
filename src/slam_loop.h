/* Loop closure inside fgs_slam: what slam.c calls in loop.c, not exported
 * (loop.c calls nothing of slam.c: the keyframe store is its own module). */
#ifndef FGS_SLAM_LOOP_H
#define FGS_SLAM_LOOP_H

#include "fgslam/slam.h"

/* nodes: the pose graph's node arrays (fgs_graph_nodes_bytes(cfg.keyframes)). */
fgs_result fgs_slam_loop_init(fgs_slam *s, void *nodes, size_t bytes);
/* After the scan is registered (and stored, info->keyframe): loop
 * detection on a new keyframe, and one slice of loop work either way. */
void fgs_slam_loop_step(fgs_slam *s, const fgs_scan *scan, fgs_slam_step_info *info);

/* All pending correction and rebuild work, unbounded. */
void fgs_slam_loop_finish(fgs_slam *s);
#endif

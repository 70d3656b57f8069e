/* Loop closure inside fgs_slam: shared between slam.c and loop.c, not exported. */
#ifndef FGS_SLAM_LOOP_H
#define FGS_SLAM_LOOP_H

#include "fgslam/slam.h"

void fgs_slam_loop_init(fgs_slam *s);
/* After the current scan's keyframe is stored: one slice of loop work. */
void fgs_slam_loop_step(fgs_slam *s, const fgs_scan *scan, fgs_slam_step_info *info);
/* All pending correction and rebuild work, unbounded. */
void fgs_slam_loop_finish(fgs_slam *s);
/* The loop's local map, centred at center, from the end points of the
 * newest keyframes but `skip`, `count` of them (fewer if there are not). */
void fgs_slam_render_recent(fgs_slam *s, const fgs_pose *center, uint16_t skip, uint16_t count);
/* A stored keyframe as a scan (geometry and ranges). */
void fgs_slam_keyframe_scan(const fgs_keyframe *k, fgs_scan *out);
/* Beam stride so that at most `beams` returned beams are used. */
uint16_t fgs_slam_stride(const fgs_scan *scan, uint16_t beams);
int32_t fgs_slam_fitness_cb(void *ctx, const fgs_pose *pose);
/* *out = c moved uniformly within +-dxy (x, y) and +-dth (heading). */
void fgs_slam_jitter(fgs_slam *s, const fgs_pose *c, fgs_real dxy, fgs_real dth, fgs_pose *out);

#endif

/* Test-only: what the suites read of fgs_slam beyond slam.h. The fields of
 * struct fgs_slam (include/fgslam/internal/slam_state.h) are no API; a
 * suite reaches them only through these helpers, so what the tests depend
 * on of the library's internals is listed here, in one place. */
#ifndef FGS_TEST_SLAM_INTERNAL_H
#define FGS_TEST_SLAM_INTERNAL_H

#include "fgslam/slam.h"

/* fgs_slam_get_stats by value (public API, shorter at the call site). */
static inline fgs_slam_stats slam_stats(const fgs_slam *s)
{
    fgs_slam_stats st;
    fgs_slam_get_stats(s, &st);
    return st;
}

/* Internals: the loop closure's phase and pose graph, the keyframe store
 * (fgs_kf_find by id), the newest keyframe's id. */
static inline fgs_loop_phase slam_loop_phase(const fgs_slam *s) { return s->loop.phase; }
static inline const fgs_graph *slam_loop_graph(const fgs_slam *s) { return &s->loop.graph; }
static inline const fgs_kf_store *slam_kf_store(const fgs_slam *s) { return &s->kf; }
static inline uint32_t slam_last_kf_id(const fgs_slam *s) { return s->last_kf_id; }

#endif

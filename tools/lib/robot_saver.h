/*
 * fgs_rsave: fgslam-robot's map saver: the map as PGM + YAML (map.pgm,
 * map.yaml, the ROS map_server pair), the whole map as a checked snapshot
 * (map.fgsmap, snapshot.h) and the keyframe trajectory (trajectory.tum),
 * each written to a temporary file and renamed, so a reader (or a SIGKILL)
 * never sees half a file.
 *
 *   static uint8_t gray[W * H]; static char traj[1 << 17];
 *   fgs_rsave sv;
 *   fgs_rsave_init(&sv, "robot-out", gray, sizeof gray, traj, sizeof traj, verbose);
 *   fgs_rsave_all(&sv, &slam, keyframes, "periodic");
 *
 * Storage: the caller's render buffer (at least the map's cells, one byte
 * each) and trajectory text buffer (keyframes that do not fit are left
 * out). Failures are reported on stderr (fgs_clock_log) and counted; the
 * previous files stay. One thread.
 */
#ifndef FGS_TOOLS_ROBOT_SAVER_H
#define FGS_TOOLS_ROBOT_SAVER_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fgslam/slam.h"
#include "robot_cfg.h"

#define FGS_RSAVE_PATH_CHARS (FGS_RCFG_PATH_CHARS + 32)

typedef struct fgs_rsave {
    char map_pgm[FGS_RSAVE_PATH_CHARS], map_yaml[FGS_RSAVE_PATH_CHARS];
    char traj[FGS_RSAVE_PATH_CHARS], snapshot[FGS_RSAVE_PATH_CHARS];
    uint8_t *gray;
    size_t gray_bytes;
    char *traj_buf;
    size_t traj_cap;
    bool verbose;
    unsigned long saves, failures;
    double worst_s; /* slowest save */
} fgs_rsave;

/* Names the files in out_dir (which must exist) and removes a snapshot
 * temporary left by a run killed mid-save. FGS_ERR_ARG for NULL or empty
 * buffers, FGS_ERR_SIZE for a directory name that does not fit. */
fgs_result fgs_rsave_init(fgs_rsave *s, const char *out_dir, uint8_t *gray, size_t gray_bytes, char *traj_buf,
                          size_t traj_cap, bool verbose);
/* Saves everything; seq goes into the snapshot (the keyframe count). */
void fgs_rsave_all(fgs_rsave *s, const fgs_slam *slam, uint32_t seq, const char *why);

#endif

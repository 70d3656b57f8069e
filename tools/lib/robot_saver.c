/* fgslam-robot's map saver: see robot_saver.h. */
#define _XOPEN_SOURCE 700

#include "robot_saver.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "clock.h"
#include "export.h"
#include "snapshot_io.h"

fgs_result fgs_rsave_init(fgs_rsave *s, const char *out_dir, uint8_t *gray, size_t gray_bytes, char *traj_buf,
                          size_t traj_cap, bool verbose)
{
    if (s == NULL || out_dir == NULL || gray == NULL || gray_bytes == 0 || traj_buf == NULL || traj_cap == 0) {
        return FGS_ERR_ARG;
    }
    if (strlen(out_dir) >= FGS_RCFG_PATH_CHARS) {
        return FGS_ERR_SIZE;
    }
    memset(s, 0, sizeof *s);
    snprintf(s->map_pgm, sizeof s->map_pgm, "%s/map.pgm", out_dir);
    snprintf(s->map_yaml, sizeof s->map_yaml, "%s/map.yaml", out_dir);
    snprintf(s->traj, sizeof s->traj, "%s/trajectory.tum", out_dir);
    snprintf(s->snapshot, sizeof s->snapshot, "%s/map.fgsmap", out_dir);
    fgs_snapio_remove_stale(s->snapshot, NULL); /* left by a run that was killed mid-save */
    s->gray = gray;
    s->gray_bytes = gray_bytes;
    s->traj_buf = traj_buf;
    s->traj_cap = traj_cap;
    s->verbose = verbose;
    return FGS_OK;
}

/* Writes head then body to path through path.tmp and rename. */
static bool write_atomic(fgs_rsave *s, const char *path, const void *head, size_t nhead, const void *body, size_t nbody)
{
    char tmp[FGS_RSAVE_PATH_CHARS + 8];
    int fd;
    bool ok = true;
    const uint8_t *parts[2];
    size_t lens[2], k;
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) {
        fgs_clock_log("cannot write %s: %s", tmp, strerror(errno));
        s->failures++;
        return false;
    }
    parts[0] = head;
    parts[1] = body;
    lens[0] = nhead;
    lens[1] = nbody;
    for (k = 0; k < 2 && ok; k++) {
        size_t done = 0;
        while (done < lens[k]) {
            ssize_t w = write(fd, parts[k] + done, lens[k] - done);
            if (w < 0 && errno == EINTR) {
                continue;
            }
            if (w <= 0) {
                ok = false;
                break;
            }
            done += (size_t)w;
        }
    }
    if (close(fd) != 0) {
        ok = false;
    }
    if (!ok || rename(tmp, path) != 0) {
        fgs_clock_log("cannot write %s: %s", path, strerror(errno));
        unlink(tmp);
        s->failures++;
        return false;
    }
    return true;
}

void fgs_rsave_all(fgs_rsave *s, const fgs_slam *slam, uint32_t seq, const char *why)
{
    const fgs_grid *g = fgs_slam_map(slam);
    fgs_export_box box;
    char head[64], yaml[512];
    size_t w, h, n = 0;
    int hl, yl;
    uint32_t k, count;
    double t0 = fgs_clock_mono_s(), dt, res = FGS_TO_DOUBLE(g->resolution_m);
    if (fgs_export_crop(g, 10, &box) != FGS_OK) {
        return;
    }
    w = (size_t)(box.max_x - box.min_x + 1);
    h = (size_t)(box.max_y - box.min_y + 1);
    if (w * h > s->gray_bytes || fgs_export_render(g, &box, s->gray, s->gray_bytes) != FGS_OK) {
        fgs_clock_log("map render failed");
        s->failures++;
        return;
    }
    hl = snprintf(head, sizeof head, "P5\n%lu %lu\n255\n", (unsigned long)w, (unsigned long)h);
    yl = snprintf(yaml, sizeof yaml,
                  "image: map.pgm\nresolution: %.6g\norigin: [%.6f, %.6f, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n"
                  "free_thresh: 0.196\n",
                  res, FGS_TO_DOUBLE(g->origin_x) + box.min_x * res, FGS_TO_DOUBLE(g->origin_y) + box.min_y * res);
    write_atomic(s, s->map_pgm, head, (size_t)hl, s->gray, w * h);
    write_atomic(s, s->map_yaml, yaml, (size_t)yl, NULL, 0);
    {
        /* the whole map as a checked snapshot (fgslam-map loads and exports it) */
        fgs_snapshot_meta meta;
        char err[256];
        meta.stamp_us = fgs_slam_last_step(slam)->id > 0 ? (int64_t)(fgs_clock_mono_s() * 1e6) : 0;
        meta.seq = seq;
        meta.flags = 0;
        if (fgs_snapio_save(g, &meta, s->snapshot, err, sizeof err) != FGS_OK) {
            fgs_clock_log("%s", err);
            s->failures++;
        }
    }
    count = fgs_slam_keyframe_count(slam);
    for (k = 0; k < count && n + 128 < s->traj_cap; k++) {
        const fgs_keyframe *kf = fgs_slam_keyframe(slam, k);
        double th = FGS_TO_DOUBLE(kf->pose.theta);
        n += (size_t)snprintf(s->traj_buf + n, s->traj_cap - n, "%.6f %.6f %.6f 0 0 0 %.9f %.9f\n",
                              (double)kf->stamp_us * 1e-6, FGS_TO_DOUBLE(kf->pose.x), FGS_TO_DOUBLE(kf->pose.y),
                              sin(th / 2), cos(th / 2));
    }
    write_atomic(s, s->traj, s->traj_buf, n, NULL, 0);
    s->saves++;
    dt = fgs_clock_mono_s() - t0;
    if (dt > s->worst_s) {
        s->worst_s = dt;
    }
    if (s->verbose) {
        fgs_clock_log("map saved (%s): %lu x %lu px, %lu keyframes, %.1f ms", why, (unsigned long)w, (unsigned long)h, (unsigned long)count,
               dt * 1e3);
    }
}

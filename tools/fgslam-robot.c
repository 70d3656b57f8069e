/*
 * fgslam-robot: the on-board main loop: SICK LMS200 + Pioneer -> fgs_slam.
 *
 *   fgslam-robot [-c|--config FILE] [--KEY VALUE ...]
 *
 * One thread, one loop, no allocation after start-up (libserialport itself
 * allocates when a port is (re)opened): poll both serial ports, let the
 * laser client (tools/lib/robot_lms.h) and the Pioneer client
 * (tools/lib/robot_p2os.h) read and keep their devices set up, pair each
 * scan with the odometry interpolated at its time, and register every scan;
 * the library keeps a keyframe when the robot has moved kf_distance or
 * turned kf_angle since the last one (its keyframe_m / keyframe_rad; 0 and
 * 0: every scan). The map (PGM + YAML), the keyframe
 * trajectory (TUM) and a map snapshot (map.fgsmap) are saved every
 * save_every keyframes and at exit (tools/lib/robot_saver.h). Everything
 * received is written as a CARMEN log (OUT/robot.log, flushed per scan)
 * that fgslam-replay maps again on the host.
 *
 * SIGINT/SIGTERM: stop the motors (VEL 0, RVEL 0, ENABLE 0, CLOSE), stop
 * the laser stream, save, close. A port that fails is closed and reopened
 * with exponential backoff; a device that goes silent is handshaken again;
 * the map built so far stays.
 *
 * Configuration: KEY=VALUE lines in FILE ('#' starts a comment), then
 * --KEY VALUE on the command line (dashes or underscores); the keys, their
 * defaults and domains: tools/lib/robot_cfg.h.
 */
#define _XOPEN_SOURCE 700

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "clock.h"
#include "fll.h"
#include "robot_cfg.h"
#include "robot_lms.h"
#include "robot_p2os.h"
#include "robot_saver.h"
#include "fgslam/slam.h"

#define SIP_RING 64
#define TRAJ_BUF (1u << 17)
#define STALE_ODOMETRY_S 0.25 /* a scan needs a SIP no older than this (SIPs come every 0.1 s) */
#define PENDING_WAIT_S 0.3    /* a scan waits this long for a SIP newer than itself */

static fgs_rcfg cfg;
static volatile sig_atomic_t quit_signal;

static void on_signal(int sig) { quit_signal = sig; }

/* Offset from the monotonic clock to wall time, fixed at start-up so stamps
 * stay monotonic when the wall clock is stepped. */
static double wall_offset;
static double stamp_of(double mono_t) { return mono_t + wall_offset; }

static double wrap_pi(double a)
{
    a = fmod(a + M_PI, 2.0 * M_PI);
    if (a < 0) {
        a += 2.0 * M_PI;
    }
    return a - M_PI;
}

/* ---- the CARMEN log -------------------------------------------------------------- */
static FILE *carmen;
static char carmen_buf[1 << 16];
static bool carmen_has_max;

/* ---- odometry ring ----------------------------------------------------------------- */
typedef struct odo_sample {
    double t;            /* monotonic seconds */
    double x, y, th;     /* metres, radians */
    double v, w;
} odo_sample;

static odo_sample ring[SIP_RING];
static unsigned ring_head, ring_count;

static void ring_push(const odo_sample *s)
{
    ring_head = (ring_head + 1) % SIP_RING;
    ring[ring_head] = *s;
    if (ring_count < SIP_RING) {
        ring_count++;
    }
}

static const odo_sample *ring_at(unsigned age) { return &ring[(ring_head + SIP_RING - age) % SIP_RING]; }

/* Odometry at t: interpolated between the SIPs around it; false when t is
 * newer than the newest SIP (wait for the next one). */
static bool odom_at(double t, odo_sample *out, bool allow_extrapolate)
{
    unsigned age;
    if (ring_count == 0) {
        return false;
    }
    if (t >= ring_at(0)->t) {
        if (!allow_extrapolate) {
            return false;
        }
        *out = *ring_at(0);
        out->t = t;
        return true;
    }
    for (age = 1; age < ring_count; age++) {
        const odo_sample *a = ring_at(age), *b = ring_at(age - 1);
        if (a->t <= t) {
            double f = b->t > a->t ? (t - a->t) / (b->t - a->t) : 0.0;
            out->t = t;
            out->x = a->x + f * (b->x - a->x);
            out->y = a->y + f * (b->y - a->y);
            out->th = wrap_pi(a->th + f * wrap_pi(b->th - a->th));
            out->v = b->v;
            out->w = b->w;
            return true;
        }
    }
    *out = *ring_at(ring_count - 1); /* older than the ring: the oldest we have */
    out->t = t;
    return true;
}

/* ---- the SLAM side ----------------------------------------------------------------------- */
static fgs_slam slam;
static void *slam_mem;
static uint8_t *gray;         /* map render buffer, sized at start-up */
static char traj_buf[TRAJ_BUF];
static fgs_rsave saver;
static fgs_scan pending_scan; /* a scan waiting for a SIP newer than itself */
static fgs_scan kf_scan;      /* the scan being registered */
static bool have_pending;
static double pending_t;
static unsigned long keyframes_done, scans_registered, scans_rejected, scans_no_odometry;
static bool save_due;
static double worst_update, sum_update;

static void carmen_flaser(const fgs_scan *s, const odo_sample *o, double t)
{
    uint16_t i;
    double maxr = FGS_TO_DOUBLE(s->range_max_m);
    double lx = o->x + cfg.laser_x * cos(o->th), ly = o->y + cfg.laser_x * sin(o->th);
    if (carmen == NULL) {
        return;
    }
    if (!carmen_has_max) {
        /* no return is written as the maximum, which the reader maps back */
        fprintf(carmen, "PARAM robot_front_laser_max %.4f fgslam-robot %.6f\n", maxr, stamp_of(t));
        carmen_has_max = true;
    }
    fprintf(carmen, "FLASER %u", s->count);
    for (i = 0; i < s->count; i++) {
        if (s->range_mm[i] == FGS_RANGE_NONE) {
            fprintf(carmen, " %.4f", maxr);
        } else {
            fprintf(carmen, " %.3f", s->range_mm[i] * 1e-3);
        }
    }
    fprintf(carmen, " %.6f %.6f %.6f %.6f %.6f %.6f %.6f fgslam-robot %.6f\n", lx, ly, o->th, o->x, o->y, o->th,
            stamp_of(t), stamp_of(fgs_clock_mono_s()));
    fflush(carmen); /* per scan: a crash loses at most the scan in flight */
}

/* Pairs a scan with its odometry, logs it, maybe registers it. */
static void process_scan(const fgs_scan *s, double t, bool extrapolate)
{
    odo_sample o;
    double t0, dt;
    fgs_pose odom, pose;
    fgs_result e;
    if (!odom_at(t, &o, extrapolate)) {
        return;
    }
    if (t - ring_at(0)->t > STALE_ODOMETRY_S) {
        /* the Pioneer has been quiet since well before the scan: its last
         * pose is not where the scan was taken, and a wrong prior does more
         * harm than a missing keyframe */
        scans_no_odometry++;
        if (cfg.verbose) {
            fgs_clock_log("scan dropped: newest odometry %.2f s older than the scan", t - ring_at(0)->t);
        }
        return;
    }
    carmen_flaser(s, &o, t);
    if (cfg.verbose) {
        fgs_clock_log("scan at wall %.4f paired with odometry %.4f %.4f %.3f deg (newest SIP %.4f)", stamp_of(t), o.x, o.y,
               o.th * 180 / M_PI, ring_count ? stamp_of(ring_at(0)->t) : 0.0);
    }
    /* every scan is registered; the library decides which become keyframes
     * (kf_distance, kf_angle: fgs_slam_config.keyframe_m / keyframe_rad) */
    odom.x = FGS_FROM_DOUBLE(o.x);
    odom.y = FGS_FROM_DOUBLE(o.y);
    odom.theta = FGS_FROM_DOUBLE(o.th);
    if (s != &kf_scan) {
        memcpy(&kf_scan, s, sizeof kf_scan); /* a copy: the stamp goes into the keyframe */
    }
    kf_scan.stamp_us = (int64_t)llround(stamp_of(t) * 1e6);
    t0 = fgs_clock_mono_s();
    e = fgs_slam_update(&slam, &odom, &kf_scan, &pose);
    dt = fgs_clock_mono_s() - t0;
    sum_update += dt;
    if (dt > worst_update) {
        worst_update = dt;
    }
    if (e != FGS_OK) {
        scans_rejected++;
        fgs_clock_log("scan rejected by the SLAM: %s", fgs_strerror(e));
        return;
    }
    scans_registered++;
    if (!fgs_slam_last_step(&slam)->keyframe) {
        return;
    }
    keyframes_done++;
    if (cfg.verbose) {
        fgs_clock_log("keyframe %lu at %.3f %.3f %.1f deg (odometry %.3f %.3f), %.1f ms", keyframes_done,
               FGS_TO_DOUBLE(pose.x), FGS_TO_DOUBLE(pose.y), FGS_TO_DOUBLE(pose.theta) * 180 / M_PI, o.x, o.y,
               dt * 1e3);
    }
    if (keyframes_done % (unsigned long)cfg.save_every == 0) {
        save_due = true;
    }
    /* a loop correction rebuilds the map in slices: save only a whole one */
    if (save_due && !fgs_slam_busy(&slam)) {
        save_due = false;
        fgs_rsave_all(&saver, &slam, (uint32_t)keyframes_done, "periodic");
    }
}

/* ---- the two clients' callbacks ----------------------------------------------------------- */
static void on_scan(void *ctx, const fgs_scan *scan, double t_scan)
{
    (void)ctx;
    if (have_pending) {
        process_scan(&pending_scan, pending_t, true); /* no newer SIP came: use the latest */
        have_pending = false;
    }
    if (ring_count > 0 && ring_at(0)->t >= t_scan) {
        process_scan(scan, t_scan, false);
    } else {
        memcpy(&pending_scan, scan, sizeof *scan);
        pending_t = t_scan;
        have_pending = true;
    }
}

static void on_sip(void *ctx, const fgs_p2os_odom *o, double t_sip)
{
    odo_sample s;
    (void)ctx;
    s.t = t_sip;
    s.x = o->x_mm * 1e-3;
    s.y = o->y_mm * 1e-3;
    s.th = o->theta_urad * 1e-6;
    s.v = o->v_mms * 1e-3;
    s.w = o->w_mrads * 1e-3;
    ring_push(&s);
    if (carmen != NULL) {
        fprintf(carmen, "ODOM %.6f %.6f %.6f %.4f %.4f 0 %.6f fgslam-robot %.6f\n", s.x, s.y, s.th, s.v, s.w,
                stamp_of(s.t), stamp_of(fgs_clock_mono_s()));
    }
    if (have_pending && s.t >= pending_t) {
        have_pending = false;
        process_scan(&pending_scan, pending_t, false);
    }
}

static fgs_rlms lms;
static fgs_rpio pio;

/* ---- main ---------------------------------------------------------------------------------- */
static void usage(void)
{
    fprintf(stderr, "usage: fgslam-robot [-c|--config FILE] [--KEY VALUE ...]   (keys: tools/lib/robot_cfg.h)\n");
}

int main(int argc, char **argv)
{
    fgs_slam_config scfg;
    fgs_slam_stats st;
    size_t bytes, gray_bytes;
    int i;
    struct sigaction sa;
    char log_path[FGS_RCFG_PATH_CHARS + 32], err[FGS_RCFG_ERROR_CHARS];
    double t_start, now, worst_iter = 0, worst_kf_iter = 0;
    unsigned long iterations = 0;

    fgs_clock_log_start("fgslam-robot");
    fgs_rcfg_default(&cfg);
    for (i = 1; i < argc; i++) {
        if ((strcmp(argv[i], "-c") == 0 || strcmp(argv[i], "--config") == 0) && i + 1 < argc) {
            if (fgs_rcfg_file(&cfg, argv[++i], err, sizeof err) != FGS_OK) {
                fprintf(stderr, "fgslam-robot: %s\n", err);
                return 1;
            }
        } else if (strncmp(argv[i], "--", 2) == 0 && i + 1 < argc) {
            if (fgs_rcfg_set(&cfg, argv[i] + 2, argv[i + 1], err, sizeof err) != FGS_OK) {
                fprintf(stderr, "fgslam-robot: %s\n", err);
                return 1;
            }
            i++;
        } else {
            usage();
            return 1;
        }
    }
    if (cfg.backoff_max < cfg.backoff_min) {
        cfg.backoff_max = cfg.backoff_min;
    }

    /* ---- start-up: every allocation happens here ---- */
    fgs_slam_config_default(&scfg);
    scfg.map_width = scfg.map_height = (int32_t)cfg.map_cells;
    scfg.resolution_m = FGS_FROM_DOUBLE(cfg.resolution);
    scfg.seed = cfg.seed;
    scfg.odometry_only = cfg.odometry_only;
    if (cfg.kf_distance >= 0) {
        scfg.keyframe_m = FGS_FROM_DOUBLE(cfg.kf_distance);
    }
    if (cfg.kf_angle_deg >= 0) {
        scfg.keyframe_rad = FGS_FROM_DOUBLE(cfg.kf_angle_deg * M_PI / 180.0);
    }
    if (cfg.keyframes > 0) {
        scfg.keyframes = (uint32_t)cfg.keyframes;
    }
    bytes = fgs_slam_bytes_needed(&scfg);
    slam_mem = bytes > 0 ? malloc(bytes) : NULL;
    gray_bytes = (size_t)cfg.map_cells * (size_t)cfg.map_cells;
    gray = malloc(gray_bytes);
    if (slam_mem == NULL || gray == NULL || fgs_slam_init(&slam, &scfg, slam_mem, bytes) != FGS_OK) {
        fgs_clock_log("cannot set up a %ld x %ld map (%lu bytes)", cfg.map_cells, cfg.map_cells, (unsigned long)bytes);
        return 1;
    }
    if (cfg.have_surface && fgs_slam_set_surface(&slam, FGS_FROM_DOUBLE(cfg.surface)) != FGS_OK) {
        fgs_clock_log("surface %g rejected", cfg.surface);
        return 1;
    }
    if (cfg.fis[0] != '\0') {
        static fgs_fuzzy model; /* ~8 KiB, start-up only */
        char ferr[FGS_FLL_ERROR_CHARS + FGS_RCFG_PATH_CHARS];
        if (fgs_fll_read_file(cfg.fis, &model, NULL, ferr, sizeof ferr) != FGS_OK) {
            fgs_clock_log("%s", ferr);
            return 1;
        }
        if (fgs_predictor_set_engine(fgs_slam_predictor(&slam), &model) != FGS_OK) {
            fgs_clock_log("%s is no Fuzzy Predictor model (variable names: predictor.h)", cfg.fis);
            return 1;
        }
    }
    if (mkdir(cfg.out, 0755) != 0 && errno != EEXIST) {
        fgs_clock_log("cannot create %s: %s", cfg.out, strerror(errno));
        return 1;
    }
    if (fgs_rsave_init(&saver, cfg.out, gray, gray_bytes, traj_buf, sizeof traj_buf, cfg.verbose) != FGS_OK) {
        fgs_clock_log("cannot save into %s", cfg.out);
        return 1;
    }
    snprintf(log_path, sizeof log_path, "%s/robot.log", cfg.out);
    carmen = fopen(log_path, "w");
    if (carmen == NULL) {
        fgs_clock_log("cannot write %s: %s", log_path, strerror(errno));
        return 1;
    }
    setvbuf(carmen, carmen_buf, _IOFBF, sizeof carmen_buf);
    fprintf(carmen, "# fgslam-robot log: FLASER (every scan received) and ODOM (every SIP), wall-clock stamps\n");
    fprintf(carmen, "PARAM robot_frontlaser_offset %.4f fgslam-robot 0\n", cfg.laser_x);
    fflush(carmen);

    fgs_rlms_init(&lms, &cfg, on_scan, NULL);
    fgs_rpio_init(&pio, &cfg, on_sip, NULL);
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
    wall_offset = fgs_clock_wall_s() - fgs_clock_mono_s();
    t_start = fgs_clock_mono_s();
    fgs_clock_log("laser %s, pioneer %s, output in %s", cfg.lms_port, cfg.pioneer_port, cfg.out);

    /* ---- the loop ---- */
    while (!quit_signal) {
        struct pollfd pfd[2];
        int nfd = 0, li = -1, pi = -1;
        double t_iter, it;
        unsigned long kf_before = keyframes_done;
        now = fgs_clock_mono_s();
        if (cfg.max_run > 0 && now - t_start >= cfg.max_run) {
            break;
        }
        if (fgs_rlms_fd(&lms) >= 0) {
            pfd[nfd].fd = fgs_rlms_fd(&lms);
            pfd[nfd].events = POLLIN;
            pfd[nfd].revents = 0;
            li = nfd++;
        }
        if (fgs_rpio_fd(&pio) >= 0) {
            pfd[nfd].fd = fgs_rpio_fd(&pio);
            pfd[nfd].events = POLLIN;
            pfd[nfd].revents = 0;
            pi = nfd++;
        }
        if (poll(pfd, (nfds_t)nfd, 10) < 0 && errno != EINTR) {
            fgs_clock_log("poll: %s", strerror(errno));
            break;
        }
        t_iter = fgs_clock_mono_s();
        fgs_rlms_poll(&lms, t_iter, li >= 0 && (pfd[li].revents & (POLLIN | POLLHUP | POLLERR)) != 0);
        fgs_rpio_poll(&pio, fgs_clock_mono_s(), pi >= 0 && (pfd[pi].revents & (POLLIN | POLLHUP | POLLERR)) != 0);
        if (have_pending && fgs_clock_mono_s() - pending_t > PENDING_WAIT_S) {
            /* no SIP newer than the scan: the Pioneer lags or is gone */
            have_pending = false;
            process_scan(&pending_scan, pending_t, true);
        }
        it = fgs_clock_mono_s() - t_iter;
        iterations++;
        if (it > worst_iter) {
            worst_iter = it;
        }
        if (keyframes_done != kf_before && it > worst_kf_iter) {
            worst_kf_iter = it;
        }
    }

    /* ---- shutdown ---- */
    now = fgs_clock_mono_s();
    if (quit_signal) {
        fgs_clock_log("signal %d: stopping", (int)quit_signal);
    }
    fgs_rpio_shutdown(&pio, now);
    fgs_rlms_stop(&lms);
    if (keyframes_done > 0) {
        fgs_slam_finish(&slam); /* a correction under way: finish the map first */
        fgs_rsave_all(&saver, &slam, (uint32_t)keyframes_done, "exit");
    }
    fgs_slam_get_stats(&slam, &st);
    if (st.map_writes_dropped > 0) {
        fgs_clock_log("warning: the map's %lu tiles ran out: %lu cell writes dropped (map_cells, or more memory)",
                      (unsigned long)st.map_tiles, (unsigned long)st.map_writes_dropped);
    }
    if (st.keyframes_thinned > 0 || st.keyframes_refused > 0) {
        fgs_clock_log("warning: keyframe store full (%lu): %lu covered keyframes thinned, %lu not stored (keyframes N)",
                      (unsigned long)st.keyframe_capacity, (unsigned long)st.keyframes_thinned,
                      (unsigned long)st.keyframes_refused);
    }
    fgs_rlms_close(&lms);
    fgs_rpio_close(&pio);
    if (carmen != NULL) {
        fclose(carmen);
    }
    fprintf(stderr,
            "fgslam-robot: %.1f s, %lu loop iterations; laser: %lu scans, %lu undecodable, parser: %u bytes, "
            "%u dropped, %u bad CRC, %u bad length; %lu handshakes, %lu silences, %lu reconnects, %lu configuration writes\n",
            now - t_start, iterations, lms.scans, lms.decode_errors, lms.total.bytes, lms.total.dropped,
            lms.total.bad_crc, lms.total.bad_length, lms.handshakes, lms.silences, lms.link.reconnects, lms.config_writes);
    fprintf(stderr,
            "fgslam-robot: pioneer: %lu SIPs, parser: %u bytes, %u dropped, %u bad checksum; %lu handshakes, "
            "%lu silences, %lu reconnects, %lu CLOSEs before a handshake; worst gap between packets to it %.0f ms (watchdog %d ms)\n",
            pio.sips, pio.total.bytes, pio.total.dropped, pio.total.bad_checksum, pio.handshakes, pio.silences,
            pio.link.reconnects, pio.closes, pio.worst_tx_gap * 1e3, (int)pio.params.watchdog_ms);
    fprintf(stderr,
            "fgslam-robot: %lu scans without odometry; %lu registered, %lu keyframes (%lu rejected), SLAM update mean %.1f ms "
            "worst %.1f ms; worst loop iteration %.1f ms (with a keyframe %.1f ms); map saves %lu, worst %.1f ms\n",
            scans_no_odometry, scans_registered, keyframes_done, scans_rejected,
            scans_registered ? 1e3 * sum_update / (double)scans_registered : 0.0,
            worst_update * 1e3, worst_iter * 1e3, worst_kf_iter * 1e3, saver.saves, saver.worst_s * 1e3);
    free(gray);
    free(slam_mem);
    return 0;
}

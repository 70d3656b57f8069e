/*
 * fgslam-sim: a robot in a box. Opens two pseudo-terminals and plays a
 * CARMEN log through them as a SICK LMS200 and a Pioneer (P2OS/ARCOS) would:
 *
 *   fgslam-sim LOG [options]
 *
 * prints, on stdout, one line per device ("lms=/dev/pts/N",
 * "pioneer=/dev/pts/M"); point fgslam-robot (or anything that speaks the two
 * protocols) at them. With --link-dir DIR the paths are also DIR/lms and
 * DIR/pioneer, symbolic links that survive a simulated disconnect (the
 * device comes back on a new pty and the link is moved to it).
 *
 * LMS200: starts at 9600 baud, 180 deg / 0.5 deg, cm, measuring mode 0;
 * answers what a driver sends while setting it up: mode changes
 * (installation mode with the password, stream on/off, baud
 * 9600/19200/38400/500000), status (0x31 -> 0xB1, the block at the offsets
 * sicktoolbox reads), errors (0x32 -> 0xB2, none), type (0x3A -> 0xBA
 * "LMS200;30106"), variant (0x3B), read/write configuration (0x74, 0x77;
 * a write takes --lms-config-delay, during which the device ignores
 * telegrams, like an EEPROM write) and single-scan requests, each preceded
 * by ACK (NAK for a bad CRC); anything else gets 0x92. While streaming it
 * sends 0xB0 telegrams back to back, measuring the current log scan again
 * and again, as the real scanner streams (--lms-rate continuous, default),
 * or each log scan once at its log time (--lms-rate log; a scan due while
 * the previous telegram is still on the line is skipped, as the real
 * scanner skips scans the baud rate cannot carry; the robot tests use it
 * to compare keyframes with the log). Bytes leave at the device's baud
 * rate; if the host side of the pty is set to another rate, the host gets
 * garbage and the device ignores what it receives, as on a real line.
 *
 * Pioneer: answers SYNC0/1/2 (name, class "Pioneer", subclass "p3at-sh"),
 * OPEN/CLOSE, ENABLE, VEL, RVEL, VEL2, SETV, SETRV, SETA, SETRA, SETO,
 * STOP, E_STOP, PULSE and CONFIG (the 0x20 configuration packet); the
 * motors follow VEL/RVEL within the SETV/SETRV limits at the SETA/SETRA
 * rates. After OPEN it sends an ARCOS-size SIP every 100 ms (standard
 * fields, sonar count 0, then analog/digital I/O, battery, charge state,
 * rotation speed, fault flags) with the log's odometry (mm, 2 pi/4096
 * heading units, 15-bit wrapping positions). The log is the
 * joystick: the robot moves along it while the motors are enabled, the
 * watchdog (2 s without a client packet) has not stopped it and no VEL/RVEL
 * command overrides it; a non-zero VEL/RVEL/VEL2 drives the odometry
 * instead (the laser keeps showing the log's scans), and once the robot has
 * stopped after a zero one, the motion goes back to the log. Playback starts
 * when the motors are enabled and the laser streams (--start-now: at once).
 * Where each reply comes from: docs/protocols.md.
 *
 * Options:
 *   --speed X            playback speed (default 1)
 *   --skip N, --scans N  play from laser scan N, at most N scans
 *   --lms-rate continuous|log (default continuous)
 *   --lms-config-delay S the EEPROM time of a configuration write (default 1)
 *   --linger S           seconds to stay up after the last scan (default 2)
 *   --link-dir DIR       stable symbolic links DIR/lms, DIR/pioneer
 *   --capture-lms FILE   every byte the LMS sends (for fgslam-lms200 decode)
 *   --clock FILE         "realtime_start log_start speed" when playback starts
 *   --scan-log FILE      one line per scan sent: "wall_time log_time index"
 *   --start-now          do not wait for motors and laser
 *   --odom-lines         interpolate the odometry through ODOM lines too (by
 *                        default only the laser lines' odometry is used: in
 *                        the corrected Radish logs ODOM lines are raw odometry
 *                        in another frame)
 *   --verbose            every host telegram and every missed scan
 *   --no-baud-check      ignore the host's baud rate
 * Faults (--fault-device lms|pioneer|both, default both):
 *   --corrupt-rate P     flip a random bit pattern in each sent byte with probability P
 *   --drop-rate P        drop each sent byte with probability P
 *   --disconnect-after S [--disconnect-for D]   close the pty at S s, back after D s (default 2)
 *   --stall-after S [--stall-for D]             stop sending and answering for D s (default 3)
 *   --seed N             fault random seed
 * SIGINT/SIGTERM end it. Exit status 0 after the log, 1 on usage errors, 2 on
 * log or pty errors.
 */
#define _XOPEN_SOURCE 700 /* posix_openpt, grantpt, unlockpt, ptsname */

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "carmen.h"
#include "clock.h"
#include "fgslam/lms200.h"
#include "fgslam/p2os.h"

#define OUTQ 16384
#define FGS_SIM_LMS_TYPE "LMS200;30106" /* the 0xBA type string sicktoolbox knows as an LMS 200 */
#define SIP_PERIOD_S 0.1
#define PIO_SIP_TAIL 12 /* ARCOS SIP bytes after the sonar readings (see pio_send_sip) */
#define WATCHDOG_S 2.0
#define TWO_PI 6.283185307179586

/* ---- the log ------------------------------------------------------------- */
typedef struct log_scan {
    double t;
    fgs_carmen_pose odom;
    uint16_t n;
    double amin, step;
    uint16_t *mm;
} log_scan;

typedef struct log_odom {
    double t;
    fgs_carmen_pose pose;
} log_odom;

typedef struct logdata {
    log_scan *scans;
    size_t nscans;
    log_odom *odo;
    size_t nodo;
    fgs_carmen_pose odo0; /* odometry at the first played scan: the robot's origin */
} logdata;

static int cmp_odom(const void *a, const void *b)
{
    double ta = ((const log_odom *)a)->t, tb = ((const log_odom *)b)->t;
    return ta < tb ? -1 : (ta > tb ? 1 : 0);
}

static bool load_log(const char *path, long skip, long max_scans, bool odom_lines, logdata *L)
{
    fgs_carmen_reader *r = NULL;
    fgs_carmen_record *rec = malloc(sizeof *rec);
    char err[256];
    size_t cap_s = 0, cap_o = 0;
    long seen = 0;
    memset(L, 0, sizeof *L);
    if (rec == NULL || fgs_carmen_open(&r, path, NULL, err, sizeof err) != FGS_OK) {
        fprintf(stderr, "fgslam-sim: %s\n", rec == NULL ? "out of memory" : err);
        free(rec);
        return false;
    }
    for (;;) {
        fgs_result e = fgs_carmen_next(r, rec);
        if (e != FGS_OK) {
            continue; /* a malformed line: skip it like fgslam-replay does */
        }
        if (rec->type == FGS_CARMEN_END) {
            break;
        }
        if (rec->type == FGS_CARMEN_LASER) {
            log_scan *s;
            seen++;
            if (seen <= skip || (max_scans > 0 && (long)L->nscans >= max_scans)) {
                continue;
            }
            if (L->nscans == cap_s) {
                size_t nc = cap_s ? 2 * cap_s : 256;
                log_scan *b = realloc(L->scans, nc * sizeof *b);
                if (b == NULL) {
                    break;
                }
                L->scans = b;
                cap_s = nc;
            }
            s = &L->scans[L->nscans];
            s->t = rec->timestamp;
            s->odom = rec->odom;
            s->n = rec->scan.count;
            s->amin = FGS_TO_DOUBLE(rec->scan.angle_min_rad);
            s->step = FGS_TO_DOUBLE(rec->scan.angle_step_rad);
            s->mm = malloc(s->n * sizeof *s->mm);
            if (s->mm == NULL) {
                break;
            }
            memcpy(s->mm, rec->scan.range_mm, s->n * sizeof *s->mm);
            L->nscans++;
        }
        /* the odometry the scans carry; ODOM lines only when asked: in the
         * corrected Radish logs they are the raw odometry, another frame */
        if ((rec->type == FGS_CARMEN_LASER && (max_scans <= 0 || (long)L->nscans <= max_scans) && seen > skip) ||
            (rec->type == FGS_CARMEN_ODOM && odom_lines && L->nscans > 0)) {
            if (L->nodo == cap_o) {
                size_t nc = cap_o ? 2 * cap_o : 1024;
                log_odom *b = realloc(L->odo, nc * sizeof *b);
                if (b == NULL) {
                    break;
                }
                L->odo = b;
                cap_o = nc;
            }
            L->odo[L->nodo].t = rec->timestamp;
            L->odo[L->nodo].pose = rec->odom;
            L->nodo++;
        }
    }
    fgs_carmen_close(r);
    free(rec);
    if (L->nscans == 0) {
        fprintf(stderr, "fgslam-sim: %s: no laser scans to play\n", path);
        return false;
    }
    qsort(L->odo, L->nodo, sizeof *L->odo, cmp_odom);
    L->odo0 = L->scans[0].odom;
    return true;
}

static void free_log(logdata *L)
{
    size_t i;
    for (i = 0; i < L->nscans; i++) {
        free(L->scans[i].mm);
    }
    free(L->scans);
    free(L->odo);
    memset(L, 0, sizeof *L);
}

static double wrap_pi(double a)
{
    a = fmod(a + M_PI, TWO_PI);
    if (a < 0) {
        a += TWO_PI;
    }
    return a - M_PI;
}

/* Log odometry at time t, interpolated, relative to the origin pose. */
static fgs_carmen_pose odom_at(const logdata *L, double t)
{
    fgs_carmen_pose p, rel;
    size_t lo = 0, hi = L->nodo;
    if (L->nodo == 0) {
        p = L->odo0;
    } else if (t <= L->odo[0].t) {
        p = L->odo[0].pose;
    } else if (t >= L->odo[L->nodo - 1].t) {
        p = L->odo[L->nodo - 1].pose;
    } else {
        double f;
        const fgs_carmen_pose *a, *b;
        while (hi - lo > 1) {
            size_t mid = (lo + hi) / 2;
            if (L->odo[mid].t <= t) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        a = &L->odo[lo].pose;
        b = &L->odo[hi].pose;
        f = (L->odo[hi].t > L->odo[lo].t) ? (t - L->odo[lo].t) / (L->odo[hi].t - L->odo[lo].t) : 0.0;
        p.x = a->x + f * (b->x - a->x);
        p.y = a->y + f * (b->y - a->y);
        p.theta = a->theta + f * wrap_pi(b->theta - a->theta);
    }
    fgs_carmen_pose_between(&L->odo0, &p, &rel);
    return rel;
}

/* ---- options ---------------------------------------------------------------- */
enum { DEV_LMS = 1, DEV_PIONEER = 2 };

typedef struct options {
    const char *log;
    double speed;
    long skip, scans;
    bool continuous;
    double lms_config_delay;
    double linger;
    const char *link_dir;
    const char *capture;
    const char *clock;
    const char *scan_log;
    bool start_now;
    bool baud_check;
    bool verbose;
    bool odom_lines;
    int fault_devices;
    double corrupt, drop;
    double disconnect_after, disconnect_for;
    double stall_after, stall_for;
    uint32_t seed;
} options;

/* ---- one pty end -------------------------------------------------------------- */
typedef struct pty_end {
    const char *name;   /* "lms", "pioneer" */
    int master;
    char slave[128];
    char link[512];
    bool peer;          /* the slave side is open */
    uint8_t q[OUTQ];
    size_t qhead, qlen;
    double credit;      /* bytes we may send now (baud pacing) */
    double last_pace;
    uint32_t baud;      /* the device's current rate */
    uint32_t host_baud; /* what the slave side is set to, 0 unknown */
    bool down;          /* disconnected (fault) */
    bool stalled;
    FILE *capture;
    unsigned long sent, received, corrupted, dropped, garbled, overruns;
} pty_end;

static fgs_rng rng;
static const options *opt;
static volatile sig_atomic_t quit;

static void on_signal(int sig)
{
    (void)sig;
    quit = 1;
}

static bool chance(double p)
{
    if (p <= 0) {
        return false;
    }
    return (double)fgs_rng_next(&rng) < p * 4294967296.0;
}

static uint32_t speed_to_baud(speed_t s)
{
    switch (s) {
    case B9600: return 9600;
    case B19200: return 19200;
    case B38400: return 38400;
    case B57600: return 57600;
    case B115200: return 115200;
    default: return 0; /* 500000 and others: outside POSIX, see host_baud_of */
    }
}

static void pty_raw(int fd)
{
    struct termios t;
    if (tcgetattr(fd, &t) != 0) {
        return;
    }
    t.c_iflag &= ~(tcflag_t)(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON | IXOFF);
    t.c_oflag &= ~(tcflag_t)OPOST;
    t.c_lflag &= ~(tcflag_t)(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
    t.c_cflag &= ~(tcflag_t)(CSIZE | PARENB | CSTOPB);
    t.c_cflag |= (tcflag_t)(CS8 | CREAD | CLOCAL);
    cfsetispeed(&t, B9600);
    cfsetospeed(&t, B9600);
    tcsetattr(fd, TCSANOW, &t);
}

static bool pty_create(pty_end *e)
{
    const char *name;
    e->master = posix_openpt(O_RDWR | O_NOCTTY);
    if (e->master < 0 || grantpt(e->master) != 0 || unlockpt(e->master) != 0 ||
        (name = ptsname(e->master)) == NULL) {
        fprintf(stderr, "fgslam-sim: %s: cannot open a pseudo-terminal: %s\n", e->name, strerror(errno));
        if (e->master >= 0) {
            close(e->master);
        }
        e->master = -1;
        return false;
    }
    snprintf(e->slave, sizeof e->slave, "%s", name);
    fcntl(e->master, F_SETFL, fcntl(e->master, F_GETFL) | O_NONBLOCK);
    /* raw from the start: a fresh slave echoes, which would loop our output back */
    pty_raw(e->master);
    if (opt->link_dir != NULL) {
        char tmp[600];
        snprintf(e->link, sizeof e->link, "%s/%s", opt->link_dir, e->name);
        snprintf(tmp, sizeof tmp, "%s.tmp", e->link);
        unlink(tmp);
        if (symlink(e->slave, tmp) != 0 || rename(tmp, e->link) != 0) {
            fprintf(stderr, "fgslam-sim: %s: cannot link %s: %s\n", e->name, e->link, strerror(errno));
        }
    }
    e->peer = false;
    e->qhead = e->qlen = 0;
    e->credit = 0;
    e->last_pace = fgs_clock_mono_s();
    return true;
}

static void pty_destroy(pty_end *e)
{
    if (e->master >= 0) {
        close(e->master);
    }
    e->master = -1;
    e->peer = false;
    e->qlen = 0;
}

/* Host's baud rate as set on the slave (shared termios). */
static uint32_t host_baud_of(const pty_end *e)
{
    struct termios t;
    speed_t s;
    if (tcgetattr(e->master, &t) != 0) {
        return 0;
    }
    s = cfgetospeed(&t);
    if (speed_to_baud(s) != 0) {
        return speed_to_baud(s);
    }
#if defined(B500000)
    if (s == B500000) {
        return 500000;
    }
#endif
    /* glibc without B500000 exposed: B500000 is 0010005 on Linux */
    return s == (speed_t)0010005 ? 500000u : 0u;
}

static bool faults_on(const pty_end *e, int dev)
{
    (void)e;
    return (opt->fault_devices & dev) != 0;
}

static void enqueue(pty_end *e, const uint8_t *b, size_t n)
{
    size_t i;
    if (e->down || !e->peer) {
        return; /* nobody listening: a real line just loses it */
    }
    if (e->qlen + n > OUTQ) {
        e->overruns++;
        return;
    }
    for (i = 0; i < n; i++) {
        e->q[(e->qhead + e->qlen + i) % OUTQ] = b[i];
    }
    e->qlen += n;
}

/* Sends what the baud rate allows, with faults applied byte by byte. */
static void pump(pty_end *e, int dev, double now)
{
    uint8_t chunk[512];
    size_t n = 0, allowed;
    bool mismatch;
    if (e->down || e->master < 0) {
        return;
    }
    e->credit += (now - e->last_pace) * (double)e->baud / 10.0;
    e->last_pace = now;
    if (e->qlen == 0 || e->stalled) {
        if (e->credit > 1) {
            e->credit = 1; /* an idle line does not save up a burst: a UART sends at its rate */
        }
        return;
    }
    allowed = e->credit >= 1 ? (size_t)e->credit : 0;
    if (allowed > sizeof chunk) {
        allowed = sizeof chunk;
    }
    mismatch = opt->baud_check && e->host_baud != 0 && e->host_baud != e->baud;
    while (n < allowed && e->qlen > 0) {
        uint8_t b = e->q[e->qhead];
        e->qhead = (e->qhead + 1) % OUTQ;
        e->qlen--;
        e->credit -= 1;
        if (mismatch) {
            b = (uint8_t)(fgs_rng_next(&rng) >> 24); /* framing at the wrong rate: noise */
            e->garbled++;
        } else if (faults_on(e, dev) && chance(opt->drop)) {
            e->dropped++;
            continue;
        } else if (faults_on(e, dev) && chance(opt->corrupt)) {
            b ^= (uint8_t)(1u + fgs_rng_below(&rng, 255));
            e->corrupted++;
        }
        chunk[n++] = b;
    }
    if (n > 0) {
        ssize_t w = write(e->master, chunk, n);
        if (w > 0) {
            e->sent += (unsigned long)w;
            if (e->capture != NULL) {
                fwrite(chunk, 1, (size_t)w, e->capture);
            }
        }
    }
}

/* ---- LMS200 ------------------------------------------------------------------ */
typedef struct lms_dev {
    pty_end end;
    fgs_lms_parser parser;
    uint32_t pending_baud;
    bool streaming;
    bool install;
    uint8_t mode;        /* operating mode byte of the last accepted 0x20 (0x25 after power-on) */
    uint16_t angle, res;
    uint8_t cfg[FGS_LMS_CONFIG_BYTES];
    uint32_t seen_bad_crc;
    double config_due;   /* a configuration write in progress: its 0xF7 reply is due then (0: none) */
    uint8_t config_ok;   /* that reply's accepted byte */
    unsigned long busy_telegrams; /* telegrams that arrived while a configuration write was in progress */
    size_t next_scan;    /* log-rate mode: next log scan to send */
    unsigned long scans_sent, scans_missed, scans_busy;
} lms_dev;

static void lms_power_on(lms_dev *d)
{
    fgs_lms_parser_init(&d->parser, FGS_LMS_FROM_HOST);
    d->end.baud = 9600;
    d->pending_baud = 0;
    d->streaming = false;
    d->install = false;
    d->mode = FGS_LMS_MODE_REQUEST;
    d->config_due = 0;
    d->angle = 180;
    d->res = 50;
    memset(d->cfg, 0, sizeof d->cfg);
    d->cfg[FGS_LMS_CFG_MEASURING_MODE] = FGS_LMS_MEAS_8M_FA_FB_DAZZLE;
    d->cfg[FGS_LMS_CFG_UNITS] = FGS_LMS_UNITS_CM;
    d->seen_bad_crc = 0;
}

static void lms_reply(lms_dev *d, uint8_t cmd, const uint8_t *data, size_t n)
{
    uint8_t out[FGS_LMS_MAX_TELEGRAM];
    size_t len;
    if (fgs_lms_frame_reply(FGS_LMS_ADDR, cmd, data, n, 0x10, out, sizeof out, &len) == FGS_OK) {
        enqueue(&d->end, out, len);
    }
}

/* One log scan as the device would see it with its current variant. */
static void lms_send_scan(lms_dev *d, const log_scan *s)
{
    static uint16_t v[FGS_LMS_MAX_VALUES];
    static uint8_t out[FGS_LMS_MAX_TELEGRAM];
    uint16_t n = (uint16_t)(d->angle * 100 / d->res + 1), j;
    uint16_t mask = fgs_lms_range_mask(d->cfg[FGS_LMS_CFG_MEASURING_MODE]);
    bool cm = d->cfg[FGS_LMS_CFG_UNITS] == FGS_LMS_UNITS_CM;
    fgs_lms_values_meta meta;
    size_t len;
    if (mask == 0) {
        mask = 0x1FFF;
    }
    for (j = 0; j < n; j++) {
        double a = (-(double)d->angle / 2.0 + j * d->res / 100.0) * M_PI / 180.0;
        double fi = (a - s->amin) / s->step;
        long i = lround(fi);
        uint16_t code = mask; /* "no measurement" */
        if (i >= 0 && i < s->n && fabs(fi - (double)i) < 0.5 + 1e-6 && s->mm[i] != 0) {
            uint32_t u = cm ? (s->mm[i] + 5u) / 10u : s->mm[i];
            code = u < (uint32_t)mask - 8u ? (uint16_t)u : mask;
        }
        v[j] = code;
    }
    meta.units = cm ? FGS_LMS_UNITS_CM : FGS_LMS_UNITS_MM;
    meta.partial = false;
    meta.partial_index = 0;
    meta.has_index = false;
    meta.index = 0;
    meta.status = 0x10;
    if (fgs_lms_build_values(FGS_LMS_ADDR, v, n, &meta, out, sizeof out, &len) == FGS_OK) {
        size_t before = d->end.overruns;
        enqueue(&d->end, out, len);
        if (d->end.overruns == before && d->end.peer && !d->end.down) {
            d->scans_sent++;
        }
    }
}

/* The 0xB1 status block (FGS_LMS_STATUS_BYTES, after the command byte) at
 * the offsets sicktoolbox's _getSickStatus reads (its payload index minus
 * one: the command byte is its index 0); fields the drivers do not read are
 * zero. Values: see docs/protocols.md. */
static void lms_status_block(const lms_dev *d, uint8_t st[FGS_LMS_STATUS_BYTES])
{
    memset(st, 0, FGS_LMS_STATUS_BYTES);
    memcpy(st + 0, "V02.30 ", 7);                     /* system software version */
    st[7] = d->mode;                                  /* operating mode */
    st[8] = 0;                                        /* device status: 0 no error */
    st[66] = 75;                                      /* motor revolutions (u16), scans per second */
    st[101] = d->cfg[FGS_LMS_CFG_MEASURING_MODE];     /* measuring mode */
    st[106] = (uint8_t)d->angle;                      /* scan angle, deg (u16) */
    st[107] = (uint8_t)(d->angle >> 8);
    st[108] = (uint8_t)d->res;                        /* angular resolution, 0.01 deg (u16) */
    st[109] = (uint8_t)(d->res >> 8);
    st[119] = FGS_LMS_ADDR;                           /* device address */
    st[121] = d->cfg[FGS_LMS_CFG_UNITS];              /* measured value unit */
    st[122] = 0;                                      /* laser on */
    memcpy(st + 123, "V01.10 ", 7);                   /* boot PROM version */
}

/* The 0xF7 reply of a configuration write, once its (EEPROM) time is over. */
static void lms_config_done(lms_dev *d)
{
    uint8_t data[1 + FGS_LMS_CONFIG_BYTES];
    data[0] = d->config_ok;
    memcpy(data + 1, d->cfg, FGS_LMS_CONFIG_BYTES);
    d->config_due = 0;
    lms_reply(d, FGS_LMS_REPLY_CONFIGURE, data, sizeof data);
}

static void lms_handle(lms_dev *d, const fgs_lms_telegram *t, const log_scan *current)
{
    static const uint8_t ack = FGS_LMS_ACK;
    uint8_t data[FGS_LMS_STATUS_BYTES];
    if (d->config_due > 0) {
        /* writing its EEPROM: the device does not listen (the host must wait) */
        d->busy_telegrams++;
        if (opt->verbose) {
            fgs_clock_log("lms: telegram 0x%02X ignored: configuration write in progress", t->cmd);
        }
        return;
    }
    enqueue(&d->end, &ack, 1);
    if (opt->verbose) {
        fgs_clock_log("lms: telegram 0x%02X (%u data bytes) at %u baud", t->cmd, t->data_len, (unsigned)d->end.baud);
    }
    switch (t->cmd) {
    case FGS_LMS_CMD_MODE: {
        uint8_t mode = t->data_len > 0 ? t->data[0] : 0xFF;
        uint32_t baud;
        data[0] = FGS_LMS_MODE_OK;
        if (mode == FGS_LMS_MODE_INSTALL) {
            if (t->data_len == 1 + FGS_LMS_PASSWORD_BYTES &&
                memcmp(t->data + 1, FGS_LMS_PASSWORD, FGS_LMS_PASSWORD_BYTES) == 0) {
                d->install = true;
                d->streaming = false;
                d->mode = mode;
            } else {
                data[0] = FGS_LMS_MODE_BAD_PASSWORD;
            }
        } else if (mode == FGS_LMS_MODE_STREAM) {
            d->streaming = true;
            d->install = false;
            d->mode = mode;
        } else if (mode == FGS_LMS_MODE_REQUEST) {
            d->streaming = false;
            d->install = false;
            d->mode = mode;
        } else if (fgs_lms_mode_baud(mode, &baud) == FGS_OK) {
            d->pending_baud = baud; /* after this reply has gone out */
        } else {
            data[0] = FGS_LMS_MODE_FAULT;
        }
        lms_reply(d, FGS_LMS_REPLY_MODE, data, 1);
        break;
    }
    case FGS_LMS_CMD_VARIANT: {
        uint16_t a = t->data_len >= 4 ? (uint16_t)(t->data[0] | (t->data[1] << 8)) : 0;
        uint16_t r = t->data_len >= 4 ? (uint16_t)(t->data[2] | (t->data[3] << 8)) : 0;
        bool ok = (a == 100 || a == 180) && (r == 25 || r == 50 || r == 100) && !(a == 180 && r == 25);
        if (ok) {
            d->angle = a;
            d->res = r;
        }
        data[0] = ok ? 0x01 : 0x00;
        data[1] = (uint8_t)d->angle;
        data[2] = (uint8_t)(d->angle >> 8);
        data[3] = (uint8_t)d->res;
        data[4] = (uint8_t)(d->res >> 8);
        lms_reply(d, FGS_LMS_REPLY_VARIANT, data, 5);
        break;
    }
    case FGS_LMS_CMD_READ_CONFIG:
        lms_reply(d, FGS_LMS_REPLY_CONFIG, d->cfg, FGS_LMS_CONFIG_BYTES);
        break;
    case FGS_LMS_CMD_CONFIGURE:
        if (d->install && t->data_len == FGS_LMS_CONFIG_BYTES &&
            (t->data[FGS_LMS_CFG_UNITS] == FGS_LMS_UNITS_CM || t->data[FGS_LMS_CFG_UNITS] == FGS_LMS_UNITS_MM) &&
            fgs_lms_range_mask(t->data[FGS_LMS_CFG_MEASURING_MODE]) != 0) {
            memcpy(d->cfg, t->data, FGS_LMS_CONFIG_BYTES);
            d->config_ok = 0x01;
            if (opt->lms_config_delay > 0) {
                /* the EEPROM write: the reply comes when it is done */
                d->config_due = fgs_clock_mono_s() + opt->lms_config_delay;
                break;
            }
        } else {
            d->config_ok = 0x00;
        }
        lms_config_done(d);
        break;
    case FGS_LMS_CMD_STATUS:
        lms_status_block(d, data);
        lms_reply(d, FGS_LMS_REPLY_STATUS, data, FGS_LMS_STATUS_BYTES);
        break;
    case FGS_LMS_CMD_ERRORS:
        /* (type, number) pairs of the errors held: none */
        lms_reply(d, FGS_LMS_REPLY_ERRORS, NULL, 0);
        break;
    case FGS_LMS_CMD_TYPE:
        lms_reply(d, FGS_LMS_REPLY_TYPE, (const uint8_t *)FGS_SIM_LMS_TYPE, sizeof FGS_SIM_LMS_TYPE - 1);
        break;
    case FGS_LMS_CMD_REQ_VALUES:
        if (current != NULL) {
            lms_send_scan(d, current);
        }
        break;
    case FGS_LMS_CMD_RESET:
        lms_reply(d, FGS_LMS_REPLY_RESET, NULL, 0);
        lms_power_on(d); /* back at 9600 once the queue has drained */
        break;
    default:
        lms_reply(d, FGS_LMS_REPLY_NOT_ACK, NULL, 0);
        break;
    }
}

/* ---- Pioneer -------------------------------------------------------------------- */
typedef struct pio_dev {
    pty_end end;
    fgs_p2os_parser parser;
    fgs_p2os_params params;
    int sync;           /* 0 idle, 1 SYNC0 echoed, 2 SYNC1 echoed, 3 connected */
    bool open;          /* SIPs flowing */
    bool motors;
    double last_rx;
    bool tripped;       /* watchdog stopped the robot */
    unsigned long trips;
    double cmd_v, cmd_w; /* commanded: mm/s, rad/s */
    double act_v, act_w; /* what the motors do, ramped to the command: mm/s, rad/s */
    double vmax, wmax;   /* SETV mm/s, SETRV deg/s */
    double acc, dec;     /* SETA mm/s^2 */
    double racc, rdec;   /* SETRA deg/s^2 */
    bool commanded;
    double next_sip;
    double x, y, th;    /* the robot's own odometry, metres and radians */
    fgs_carmen_pose last_rel;
    bool have_rel;
    double v, w;        /* last motion, for the SIP velocity fields */
    unsigned long sips;
} pio_dev;

/* The sim's motion limits: its own choice for a P3-AT class robot (the
 * "Top" values cap what SETV/SETA/SETRV/SETRA may ask; the others are the
 * values after a connection, sent in the configuration packet). */
#define PIO_VEL_TOP 1200.0   /* mm/s */
#define PIO_RVEL_TOP 300.0   /* deg/s */
#define PIO_ACC_TOP 1000.0   /* mm/s^2 */
#define PIO_RACC_TOP 300.0   /* deg/s^2 */
#define PIO_VEL_MAX 750.0
#define PIO_RVEL_MAX 100.0
#define PIO_ACC 300.0
#define PIO_RACC 100.0

static void pio_reset_session(pio_dev *d)
{
    fgs_p2os_parser_init(&d->parser);
    d->sync = 0;
    d->open = false;
    d->commanded = false;
    d->cmd_v = d->cmd_w = 0;
    d->act_v = d->act_w = 0;
    d->vmax = PIO_VEL_MAX;
    d->wmax = PIO_RVEL_MAX;
    d->acc = d->dec = PIO_ACC;
    d->racc = d->rdec = PIO_RACC;
}

static double clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* Moves x toward target by at most rate * dt (accel when the magnitude grows, decel otherwise). */
static double ramp(double x, double target, double accel, double decel, double dt)
{
    bool speeding_up = fabs(target) > fabs(x) && (x == 0 || (x > 0) == (target > 0));
    double step = (speeding_up ? accel : decel) * dt;
    if (target > x) {
        return x + step >= target ? target : x + step;
    }
    return x - step <= target ? target : x - step;
}

static void pio_send(pio_dev *d, const uint8_t *pl, size_t n)
{
    uint8_t out[FGS_P2OS_MAX_PACKET];
    size_t len;
    if (fgs_p2os_frame(pl, n, out, sizeof out, &len) == FGS_OK) {
        enqueue(&d->end, out, len);
    }
}

static void pio_send_config(pio_dev *d);

static void pio_handle(pio_dev *d, const fgs_p2os_packet *pk, double now)
{
    fgs_p2os_command c;
    if (fgs_p2os_decode_command(pk, &c) != FGS_OK) {
        return;
    }
    d->last_rx = now;
    d->tripped = false;
    if (d->sync < 3) {
        /* the handshake: each SYNC echoed, in order; anything else restarts it */
        if (c.cmd == FGS_P2OS_SYNC0 && pk->len == 1) {
            pio_send(d, pk->payload, 1);
            d->sync = 1;
        } else if (c.cmd == FGS_P2OS_SYNC1 && pk->len == 1 && d->sync == 1) {
            pio_send(d, pk->payload, 1);
            d->sync = 2;
        } else if (c.cmd == FGS_P2OS_SYNC2 && pk->len == 1 && d->sync == 2) {
            fgs_p2os_robot_id id;
            uint8_t out[FGS_P2OS_MAX_PACKET];
            size_t len;
            snprintf(id.name, sizeof id.name, "fgslam-sim");
            snprintf(id.klass, sizeof id.klass, "Pioneer");
            snprintf(id.subclass, sizeof id.subclass, "p3at-sh");
            if (fgs_p2os_build_sync2_reply(&id, out, sizeof out, &len) == FGS_OK) {
                enqueue(&d->end, out, len);
            }
            d->sync = 3;
        } else {
            d->sync = 0;
        }
        return;
    }
    switch (c.cmd) {
    case FGS_P2OS_OPEN: d->open = true; d->next_sip = now; break;
    case FGS_P2OS_CLOSE:
        pio_reset_session(d);
        d->motors = false;
        break;
    case FGS_P2OS_ENABLE: d->motors = c.value != 0; break;
    case FGS_P2OS_SETO:
        d->x = d->y = d->th = 0;
        break;
    case FGS_P2OS_VEL:
        d->cmd_v = clampd(c.value, -d->vmax, d->vmax);
        d->commanded = d->commanded || d->cmd_v != 0 || d->cmd_w != 0;
        break;
    case FGS_P2OS_RVEL:
        d->cmd_w = clampd(c.value, -d->wmax, d->wmax) * M_PI / 180.0;
        d->commanded = d->commanded || d->cmd_v != 0 || d->cmd_w != 0;
        break;
    case FGS_P2OS_SETV:
        d->vmax = clampd(fabs((double)c.value), 0, PIO_VEL_TOP);
        break;
    case FGS_P2OS_SETRV:
        d->wmax = clampd(fabs((double)c.value), 0, PIO_RVEL_TOP);
        break;
    case FGS_P2OS_SETA:
        /* positive: acceleration, negative: deceleration; 0 changes nothing */
        if (c.value > 0) {
            d->acc = clampd(c.value, 1, PIO_ACC_TOP);
        } else if (c.value < 0) {
            d->dec = clampd(-(double)c.value, 1, PIO_ACC_TOP);
        }
        break;
    case FGS_P2OS_SETRA:
        if (c.value > 0) {
            d->racc = clampd(c.value, 1, PIO_RACC_TOP);
        } else if (c.value < 0) {
            d->rdec = clampd(-(double)c.value, 1, PIO_RACC_TOP);
        }
        break;
    case FGS_P2OS_CONFIG:
        pio_send_config(d);
        break;
    case FGS_P2OS_VEL2: {
        int l = (int8_t)(uint8_t)((uint32_t)c.value >> 8), r = (int8_t)(uint8_t)c.value;
        double lv = l * d->params.vel2_divisor, rv = r * d->params.vel2_divisor;
        d->cmd_v = (lv + rv) / 2.0;
        d->cmd_w = (rv - lv) * (d->params.diff_conv_urad / 1e6) / 2.0;
        d->commanded = d->commanded || l != 0 || r != 0;
        break;
    }
    case FGS_P2OS_STOP:
        d->cmd_v = d->cmd_w = 0; /* decelerates to a stop */
        break;
    case FGS_P2OS_E_STOP:
        d->cmd_v = d->cmd_w = 0;
        d->act_v = d->act_w = 0;
        d->commanded = false;
        break;
    default: break; /* PULSE and everything else: the watchdog was fed above */
    }
}

/* Moves the robot's odometry: along the log while playing, by the commanded
 * velocities when commanded. */
static void pio_move(pio_dev *d, const logdata *L, double play_t, bool playing, double dt)
{
    fgs_carmen_pose rel = odom_at(L, play_t);
    d->v = d->w = 0;
    if (!d->have_rel) {
        d->last_rel = rel;
        d->have_rel = true;
    }
    if (playing) {
        fgs_carmen_pose step, cur, next;
        fgs_carmen_pose_between(&d->last_rel, &rel, &step);
        cur.x = d->x;
        cur.y = d->y;
        cur.theta = d->th;
        fgs_carmen_pose_compose(&cur, &step, &next);
        if (dt > 0) {
            d->v = sqrt(step.x * step.x + step.y * step.y) / dt * (step.x < 0 ? -1 : 1);
            d->w = step.theta / dt;
        }
        d->x = next.x;
        d->y = next.y;
        d->th = wrap_pi(next.theta);
    } else if (d->commanded && d->motors && !d->tripped) {
        /* the motors follow the command within the SETA/SETRA limits */
        d->act_v = ramp(d->act_v, d->cmd_v, d->acc, d->dec, dt);
        d->act_w = ramp(d->act_w, d->cmd_w, d->racc * M_PI / 180.0, d->rdec * M_PI / 180.0, dt);
        d->v = d->act_v / 1000.0;
        d->w = d->act_w;
        d->x += d->v * cos(d->th) * dt;
        d->y += d->v * sin(d->th) * dt;
        d->th = wrap_pi(d->th + d->w * dt);
        if (d->cmd_v == 0 && d->cmd_w == 0 && d->act_v == 0 && d->act_w == 0) {
            d->commanded = false; /* stopped: the log drives again */
        }
    } else {
        d->act_v = d->act_w = 0;
        if (d->cmd_v == 0 && d->cmd_w == 0) {
            d->commanded = false;
        }
    }
    d->last_rel = rel;
}

static void pio_send_sip(pio_dev *d)
{
    fgs_p2os_sip s;
    uint8_t out[FGS_P2OS_MAX_PACKET];
    size_t len;
    double dist = d->params.dist_conv_q16 / 65536.0, vel = d->params.vel_conv_q16 / 65536.0;
    double diff = d->params.diff_conv_urad / 1e6;
    long xu = lround(d->x * 1000.0 / dist), yu = lround(d->y * 1000.0 / dist);
    long th = lround(d->th / (d->params.angle_conv_nrad * 1e-9));
    double l = d->v * 1000.0 - d->w / diff, r = d->v * 1000.0 + d->w / diff;
    memset(&s, 0, sizeof s);
    s.type = (d->v != 0 || d->w != 0) ? FGS_P2OS_SIP_MOVING : FGS_P2OS_SIP_STOPPED;
    s.xpos = (uint16_t)((unsigned long)xu & 0x7FFFu);
    s.ypos = (uint16_t)((unsigned long)yu & 0x7FFFu);
    s.thpos = (int16_t)th;
    s.lvel = (int16_t)lround(l / vel);
    s.rvel = (int16_t)lround(r / vel);
    s.battery_dv = 128;
    s.flags = d->motors ? 1u : 0u;
    s.sonar_count = 0; /* no sonar model: every SIP says "no new readings" */
    s.trailing = PIO_SIP_TAIL;
    if (fgs_p2os_build_sip(&s, out, sizeof out, &len) == FGS_OK && len >= 5 + PIO_SIP_TAIL) {
        /* the ARCOS fields after the sonar readings, in the order ARIA's
         * ArRobot::processMotorPacket reads them */
        uint8_t pl[FGS_P2OS_MAX_PAYLOAD];
        size_t n = len - 5, k = n - PIO_SIP_TAIL;
        long rot = lround(d->w * 180.0 / M_PI * 10.0);
        memcpy(pl, out + 3, n);
        pl[k + 0] = 0;                                        /* analog port selected (u16) */
        pl[k + 1] = 0;
        pl[k + 2] = 0;                                        /* analog */
        pl[k + 3] = 0;                                        /* digital in */
        pl[k + 4] = 0;                                        /* digital out */
        pl[k + 5] = (uint8_t)(s.battery_dv * 10u & 0xFFu);    /* battery, 0.1 V (u16) */
        pl[k + 6] = (uint8_t)((s.battery_dv * 10u) >> 8);
        pl[k + 7] = 0;                                        /* charge state: not charging */
        pl[k + 8] = (uint8_t)((unsigned long)rot & 0xFFu);    /* rotation speed, 0.1 deg/s (i16) */
        pl[k + 9] = (uint8_t)(((unsigned long)rot >> 8) & 0xFFu);
        pl[k + 10] = 0;                                       /* fault flags (u16) */
        pl[k + 11] = 0;
        if (fgs_p2os_frame(pl, n, out, sizeof out, &len) == FGS_OK) {
            enqueue(&d->end, out, len);
            d->sips++;
        }
    }
}

/* Appends a little-endian field to a packet under construction. */
static void put_u(uint8_t *pl, size_t *n, unsigned long v, unsigned bytes)
{
    unsigned i;
    for (i = 0; i < bytes; i++) {
        pl[(*n)++] = (uint8_t)((v >> (8 * i)) & 0xFFu);
    }
}

static void put_str(uint8_t *pl, size_t *n, const char *str)
{
    size_t l = strlen(str) + 1;
    memcpy(pl + *n, str, l);
    *n += l;
}

/* The configuration packet (0x20), in the field order of ARIA's
 * ArRobotConfigPacketReader; values: the sim's limits and P3-AT class
 * figures (docs/protocols.md). */
static void pio_send_config(pio_dev *d)
{
    uint8_t pl[FGS_P2OS_MAX_PAYLOAD];
    size_t n = 0;
    pl[n++] = FGS_P2OS_CONFIG_PACKET;
    put_str(pl, &n, "Pioneer");       /* type */
    put_str(pl, &n, "p3at-sh");       /* subtype */
    put_str(pl, &n, "fgslam-sim");    /* serial number */
    put_u(pl, &n, 0, 1);              /* (four motors) */
    put_u(pl, &n, (unsigned long)PIO_RVEL_TOP, 2);
    put_u(pl, &n, (unsigned long)PIO_VEL_TOP, 2);
    put_u(pl, &n, (unsigned long)PIO_RACC_TOP, 2);
    put_u(pl, &n, (unsigned long)PIO_ACC_TOP, 2);
    put_u(pl, &n, 1000, 2);           /* PWM max */
    put_str(pl, &n, "fgslam-sim");    /* name */
    put_u(pl, &n, (unsigned long)lround(SIP_PERIOD_S * 1000), 1); /* SIP cycle, ms */
    put_u(pl, &n, 0, 1);              /* host baud: 0 = 9600 */
    put_u(pl, &n, 0, 1);              /* aux1 baud */
    put_u(pl, &n, 0, 2);              /* gripper */
    put_u(pl, &n, 0, 2);              /* front sonar */
    put_u(pl, &n, 0, 1);              /* rear sonar */
    put_u(pl, &n, 110, 2);            /* low battery, 0.1 V */
    put_u(pl, &n, 16570, 2);          /* revcount */
    put_u(pl, &n, (unsigned long)(WATCHDOG_S * 1000), 2); /* watchdog, ms */
    put_u(pl, &n, 0, 1);              /* normal motor packets */
    put_u(pl, &n, 255, 2);            /* stall value */
    put_u(pl, &n, 100, 2);            /* stall count */
    put_u(pl, &n, 300, 2);            /* joystick vel */
    put_u(pl, &n, 50, 2);             /* joystick rot vel */
    put_u(pl, &n, (unsigned long)lround(d->wmax), 2);
    put_u(pl, &n, (unsigned long)lround(d->vmax), 2);
    put_u(pl, &n, (unsigned long)lround(d->racc), 2);
    put_u(pl, &n, (unsigned long)lround(d->rdec), 2);
    put_u(pl, &n, 40, 2);             /* rot KP */
    put_u(pl, &n, 20, 2);             /* rot KV */
    put_u(pl, &n, 0, 2);              /* rot KI */
    put_u(pl, &n, (unsigned long)lround(d->acc), 2);
    put_u(pl, &n, (unsigned long)lround(d->dec), 2);
    put_u(pl, &n, 40, 2);             /* trans KP */
    put_u(pl, &n, 30, 2);             /* trans KV */
    put_u(pl, &n, 0, 2);              /* trans KI */
    put_u(pl, &n, 5, 1);              /* front bumpers */
    put_u(pl, &n, 5, 1);              /* rear bumpers */
    put_u(pl, &n, 0, 1);              /* charger */
    put_u(pl, &n, 40, 1);             /* sonar cycle, ms */
    put_u(pl, &n, 0, 1);              /* reset baud: no (the host stays at 9600) */
    put_u(pl, &n, 0, 1);              /* gyro type: none */
    put_u(pl, &n, 0, 2);              /* drift factor */
    put_u(pl, &n, 0, 1);              /* aux2 baud */
    put_u(pl, &n, 0, 1);              /* aux3 baud */
    put_u(pl, &n, 0, 2);              /* ticks per mm */
    put_u(pl, &n, 0, 2);              /* shutdown voltage */
    put_str(pl, &n, "fgslam-sim");    /* firmware version */
    put_u(pl, &n, 0, 2);              /* gyro CW */
    put_u(pl, &n, 0, 2);              /* gyro CCW */
    put_u(pl, &n, 0, 1);              /* kinematics delay */
    put_u(pl, &n, 0, 2);              /* lateral vel top */
    put_u(pl, &n, 0, 2);              /* lateral accel top */
    put_u(pl, &n, 0, 2);              /* lateral vel max */
    put_u(pl, &n, 0, 2);              /* lateral accel */
    put_u(pl, &n, 0, 2);              /* lateral decel */
    put_u(pl, &n, 0, 2);              /* charge threshold */
    put_u(pl, &n, 0, 1);              /* PDB port */
    put_u(pl, &n, 0, 2);              /* gyro rate limit */
    put_u(pl, &n, 0, 1);              /* high temperature shutdown */
    put_u(pl, &n, 0, 2);              /* power bits */
    put_u(pl, &n, 0, 1);              /* battery type */
    put_u(pl, &n, 0, 2);              /* state of charge low */
    put_u(pl, &n, 0, 2);              /* state of charge shutdown */
    put_str(pl, &n, "");              /* boot loader version */
    put_u(pl, &n, 0, 4);              /* config flags */
    put_u(pl, &n, 0, 2);              /* gyro firmware version */
    pio_send(d, pl, n);
}

/* ---- main -------------------------------------------------------------------------- */
static void usage(void)
{
    fprintf(stderr, "usage: fgslam-sim LOG [--speed X] [--skip N] [--scans N] [--lms-rate continuous|log]\n"
                    "       [--lms-config-delay S]\n"
                    "       [--linger S] [--link-dir DIR] [--capture-lms FILE] [--clock FILE] [--scan-log FILE]\n"
                    "       [--start-now] [--odom-lines] [--verbose]\n"
                    "       [--no-baud-check] [--fault-device lms|pioneer|both] [--corrupt-rate P]\n"
                    "       [--drop-rate P] [--disconnect-after S] [--disconnect-for D] [--stall-after S]\n"
                    "       [--stall-for D] [--seed N]\n");
}

static bool parse(int argc, char **argv, options *o)
{
    int i;
    memset(o, 0, sizeof *o);
    o->speed = 1.0;
    o->continuous = true; /* a real LMS streams back to back */
    o->lms_config_delay = 1.0;
    o->linger = 2.0;
    o->baud_check = true;
    o->fault_devices = DEV_LMS | DEV_PIONEER;
    o->disconnect_for = 2.0;
    o->stall_for = 3.0;
    o->seed = 1;
    o->disconnect_after = -1;
    o->stall_after = -1;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--start-now") == 0) {
            o->start_now = true;
            continue;
        }
        if (strcmp(a, "--odom-lines") == 0) {
            o->odom_lines = true;
            continue;
        }
        if (strcmp(a, "--verbose") == 0) {
            o->verbose = true;
            continue;
        }
        if (strcmp(a, "--no-baud-check") == 0) {
            o->baud_check = false;
            continue;
        }
        if (a[0] != '-') {
            if (o->log != NULL) {
                return false;
            }
            o->log = a;
            continue;
        }
        if (v == NULL) {
            return false;
        }
        i++;
        if (strcmp(a, "--speed") == 0) {
            o->speed = atof(v);
        } else if (strcmp(a, "--skip") == 0) {
            o->skip = atol(v);
        } else if (strcmp(a, "--scans") == 0) {
            o->scans = atol(v);
        } else if (strcmp(a, "--lms-rate") == 0) {
            if (strcmp(v, "continuous") == 0) {
                o->continuous = true;
            } else if (strcmp(v, "log") == 0) {
                o->continuous = false;
            } else {
                return false;
            }
        } else if (strcmp(a, "--lms-config-delay") == 0) {
            o->lms_config_delay = atof(v);
            if (!(o->lms_config_delay >= 0 && o->lms_config_delay <= 60)) {
                return false;
            }
        } else if (strcmp(a, "--linger") == 0) {
            o->linger = atof(v);
        } else if (strcmp(a, "--link-dir") == 0) {
            o->link_dir = v;
        } else if (strcmp(a, "--capture-lms") == 0) {
            o->capture = v;
        } else if (strcmp(a, "--clock") == 0) {
            o->clock = v;
        } else if (strcmp(a, "--scan-log") == 0) {
            o->scan_log = v;
        } else if (strcmp(a, "--fault-device") == 0) {
            o->fault_devices = strcmp(v, "lms") == 0 ? DEV_LMS
                               : strcmp(v, "pioneer") == 0 ? DEV_PIONEER
                               : strcmp(v, "both") == 0 ? DEV_LMS | DEV_PIONEER : 0;
            if (o->fault_devices == 0) {
                return false;
            }
        } else if (strcmp(a, "--corrupt-rate") == 0) {
            o->corrupt = atof(v);
        } else if (strcmp(a, "--drop-rate") == 0) {
            o->drop = atof(v);
        } else if (strcmp(a, "--disconnect-after") == 0) {
            o->disconnect_after = atof(v);
        } else if (strcmp(a, "--disconnect-for") == 0) {
            o->disconnect_for = atof(v);
        } else if (strcmp(a, "--stall-after") == 0) {
            o->stall_after = atof(v);
        } else if (strcmp(a, "--stall-for") == 0) {
            o->stall_for = atof(v);
        } else if (strcmp(a, "--seed") == 0) {
            o->seed = (uint32_t)strtoul(v, NULL, 10);
        } else {
            return false;
        }
    }
    return o->log != NULL && o->speed > 0 && o->corrupt >= 0 && o->corrupt <= 1 && o->drop >= 0 && o->drop <= 1;
}

/* Reads what the host sent; false when the slave side is not open. */
static bool drain_input(pty_end *e, uint8_t *buf, size_t cap, size_t *got)
{
    struct pollfd pfd;
    ssize_t n;
    *got = 0;
    pfd.fd = e->master;
    pfd.events = POLLIN;
    pfd.revents = 0;
    if (poll(&pfd, 1, 0) < 0) {
        return e->peer;
    }
    if ((pfd.revents & POLLHUP) != 0 && (pfd.revents & POLLIN) == 0) {
        return false;
    }
    n = read(e->master, buf, cap);
    if (n > 0) {
        *got = (size_t)n;
        e->received += (unsigned long)n;
        return true;
    }
    if (n < 0 && errno == EIO) {
        return false;
    }
    return true;
}

static void print_paths(const pty_end *e)
{
    printf("%s=%s\n", e->name, e->link[0] != '\0' ? e->link : e->slave);
    fflush(stdout);
    fgs_clock_log("%s on %s%s%s", e->name, e->slave, e->link[0] ? " via " : "", e->link);
}

static lms_dev lms;
static pio_dev pio;

int main(int argc, char **argv)
{
    options o;
    logdata L;
    double t_start, last, play_t = 0, play_start_real = 0, end_real = -1;
    bool started = false;
    bool disconnected_done = false, stall_done = false;
    double reconnect_at = -1, unstall_at = -1;
    const log_scan *current = NULL;
    size_t cur_index = 0;
    struct sigaction sa;
    FILE *scan_log = NULL;

    if (!parse(argc, argv, &o)) {
        usage();
        return 1;
    }
    opt = &o;
    if (!load_log(o.log, o.skip, o.scans, o.odom_lines, &L)) {
        return 2;
    }
    fgs_rng_seed(&rng, o.seed);
    fgs_clock_log_start("fgslam-sim");
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    memset(&lms, 0, sizeof lms);
    memset(&pio, 0, sizeof pio);
    lms.end.name = "lms";
    pio.end.name = "pioneer";
    lms_power_on(&lms);
    pio.end.baud = 9600; /* the Pioneer's host port */
    fgs_p2os_params_p3at(&pio.params);
    pio_reset_session(&pio);
    if (!pty_create(&lms.end) || !pty_create(&pio.end)) {
        return 2;
    }
    if (o.capture != NULL) {
        lms.end.capture = fopen(o.capture, "wb");
        if (lms.end.capture == NULL) {
            fprintf(stderr, "fgslam-sim: %s: %s\n", o.capture, strerror(errno));
            return 2;
        }
    }
    if (o.scan_log != NULL && (scan_log = fopen(o.scan_log, "w")) == NULL) {
        fprintf(stderr, "fgslam-sim: %s: %s\n", o.scan_log, strerror(errno));
        return 2;
    }
    print_paths(&lms.end);
    print_paths(&pio.end);
    fprintf(stderr, "fgslam-sim: %lu scans from %s, %.1f s of log at speed %g\n", (unsigned long)L.nscans, o.log,
            L.scans[L.nscans - 1].t - L.scans[0].t, o.speed);

    play_t = L.scans[0].t; /* the robot stands at the first scan until playback starts */
    t_start = last = fgs_clock_mono_s();
    while (!quit) {
        double now = fgs_clock_mono_s(), dt = now - last, up = now - t_start;
        bool playing;
        uint8_t buf[2048];
        size_t got, off;
        pty_end *ends[2];
        int k;
        last = now;
        ends[0] = &lms.end;
        ends[1] = &pio.end;

        /* ---- faults on the schedule ---- */
        if (o.disconnect_after >= 0 && !disconnected_done && up >= o.disconnect_after) {
            disconnected_done = true;
            for (k = 0; k < 2; k++) {
                if (o.fault_devices & (k == 0 ? DEV_LMS : DEV_PIONEER)) {
                    fgs_clock_log("%s disconnected at %.1f s", ends[k]->name, up);
                    pty_destroy(ends[k]);
                    ends[k]->down = true;
                }
            }
            reconnect_at = now + o.disconnect_for;
        }
        if (reconnect_at > 0 && now >= reconnect_at) {
            reconnect_at = -1;
            for (k = 0; k < 2; k++) {
                if (ends[k]->down) {
                    ends[k]->down = false;
                    if (!pty_create(ends[k])) {
                        return 2;
                    }
                    /* the cable came back; the devices kept running: the laser
                     * after a power cycle, the Pioneer waiting for a new SYNC */
                    if (k == 0) {
                        lms_power_on(&lms);
                    } else {
                        pio_reset_session(&pio);
                    }
                    print_paths(ends[k]);
                }
            }
        }
        if (o.stall_after >= 0 && !stall_done && up >= o.stall_after) {
            stall_done = true;
            for (k = 0; k < 2; k++) {
                if (o.fault_devices & (k == 0 ? DEV_LMS : DEV_PIONEER)) {
                    fgs_clock_log("%s stalls at %.1f s for %.1f s", ends[k]->name, up, o.stall_for);
                    ends[k]->stalled = true;
                }
            }
            unstall_at = now + o.stall_for;
        }
        if (unstall_at > 0 && now >= unstall_at) {
            unstall_at = -1;
            lms.end.stalled = pio.end.stalled = false;
            lms.end.qlen = pio.end.qlen = 0; /* what piled up during the stall is gone */
            fgs_clock_log("devices answer again at %.1f s", up);
        }

        /* ---- input ---- */
        for (k = 0; k < 2; k++) {
            pty_end *e = ends[k];
            bool peer;
            if (e->down || e->master < 0) {
                continue;
            }
            peer = drain_input(e, buf, sizeof buf, &got);
            if (peer && !e->peer) {
                e->last_pace = now;
            }
            if (!peer && e->peer) {
                e->qlen = 0;
            }
            e->peer = peer;
            e->host_baud = host_baud_of(e);
            if (got == 0 || e->stalled) {
                continue;
            }
            if (o.baud_check && e->host_baud != 0 && e->host_baud != e->baud) {
                e->garbled += got; /* the device cannot make sense of it */
                continue;
            }
            off = 0;
            while (off < got) {
                size_t used;
                if (k == 0) {
                    fgs_lms_event ev;
                    fgs_lms_parser_feed(&lms.parser, buf + off, got - off, &used, &ev);
                    off += used;
                    if (lms.parser.stats.bad_crc != lms.seen_bad_crc) {
                        static const uint8_t nak = FGS_LMS_NAK;
                        lms.seen_bad_crc = lms.parser.stats.bad_crc;
                        enqueue(&lms.end, &nak, 1);
                    }
                    if (ev.kind == FGS_LMS_EV_TELEGRAM) {
                        lms_handle(&lms, &ev.telegram, current);
                    } else if (ev.kind == FGS_LMS_EV_NONE) {
                        break;
                    }
                } else {
                    fgs_p2os_packet pk;
                    fgs_p2os_parser_feed(&pio.parser, buf + off, got - off, &used, &pk);
                    off += used;
                    if (pk.len > 0) {
                        pio_handle(&pio, &pk, now);
                    } else {
                        break;
                    }
                }
            }
        }

        /* ---- the Pioneer's watchdog ---- */
        if (pio.sync == 3 && !pio.tripped && now - pio.last_rx > WATCHDOG_S) {
            pio.tripped = true;
            pio.trips++;
            pio.cmd_v = pio.cmd_w = 0;
            pio.act_v = pio.act_w = 0;
            pio.commanded = false;
            fgs_clock_log("pioneer watchdog: no packet for %.1f s, robot stopped", WATCHDOG_S);
        }

        /* ---- playback clock ---- */
        if (!started && (o.start_now || (pio.motors && pio.open && lms.streaming))) {
            FILE *f;
            started = true;
            play_start_real = fgs_clock_wall_s();
            fgs_clock_log("playback starts");
            if (o.clock != NULL && (f = fopen(o.clock, "w")) != NULL) {
                fprintf(f, "%.6f %.6f %.6f\n", play_start_real, play_t, o.speed);
                fclose(f);
            }
        }
        playing = started && (o.start_now || (pio.motors && !pio.tripped && !pio.commanded));
        if (playing) {
            play_t += dt * o.speed;
        }
        while (cur_index + 1 < L.nscans && L.scans[cur_index + 1].t <= play_t) {
            cur_index++;
        }
        current = started ? &L.scans[cur_index] : &L.scans[0];

        /* ---- the laser's output ---- */
        if (lms.pending_baud != 0 && lms.end.qlen == 0) {
            lms.end.baud = lms.pending_baud;
            lms.pending_baud = 0;
        }
        if (started && !o.continuous) {
            while (lms.next_scan < L.nscans && L.scans[lms.next_scan].t <= play_t) {
                if (lms.streaming && lms.end.peer && !lms.end.stalled && !lms.end.down && lms.end.qlen > 64) {
                    /* a B0 telegram (>= 200 bytes; replies are < 64) is still on the line: like the real
                     * scanner at a low baud rate, this scan is not sent (queueing
                     * it would make it arrive later than it was taken) */
                    lms.scans_busy++;
                } else if (lms.streaming && lms.end.peer && !lms.end.stalled && !lms.end.down) {
                    lms_send_scan(&lms, &L.scans[lms.next_scan]);
                    if (scan_log != NULL) {
                        fprintf(scan_log, "%.6f %.6f %lu\n", fgs_clock_wall_s(), L.scans[lms.next_scan].t,
                                (unsigned long)lms.next_scan);
                        fflush(scan_log);
                    }
                    if (o.verbose) {
                        fgs_clock_log("lms: scan %lu sent at wall %.4f, play %.4f (log scan %.4f), odometry %.4f %.4f %.3f deg",
                               (unsigned long)lms.next_scan, fgs_clock_wall_s(), play_t, L.scans[lms.next_scan].t, pio.x,
                               pio.y, pio.th * 180 / M_PI);
                    }
                } else {
                    lms.scans_missed++;
                    if (o.verbose) {
                        fgs_clock_log("lms: scan %lu missed (%s)", (unsigned long)lms.next_scan,
                               !lms.streaming ? "not streaming" : lms.end.stalled ? "stalled" : "no host");
                    }
                }
                lms.next_scan++;
            }
        } else if (o.continuous && lms.streaming && lms.end.qlen == 0 && !lms.end.stalled && end_real < 0) {
            /* back to back, as the real scanner streams: the scene of the
             * current log scan, measured again */
            unsigned long before = lms.scans_sent;
            lms_send_scan(&lms, current);
            if (scan_log != NULL && lms.scans_sent != before) {
                fprintf(scan_log, "%.6f %.6f %lu\n", fgs_clock_wall_s(), current->t, (unsigned long)cur_index);
                fflush(scan_log);
            }
        }
        if (lms.config_due > 0 && now >= lms.config_due) {
            lms_config_done(&lms);
        }

        /* ---- the Pioneer's output ---- */
        pio_move(&pio, &L, play_t, playing, dt);
        if (pio.open && !pio.end.stalled && now >= pio.next_sip) {
            pio_send_sip(&pio);
            pio.next_sip += SIP_PERIOD_S;
            if (pio.next_sip < now) {
                pio.next_sip = now + SIP_PERIOD_S;
            }
        }

        pump(&lms.end, DEV_LMS, now);
        pump(&pio.end, DEV_PIONEER, now);

        /* ---- the end ---- */
        if (started && end_real < 0 && play_t > L.scans[L.nscans - 1].t &&
            (o.continuous || lms.next_scan >= L.nscans)) {
            end_real = now + o.linger;
            fgs_clock_log("log played (%.1f s after start)", fgs_clock_wall_s() - play_start_real);
        }
        if (end_real > 0 && now >= end_real && lms.end.qlen == 0) {
            break;
        }
        {
            struct timespec ts = {0, 1000000}; /* 1 ms: pacing granularity */
            nanosleep(&ts, NULL);
        }
    }

    fprintf(stderr,
            "fgslam-sim: lms: %lu scans sent, %lu missed (not streaming), %lu skipped (line busy), %lu bytes out, %lu in, %lu corrupted, "
            "%lu dropped, %lu garbled (baud), %lu overruns; bad CRCs seen %u; %lu telegrams during configuration writes\n",
            lms.scans_sent, lms.scans_missed, lms.scans_busy, lms.end.sent, lms.end.received, lms.end.corrupted, lms.end.dropped,
            lms.end.garbled, lms.end.overruns, lms.parser.stats.bad_crc, lms.busy_telegrams);
    fprintf(stderr,
            "fgslam-sim: pioneer: %lu SIPs, %lu bytes out, %lu in, %lu corrupted, %lu dropped, watchdog stops %lu\n",
            pio.sips, pio.end.sent, pio.end.received, pio.end.corrupted, pio.end.dropped, pio.trips);
    if (lms.end.capture != NULL) {
        fclose(lms.end.capture);
    }
    if (scan_log != NULL) {
        fclose(scan_log);
    }
    pty_destroy(&lms.end);
    pty_destroy(&pio.end);
    if (o.link_dir != NULL) {
        unlink(lms.end.link);
        unlink(pio.end.link);
    }
    free_log(&L);
    return 0;
}

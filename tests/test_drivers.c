/* What third-party drivers do, replayed byte for byte against the devices
 * they expect:
 *   - sicktoolbox's SickLMS2xx (Initialize, baud detection, SetSickVariant,
 *     SetSickMeasuringUnits, GetSickScan, Uninitialize) against fgslam-sim's
 *     LMS200: the telegrams it sends, in its order and at its baud rates,
 *     and the replies it waits for (its offsets into 0xB1, its type string);
 *   - ARIA's ArRobot::blockingConnect and disconnect (SYNC0/1/2, OPEN 1,
 *     CONFIG 1, SETV/SETA, ENABLE, VEL/RVEL, PULSE, ENABLE 0, CLOSE 1)
 *     against fgslam-sim's Pioneer: config packet, acceleration, ARCOS-size
 *     SIPs, the watchdog;
 *   - fgslam-robot's handshake against a Pioneer emulator that takes a
 *     stray CLOSE for an out-of-sequence SYNC2 and ends the session on the
 *     next CLOSE (as AMRISim does): SYNC0 first, connected in under 1 s,
 *     the clean shutdown (VEL 0, RVEL 0, ENABLE 0, CLOSE); and its LMS
 *     set-up against a configuration write slower than 3 s.
 * The programs run from $FGS_BIN_DIR (default build/bin), the log is
 * data/aces-corrected.log.gz; each test has its own temporary directory.
 */
#define _XOPEN_SOURCE 700 /* posix_openpt, mkdtemp */

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "clock.h"
#include "fgslam/lms200.h"
#include "fgslam/p2os.h"
#include "fgslam/serial.h"

#define LOG_PATH "data/aces-corrected.log.gz"

/* ---- running the tools --------------------------------------------------------------- */
typedef struct proc {
    pid_t pid;
    char dir[256];
} proc;

/* Children still running when a test fails: its teardown ends them. */
static pid_t children[8];

static void child_add(pid_t pid)
{
    size_t i;
    for (i = 0; i < sizeof children / sizeof children[0]; i++) {
        if (children[i] == 0) {
            children[i] = pid;
            return;
        }
    }
}

static void child_done(pid_t pid)
{
    size_t i;
    for (i = 0; i < sizeof children / sizeof children[0]; i++) {
        if (children[i] == pid) {
            children[i] = 0;
        }
    }
}

/* The test's temporary directories: removed by the teardown. */
static char dirs[4][256];

static int rm_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st;
    (void)flag;
    (void)ftw;
    return remove(path);
}

static int end_children(void **state)
{
    size_t i;
    (void)state;
    for (i = 0; i < sizeof children / sizeof children[0]; i++) {
        if (children[i] > 0) {
            kill(children[i], SIGKILL);
            waitpid(children[i], NULL, 0);
            children[i] = 0;
        }
    }
    for (i = 0; i < sizeof dirs / sizeof dirs[0]; i++) {
        if (dirs[i][0] != '\0') {
            nftw(dirs[i], rm_entry, 8, FTW_DEPTH | FTW_PHYS);
            dirs[i][0] = '\0';
        }
    }
    return 0;
}

static const char *bin_dir(void)
{
    const char *b = getenv("FGS_BIN_DIR");
    return b != NULL && b[0] != '\0' ? b : "build/bin";
}

static void make_dir(proc *p)
{
    const char *tmp = getenv("TMPDIR");
    size_t i;
    memset(p, 0, sizeof *p);
    snprintf(p->dir, sizeof p->dir, "%s/fgs_drivers.XXXXXX", tmp != NULL ? tmp : "/tmp");
    assert_non_null(mkdtemp(p->dir));
    for (i = 0; i < sizeof dirs / sizeof dirs[0]; i++) {
        if (dirs[i][0] == '\0') {
            snprintf(dirs[i], sizeof dirs[i], "%s", p->dir);
            break;
        }
    }
}

/* Starts BIN_DIR/name with args (NULL-terminated), stdout and stderr to p->dir/name.out/.err. */
static void spawn(proc *p, const char *name, const char *const *args)
{
    char path[512], out[512], err[512];
    const char *argv[40];
    int n = 0, fd;
    snprintf(path, sizeof path, "%s/%s", bin_dir(), name);
    snprintf(out, sizeof out, "%s/%s.out", p->dir, name);
    snprintf(err, sizeof err, "%s/%s.err", p->dir, name);
    argv[n++] = path;
    while (args[n - 1] != NULL && n < 39) {
        argv[n] = args[n - 1];
        n++;
    }
    argv[n] = NULL;
    p->pid = fork();
    assert_true(p->pid >= 0);
    if (p->pid == 0) {
        fd = open(out, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
            dup2(fd, 1);
            close(fd);
        }
        fd = open(err, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
            dup2(fd, 2);
            close(fd);
        }
        execv(path, (char *const *)argv);
        _exit(127);
    }
    child_add(p->pid);
}

static int stop(proc *p)
{
    int status = 0;
    if (p->pid > 0) {
        kill(p->pid, SIGINT);
        waitpid(p->pid, &status, 0);
        child_done(p->pid);
        p->pid = 0;
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* fgslam-sim on the log, its ptys linked as dir/lms and dir/pioneer. */
static void start_sim(proc *p, const char *const *extra)
{
    const char *args[32];
    char link[300];
    int n = 0, i;
    struct stat st;
    make_dir(p);
    args[n++] = LOG_PATH;
    args[n++] = "--scans";
    args[n++] = "40";
    args[n++] = "--link-dir";
    args[n++] = p->dir;
    for (i = 0; extra != NULL && extra[i] != NULL && n < 30; i++) {
        args[n++] = extra[i];
    }
    args[n] = NULL;
    spawn(p, "fgslam-sim", args);
    snprintf(link, sizeof link, "%s/pioneer", p->dir);
    for (i = 0; i < 200 && stat(link, &st) != 0; i++) {
        struct timespec ts = {0, 20000000};
        nanosleep(&ts, NULL);
    }
    assert_int_equal(stat(link, &st), 0);
}

static void sim_port(const proc *p, const char *dev, fgs_serial *s)
{
    char link[300];
    snprintf(link, sizeof link, "%s/%s", p->dir, dev);
    fgs_serial_init(s);
    assert_int_equal(fgs_serial_open(s, link, 9600), FGS_OK);
}

/* Whether the file p->dir/name contains text. */
static bool file_has(const proc *p, const char *name, const char *text)
{
    char path[512], buf[16384];
    size_t n;
    FILE *f;
    snprintf(path, sizeof path, "%s/%s", p->dir, name);
    f = fopen(path, "r");
    if (f == NULL) {
        return false;
    }
    n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    return strstr(buf, text) != NULL;
}

/* ---- LMS host side, as sicktoolbox -------------------------------------------------------- */
typedef struct lms_host {
    fgs_serial port;
    fgs_lms_parser parser;
    uint8_t reply[FGS_LMS_MAX_TELEGRAM]; /* the data of the last reply waited for */
    uint16_t reply_len;
    uint16_t reply_count_word;
    unsigned acks;
    uint8_t pend[1024]; /* read, not yet fed */
    size_t npend;
} lms_host;

static void lms_send(lms_host *h, uint8_t cmd, const uint8_t *data, size_t n)
{
    uint8_t tx[FGS_LMS_MAX_TELEGRAM];
    size_t len, sent;
    assert_int_equal(fgs_lms_frame_request(FGS_LMS_ADDR, cmd, data, n, tx, sizeof tx, &len), FGS_OK);
    assert_int_equal(fgs_serial_write(&h->port, tx, len, 500, &sent), FGS_OK);
}

/* Waits up to timeout_s for a telegram with command `want` (others are
 * skipped); bytes read past it wait in h->pend for the next call. */
static bool lms_wait(lms_host *h, uint8_t want, double timeout_s)
{
    double end = fgs_clock_mono_s() + timeout_s;
    for (;;) {
        size_t off = 0;
        if (h->npend == 0) {
            size_t got = 0;
            fgs_result r;
            if (fgs_clock_mono_s() >= end) {
                return false;
            }
            r = fgs_serial_read(&h->port, h->pend, sizeof h->pend, 20, &got);
            if (r != FGS_OK && r != FGS_ERR_TIMEOUT) {
                return false;
            }
            h->npend = r == FGS_OK ? got : 0;
        }
        while (off < h->npend) {
            fgs_lms_event ev;
            size_t used;
            fgs_lms_parser_feed(&h->parser, h->pend + off, h->npend - off, &used, &ev);
            off += used;
            if (ev.kind == FGS_LMS_EV_ACK) {
                h->acks++;
            } else if (ev.kind == FGS_LMS_EV_TELEGRAM && ev.telegram.cmd == want) {
                memcpy(h->reply, ev.telegram.data, ev.telegram.data_len);
                h->reply_len = ev.telegram.data_len;
                h->reply_count_word = ev.telegram.data_len >= 2 ? (uint16_t)(h->reply[0] | h->reply[1] << 8) : 0;
                memmove(h->pend, h->pend + off, h->npend - off);
                h->npend -= off;
                return true;
            } else if (ev.kind == FGS_LMS_EV_NONE) {
                break;
            }
        }
        h->npend = 0;
    }
}

/* One request, one reply; the reply's data in h->reply. */
static bool lms_xact(lms_host *h, uint8_t cmd, const uint8_t *data, size_t n, double timeout_s)
{
    unsigned acks = h->acks;
    lms_send(h, cmd, data, n);
    return lms_wait(h, (uint8_t)(cmd | FGS_LMS_REPLY_BIT), timeout_s) && h->acks > acks;
}

static bool lms_mode(lms_host *h, uint8_t mode)
{
    return lms_xact(h, FGS_LMS_CMD_MODE, &mode, 1, 3.0) && h->reply_len == 1 && h->reply[0] == FGS_LMS_MODE_OK;
}

/* sicktoolbox's _setSessionBaud: the mode telegram, its reply, the host's
 * terminal to the new rate, 250 ms. */
static bool lms_session_baud(lms_host *h, uint32_t baud)
{
    uint8_t mode;
    struct timespec ts = {0, 250000000};
    assert_int_equal(fgs_lms_baud_mode(baud, &mode), FGS_OK);
    if (!lms_mode(h, mode)) {
        return false;
    }
    fgs_serial_set_baud(&h->port, baud);
    nanosleep(&ts, NULL);
    fgs_serial_flush_input(&h->port);
    fgs_lms_parser_reset(&h->parser);
    h->npend = 0;
    return true;
}

/* sicktoolbox reads _getSickStatus's fields at payload index i (the command byte is index 0). */
static uint8_t status_at(const lms_host *h, unsigned i) { return h->reply[i - 1]; }

static void lms_host_open(lms_host *h, const proc *sim)
{
    memset(h, 0, sizeof *h);
    sim_port(sim, "lms", &h->port);
    fgs_lms_parser_init(&h->parser, FGS_LMS_FROM_DEVICE);
}

/* Initialize(38400) on a device at its power-on 9600: session baud, request
 * mode, type, status, configuration. */
static void sicktoolbox_initialize(lms_host *h)
{
    assert_true(lms_session_baud(h, 38400));
    assert_true(lms_mode(h, FGS_LMS_MODE_REQUEST));
    /* _getSickType: 0x3A -> 0xBA "LMS200;30106" */
    assert_true(lms_xact(h, FGS_LMS_CMD_TYPE, NULL, 0, 1.0));
    assert_true(h->reply_len >= 12);
    assert_memory_equal(h->reply, "LMS200;30106", 12);
    /* _getSickStatus: 0x31 -> 0xB1 */
    assert_true(lms_xact(h, FGS_LMS_CMD_STATUS, NULL, 0, 1.0));
    assert_int_equal(h->reply_len, FGS_LMS_STATUS_BYTES);
    assert_int_equal(status_at(h, 8), FGS_LMS_MODE_REQUEST); /* operating mode */
    assert_int_equal(status_at(h, 9), 0);                    /* device status OK */
    assert_int_equal(status_at(h, 102), FGS_LMS_MEAS_8M_FA_FB_DAZZLE);
    assert_int_equal(status_at(h, 107) | status_at(h, 108) << 8, 180); /* scan angle */
    assert_int_equal(status_at(h, 109) | status_at(h, 110) << 8, 50);  /* resolution, 0.01 deg */
    assert_int_equal(status_at(h, 122), FGS_LMS_UNITS_CM);
    /* _getSickConfig: 0x74 -> 0xF4, 34 bytes */
    assert_true(lms_xact(h, FGS_LMS_CMD_READ_CONFIG, NULL, 0, 1.0));
    assert_int_equal(h->reply_len, FGS_LMS_CONFIG_BYTES);
    assert_int_equal(h->reply[FGS_LMS_CFG_UNITS], FGS_LMS_UNITS_CM);
}

static void test_sicktoolbox_initialize_and_scans_at_38400(void **state)
{
    proc sim = {0, ""};
    lms_host h;
    uint8_t cfg[FGS_LMS_CONFIG_BYTES], variant[4] = {0xB4, 0x00, 0x64, 0x00}; /* 180 deg, 1 deg */
    uint8_t install[1 + FGS_LMS_PASSWORD_BYTES];
    static const char *const args[] = {"--lms-config-delay", "0.5", NULL};
    double t0;
    int k;
    (void)state;
    start_sim(&sim, args);
    lms_host_open(&h, &sim);
    sicktoolbox_initialize(&h);
    memcpy(cfg, h.reply, sizeof cfg);

    /* SetSickVariant(180, 1): 0x3B -> 0xBB accepted */
    assert_true(lms_xact(&h, FGS_LMS_CMD_VARIANT, variant, sizeof variant, 1.0));
    assert_int_equal(h.reply_len, 5);
    assert_int_equal(h.reply[0], 1);
    /* SetSickMeasuringUnits(mm): installation mode, 0x77 (15 s allowed), request mode, status */
    install[0] = FGS_LMS_MODE_INSTALL;
    memcpy(install + 1, FGS_LMS_PASSWORD, FGS_LMS_PASSWORD_BYTES);
    assert_true(lms_xact(&h, FGS_LMS_CMD_MODE, install, sizeof install, 3.0));
    assert_int_equal(h.reply[0], FGS_LMS_MODE_OK);
    cfg[FGS_LMS_CFG_UNITS] = FGS_LMS_UNITS_MM;
    t0 = fgs_clock_mono_s();
    assert_true(lms_xact(&h, FGS_LMS_CMD_CONFIGURE, cfg, sizeof cfg, 15.0));
    assert_true(fgs_clock_mono_s() - t0 >= 0.4); /* the EEPROM write takes its time */
    assert_int_equal(h.reply_len, 1 + FGS_LMS_CONFIG_BYTES);
    assert_int_equal(h.reply[0], 0x01);
    assert_int_equal(h.reply[1 + FGS_LMS_CFG_UNITS], FGS_LMS_UNITS_MM);
    assert_true(lms_mode(&h, FGS_LMS_MODE_REQUEST));
    assert_true(lms_xact(&h, FGS_LMS_CMD_STATUS, NULL, 0, 1.0));
    assert_int_equal(status_at(&h, 122), FGS_LMS_UNITS_MM);
    assert_int_equal(status_at(&h, 109) | status_at(&h, 110) << 8, 100);

    /* GetSickScan: stream, then each call waits up to 1 s for a 0xB0 */
    assert_true(lms_mode(&h, FGS_LMS_MODE_STREAM));
    for (k = 0; k < 20; k++) {
        assert_true(lms_wait(&h, FGS_LMS_REPLY_VALUES, 1.0));
        assert_int_equal(h.reply_count_word & 0x3FF, 181);
        assert_int_equal(h.reply_count_word >> 14, 1); /* mm */
    }
    /* Uninitialize: request mode, back to 9600; the device answers there */
    assert_true(lms_mode(&h, FGS_LMS_MODE_REQUEST));
    assert_true(lms_session_baud(&h, 9600));
    assert_true(lms_xact(&h, FGS_LMS_CMD_ERRORS, NULL, 0, 1.0));
    fgs_serial_close(&h.port);
    assert_int_equal(stop(&sim), 0);
    assert_true(file_has(&sim, "fgslam-sim.err", " 0 telegrams during configuration writes"));
}

/* Initialize's baud detection: the session baud times out (the host is at
 * the wrong rate), then _testSickBaud probes with 0x32 at each rate. */
static void test_sicktoolbox_baud_detection(void **state)
{
    proc sim = {0, ""};
    lms_host h;
    uint8_t mode = FGS_LMS_MODE_BAUD_38400;
    (void)state;
    start_sim(&sim, NULL);
    lms_host_open(&h, &sim);
    /* the device is at 9600, the host at 19200: no reply */
    fgs_serial_set_baud(&h.port, 19200);
    lms_send(&h, FGS_LMS_CMD_MODE, &mode, 1);
    assert_false(lms_wait(&h, FGS_LMS_REPLY_MODE, 1.0));
    assert_false(lms_xact(&h, FGS_LMS_CMD_ERRORS, NULL, 0, 1.0));
    /* at 9600: 0xB2 with no (type, number) pairs */
    fgs_serial_set_baud(&h.port, 9600);
    fgs_serial_flush_input(&h.port);
    fgs_lms_parser_reset(&h.parser);
    h.npend = 0;
    assert_true(lms_xact(&h, FGS_LMS_CMD_ERRORS, NULL, 0, 1.0));
    assert_int_equal(h.reply_len % 2, 0);
    sicktoolbox_initialize(&h);
    fgs_serial_close(&h.port);
    assert_int_equal(stop(&sim), 0);
}

/* A real LMS streams back to back: at 38400 a 361-value telegram takes
 * 0.19 s, so 2 s carry at least 8, whether or not the log plays. */
static void test_lms_streams_continuously(void **state)
{
    proc sim = {0, ""};
    lms_host h;
    double t0;
    int n = 0;
    (void)state;
    start_sim(&sim, NULL);
    lms_host_open(&h, &sim);
    assert_true(lms_session_baud(&h, 38400));
    assert_true(lms_mode(&h, FGS_LMS_MODE_STREAM));
    t0 = fgs_clock_mono_s();
    while (fgs_clock_mono_s() - t0 < 2.0 && lms_wait(&h, FGS_LMS_REPLY_VALUES, 1.0)) {
        n++;
    }
    assert_true(n >= 8);
    fgs_serial_close(&h.port);
    assert_int_equal(stop(&sim), 0);
}

/* ---- Pioneer host side, as ARIA ---------------------------------------------------------------- */
typedef struct pio_host {
    fgs_serial port;
    fgs_p2os_parser parser;
    uint8_t pkt[FGS_P2OS_MAX_PAYLOAD];
    uint8_t len;
    fgs_p2os_sip sip;
    unsigned sips;
} pio_host;

static void pio_send(pio_host *h, uint8_t cmd, bool has_arg, int32_t arg)
{
    uint8_t tx[16];
    size_t n, sent;
    if (has_arg) {
        assert_int_equal(fgs_p2os_build_int(cmd, arg, tx, sizeof tx, &n), FGS_OK);
    } else {
        assert_int_equal(fgs_p2os_build(cmd, tx, sizeof tx, &n), FGS_OK);
    }
    assert_int_equal(fgs_serial_write(&h->port, tx, n, 500, &sent), FGS_OK);
}

/* Waits for a packet whose first byte is `type` (SIPs are decoded and counted on the way). */
static bool pio_wait(pio_host *h, int type, double timeout_s)
{
    double end = fgs_clock_mono_s() + timeout_s;
    while (fgs_clock_mono_s() < end) {
        uint8_t b;
        size_t got = 0, used;
        fgs_p2os_packet pk;
        if (fgs_serial_read(&h->port, &b, 1, 20, &got) != FGS_OK || got == 0) {
            continue;
        }
        fgs_p2os_parser_feed(&h->parser, &b, 1, &used, &pk);
        if (pk.len == 0) {
            continue;
        }
        if (fgs_p2os_decode_sip(&pk, &h->sip) == FGS_OK) {
            h->sips++;
        }
        if (pk.payload[0] == type) {
            memcpy(h->pkt, pk.payload, pk.len);
            h->len = pk.len;
            return true;
        }
    }
    return false;
}

static size_t skip_str(const uint8_t *p, size_t n, size_t at)
{
    while (at < n && p[at] != 0) {
        at++;
    }
    return at + 1;
}

static void test_aria_blocking_connect_drive_disconnect(void **state)
{
    proc sim = {0, ""};
    pio_host h;
    fgs_p2os_robot_id id;
    fgs_p2os_packet pk;
    size_t at;
    int16_t first_lvel;
    int k, rising = 0;
    (void)state;
    start_sim(&sim, NULL);
    memset(&h, 0, sizeof h);
    sim_port(&sim, "pioneer", &h.port);
    fgs_p2os_parser_init(&h.parser);
    /* SYNC0, SYNC1, SYNC2: echoes, the identity */
    pio_send(&h, FGS_P2OS_SYNC0, false, 0);
    assert_true(pio_wait(&h, FGS_P2OS_SYNC0, 1.0));
    pio_send(&h, FGS_P2OS_SYNC1, false, 0);
    assert_true(pio_wait(&h, FGS_P2OS_SYNC1, 1.0));
    pio_send(&h, FGS_P2OS_SYNC2, false, 0);
    assert_true(pio_wait(&h, FGS_P2OS_SYNC2, 1.0));
    pk.payload = h.pkt;
    pk.len = h.len;
    assert_int_equal(fgs_p2os_decode_sync2(&pk, &id), FGS_OK);
    assert_string_equal(id.klass, "Pioneer");
    assert_string_equal(id.subclass, "p3at-sh");
    /* OPEN 1, then CONFIG 1: the 0x20 packet within ARIA's 1 s */
    pio_send(&h, FGS_P2OS_OPEN, true, 1);
    pio_send(&h, FGS_P2OS_CONFIG, true, 1);
    assert_true(pio_wait(&h, FGS_P2OS_CONFIG_PACKET, 1.0));
    at = skip_str(h.pkt, h.len, 1);
    assert_string_equal((const char *)h.pkt + 1, "Pioneer");
    assert_string_equal((const char *)h.pkt + at, "p3at-sh");
    at = skip_str(h.pkt, h.len, at);          /* serial number */
    at = skip_str(h.pkt, h.len, at) + 1 + 10; /* four motors, the tops, PWM */
    at = skip_str(h.pkt, h.len, at);          /* name */
    assert_true(at + 14 < h.len);
    assert_int_equal(h.pkt[at], 100); /* SIP cycle, ms */
    /* watchdog, ms: after host and aux baud, gripper, front and rear sonar, low battery, revcount */
    assert_int_equal(h.pkt[at + 12] | h.pkt[at + 13] << 8, 2000);
    /* ARCOS-size SIPs: sonar count 0, the fields after it present */
    assert_true(pio_wait(&h, FGS_P2OS_SIP_STOPPED, 1.0));
    assert_int_equal(h.sip.sonar_count, 0);
    assert_true(h.sip.trailing >= 12);
    /* ARIA sets its limits from the config packet, enables, drives */
    pio_send(&h, FGS_P2OS_SETV, true, 500);
    pio_send(&h, FGS_P2OS_SETA, true, 300);
    pio_send(&h, FGS_P2OS_SETA, true, -300);
    pio_send(&h, FGS_P2OS_ENABLE, true, 1);
    pio_send(&h, FGS_P2OS_VEL, true, 400);
    pio_send(&h, FGS_P2OS_RVEL, true, 0);
    /* 300 mm/s^2: the first SIPs are slower than 400, the speed rises */
    assert_true(pio_wait(&h, FGS_P2OS_SIP_MOVING, 1.0));
    first_lvel = h.sip.lvel;
    assert_true(first_lvel > 0 && first_lvel < 200);
    for (k = 0; k < 15; k++) {
        int16_t before = h.sip.lvel;
        pio_send(&h, FGS_P2OS_PULSE, false, 0);
        assert_true(pio_wait(&h, FGS_P2OS_SIP_MOVING, 1.0));
        rising += h.sip.lvel > before;
    }
    assert_true(rising >= 8);
    assert_true(h.sip.lvel >= 390 && h.sip.lvel <= 410); /* reached, capped by the command */
    /* SETV below the speed: capped on the next VEL */
    pio_send(&h, FGS_P2OS_SETV, true, 200);
    pio_send(&h, FGS_P2OS_VEL, true, 400);
    for (k = 0; k < 12; k++) {
        pio_send(&h, FGS_P2OS_PULSE, false, 0);
        assert_true(pio_wait(&h, FGS_P2OS_SIP_MOVING, 1.0));
    }
    assert_true(h.sip.lvel >= 190 && h.sip.lvel <= 210);
    /* the watchdog: nothing sent for 2 s stops the robot */
    {
        double t0 = fgs_clock_mono_s();
        bool stopped = false;
        while (fgs_clock_mono_s() - t0 < 3.0 && !stopped) {
            (void)pio_wait(&h, -1, 0.1); /* SIPs decoded on the way */
            stopped = h.sip.type == FGS_P2OS_SIP_STOPPED && h.sip.lvel == 0 && h.sip.rvel == 0;
        }
        assert_true(stopped);
        assert_true(fgs_clock_mono_s() - t0 >= 1.9);
    }
    /* disconnect: ENABLE 0, CLOSE 1; the SIPs stop */
    pio_send(&h, FGS_P2OS_ENABLE, true, 0);
    pio_send(&h, FGS_P2OS_CLOSE, true, 1);
    pio_wait(&h, -1, 0.3);
    k = (int)h.sips;
    pio_wait(&h, -1, 0.5);
    assert_int_equal((int)h.sips, k);
    fgs_serial_close(&h.port);
    assert_int_equal(stop(&sim), 0);
}

/* ---- fgslam-robot against an AMRISim-like Pioneer ------------------------------------------------ */
typedef struct fake_pioneer {
    int master;
    char slave[128];
    fgs_p2os_parser parser;
    int sync;           /* 0, 1, 2 echoed, 3 connected, -1 session over */
    bool open;
    double open_at, first_at;
    int first_cmd;      /* the first packet's command, -1 none */
    uint8_t log[64];    /* commands after connection, in order */
    int32_t logv[64];
    unsigned nlog;
    unsigned sips;
} fake_pioneer;

static void fake_send(fake_pioneer *f, const uint8_t *pl, size_t n)
{
    uint8_t out[FGS_P2OS_MAX_PACKET];
    size_t len;
    if (fgs_p2os_frame(pl, n, out, sizeof out, &len) == FGS_OK) {
        assert_true(write(f->master, out, len) == (ssize_t)len);
    }
}

/* AMRISim's session: SYNC0 and SYNC1 echoed in order, SYNC2 (or anything
 * with command 2, CLOSE included) answered with the identity in any state
 * before the connection; connected: 0 is PULSE, OPEN starts SIPs, CLOSE
 * ends the session for good. */
static void fake_packet(fake_pioneer *f, const fgs_p2os_packet *pk, double now)
{
    fgs_p2os_command c;
    if (f->sync < 0 || fgs_p2os_decode_command(pk, &c) != FGS_OK) {
        return;
    }
    if (f->first_cmd < 0) {
        f->first_cmd = c.cmd;
        f->first_at = now;
    }
    if (f->sync < 3) {
        if (c.cmd == FGS_P2OS_SYNC0) {
            fake_send(f, pk->payload, 1);
            f->sync = 1;
        } else if (c.cmd == FGS_P2OS_SYNC1 && f->sync == 1) {
            fake_send(f, pk->payload, 1);
            f->sync = 2;
        } else if (c.cmd == FGS_P2OS_SYNC2) {
            fgs_p2os_robot_id id;
            uint8_t out[FGS_P2OS_MAX_PACKET];
            size_t len;
            snprintf(id.name, sizeof id.name, "amrisim-like");
            snprintf(id.klass, sizeof id.klass, "Pioneer");
            snprintf(id.subclass, sizeof id.subclass, "p3at-sh");
            assert_int_equal(fgs_p2os_build_sync2_reply(&id, out, sizeof out, &len), FGS_OK);
            assert_true(write(f->master, out, len) == (ssize_t)len);
            f->sync = 3;
        } else {
            f->sync = 0;
        }
        return;
    }
    if (f->nlog < 64) {
        f->log[f->nlog] = c.cmd;
        f->logv[f->nlog++] = c.value;
    }
    if (c.cmd == FGS_P2OS_OPEN && !f->open) {
        f->open = true;
        f->open_at = now;
    } else if (c.cmd == FGS_P2OS_CLOSE) {
        f->sync = -1; /* the session is over */
        f->open = false;
    }
}

static void fake_sip(fake_pioneer *f)
{
    fgs_p2os_sip s;
    uint8_t out[FGS_P2OS_MAX_PACKET];
    size_t len;
    memset(&s, 0, sizeof s);
    s.type = FGS_P2OS_SIP_STOPPED;
    s.battery_dv = 128;
    s.trailing = 12;
    assert_int_equal(fgs_p2os_build_sip(&s, out, sizeof out, &len), FGS_OK);
    assert_true(write(f->master, out, len) == (ssize_t)len);
    f->sips++;
}

/* Serves the fake for `seconds`, SIPs every 100 ms while open. */
static void fake_serve(fake_pioneer *f, double seconds)
{
    double end = fgs_clock_mono_s() + seconds, next_sip = 0;
    while (fgs_clock_mono_s() < end) {
        struct pollfd pfd;
        uint8_t buf[256];
        double now;
        pfd.fd = f->master;
        pfd.events = POLLIN;
        pfd.revents = 0;
        if (poll(&pfd, 1, 10) > 0 && (pfd.revents & POLLIN) != 0) {
            ssize_t n = read(f->master, buf, sizeof buf);
            size_t off = 0;
            now = fgs_clock_mono_s();
            while (n > 0 && off < (size_t)n) {
                fgs_p2os_packet pk;
                size_t used;
                fgs_p2os_parser_feed(&f->parser, buf + off, (size_t)n - off, &used, &pk);
                off += used;
                if (pk.len == 0) {
                    break;
                }
                fake_packet(f, &pk, now);
            }
        }
        now = fgs_clock_mono_s();
        if (f->open && now >= next_sip) {
            fake_sip(f);
            next_sip = now + 0.1;
        }
    }
}

static void test_robot_connects_to_an_amrisim_like_pioneer(void **state)
{
    proc robot = {0, ""};
    fake_pioneer f;
    char out_dir[300];
    const char *name;
    unsigned i, at_signal;
    int vel = -1, rvel = -1, disable = -1, close_i = -1;
    const char *args[20];
    (void)state;
    memset(&f, 0, sizeof f);
    f.first_cmd = -1;
    f.master = posix_openpt(O_RDWR | O_NOCTTY);
    assert_true(f.master >= 0);
    assert_int_equal(grantpt(f.master), 0);
    assert_int_equal(unlockpt(f.master), 0);
    name = ptsname(f.master);
    assert_non_null(name);
    snprintf(f.slave, sizeof f.slave, "%s", name);
    fgs_p2os_parser_init(&f.parser);
    make_dir(&robot);
    snprintf(out_dir, sizeof out_dir, "%s/out", robot.dir);
    args[0] = "--pioneer-port";
    args[1] = f.slave;
    args[2] = "--lms-port";
    args[3] = "/nonexistent/lms";
    args[4] = "--out";
    args[5] = out_dir;
    args[6] = "--map-cells";
    args[7] = "64";
    args[8] = NULL;
    spawn(&robot, "fgslam-robot", args);
    fake_serve(&f, 3.0);
    /* SYNC0 first, connected (OPEN) within 1 s of it, SIPs taken */
    assert_int_equal(f.first_cmd, FGS_P2OS_SYNC0);
    assert_true(f.open);
    assert_true(f.open_at - f.first_at < 1.0);
    assert_true(f.sips >= 15);
    at_signal = f.nlog;
    kill(robot.pid, SIGTERM);
    fake_serve(&f, 0.5);
    assert_int_equal(stop(&robot), 0);
    for (i = at_signal; i < f.nlog; i++) {
        if (f.log[i] == FGS_P2OS_VEL && f.logv[i] == 0 && vel < 0) {
            vel = (int)i;
        } else if (f.log[i] == FGS_P2OS_RVEL && f.logv[i] == 0 && rvel < 0) {
            rvel = (int)i;
        } else if (f.log[i] == FGS_P2OS_ENABLE && f.logv[i] == 0 && disable < 0) {
            disable = (int)i;
        } else if (f.log[i] == FGS_P2OS_CLOSE && close_i < 0) {
            close_i = (int)i;
        }
    }
    /* the clean shutdown, in order */
    assert_true(vel >= 0 && rvel > vel && disable > rvel && close_i > disable);
    close(f.master);
}

/* fgslam-robot setting mm on an LMS whose EEPROM write takes 4 s (more than
 * the 3 s it used to wait): the write is sent once, the device is never
 * talked to while it writes, the stream comes in mm. */
static void test_robot_waits_for_a_slow_configuration_write(void **state)
{
    proc sim = {0, ""};
    proc robot = {0, ""};
    char lms[300], pioneer[300], out[300];
    static const char *const sim_args[] = {"--lms-config-delay", "4", NULL};
    const char *args[20];
    (void)state;
    start_sim(&sim, sim_args);
    snprintf(lms, sizeof lms, "%s/lms", sim.dir);
    snprintf(pioneer, sizeof pioneer, "%s/pioneer", sim.dir);
    make_dir(&robot);
    snprintf(out, sizeof out, "%s/out", robot.dir);
    args[0] = "--lms-port";
    args[1] = lms;
    args[2] = "--pioneer-port";
    args[3] = pioneer;
    args[4] = "--out";
    args[5] = out;
    args[6] = "--map-cells";
    args[7] = "64";
    args[8] = "--lms-units";
    args[9] = "mm";
    args[10] = "--max-run";
    args[11] = "12";
    args[12] = NULL;
    spawn(&robot, "fgslam-robot", args);
    {
        int status = 0;
        waitpid(robot.pid, &status, 0);
        child_done(robot.pid);
        robot.pid = 0;
        assert_true(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    }
    assert_int_equal(stop(&sim), 0);
    assert_true(file_has(&sim, "fgslam-sim.err", " 0 telegrams during configuration writes"));
    assert_true(file_has(&robot, "fgslam-robot.err", "laser streaming at 38400 baud, 180 deg / 0.50 deg, mm"));
    assert_true(file_has(&robot, "fgslam-robot.err", " 1 configuration writes"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_sicktoolbox_initialize_and_scans_at_38400, end_children),
        cmocka_unit_test_teardown(test_sicktoolbox_baud_detection, end_children),
        cmocka_unit_test_teardown(test_lms_streams_continuously, end_children),
        cmocka_unit_test_teardown(test_aria_blocking_connect_drive_disconnect, end_children),
        cmocka_unit_test_teardown(test_robot_connects_to_an_amrisim_like_pioneer, end_children),
        cmocka_unit_test_teardown(test_robot_waits_for_a_slow_configuration_write, end_children),
    };
    signal(SIGPIPE, SIG_IGN);
    return cmocka_run_group_tests(tests, NULL, NULL);
}

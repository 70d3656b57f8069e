/* fgslam-robot's Pioneer client: see robot_p2os.h. */
#include "robot_p2os.h"

#include <string.h>

#include "clock.h"

#define STEP_TIMEOUT_S 0.5 /* per handshake step (ARIA waits about as long) */
#define STEP_TRIES 4
#define CLOSE_DRAIN_S 0.5  /* after a CLOSE: let the robot stop its SIPs */

static void stats_fold(fgs_rpio *c)
{
    const fgs_p2os_parser_stats *s = &c->parser.stats;
    c->total.bytes += s->bytes;
    c->total.dropped += s->dropped;
    c->total.packets += s->packets;
    c->total.bad_checksum += s->bad_checksum;
    c->total.bad_count += s->bad_count;
    memset(&c->parser.stats, 0, sizeof c->parser.stats);
}

void fgs_rpio_init(fgs_rpio *c, const fgs_rcfg *cfg, fgs_rpio_sip_fn on_sip, void *ctx)
{
    memset(c, 0, sizeof *c);
    c->cfg = cfg;
    c->on_sip = on_sip;
    c->ctx = ctx;
    fgs_rport_init(&c->link, "pioneer", cfg->backoff_min);
    fgs_p2os_parser_init(&c->parser);
    c->st = FGS_RPIO_CLOSED;
    fgs_p2os_params_p3at(&c->params);
    fgs_p2os_odometry_init(&c->odo, &c->params);
}

int fgs_rpio_fd(const fgs_rpio *c) { return fgs_serial_fd(&c->link.port); }

static void reopen_later(fgs_rpio *c, double now)
{
    fgs_rport_fail(&c->link, now, c->cfg->backoff_max);
    c->st = FGS_RPIO_CLOSED;
}

static bool send_buf(fgs_rpio *c, const uint8_t *tx, size_t n, double now)
{
    size_t sent;
    fgs_result r = fgs_serial_write(&c->link.port, tx, n, 50, &sent);
    if (r == FGS_ERR_IO) {
        fgs_clock_log("pioneer: %s", fgs_serial_error(&c->link.port));
        reopen_later(c, now);
        return false;
    }
    if (c->st == FGS_RPIO_CONNECTED && c->last_tx > 0 && now - c->last_tx > c->worst_tx_gap) {
        c->worst_tx_gap = now - c->last_tx;
    }
    c->last_tx = now;
    return r == FGS_OK;
}

static bool cmd(fgs_rpio *c, uint8_t command, bool has_arg, int32_t arg, double now)
{
    uint8_t tx[16];
    size_t n;
    fgs_result r = has_arg ? fgs_p2os_build_int(command, arg, tx, sizeof tx, &n)
                           : fgs_p2os_build(command, tx, sizeof tx, &n);
    return r == FGS_OK && send_buf(c, tx, n, now);
}

/* Sends the current handshake step (again) and arms its deadline. */
static void step(fgs_rpio *c, double now)
{
    c->deadline = now + STEP_TIMEOUT_S;
    switch (c->st) {
    case FGS_RPIO_SYNC0: cmd(c, FGS_P2OS_SYNC0, false, 0, now); break;
    case FGS_RPIO_SYNC1: cmd(c, FGS_P2OS_SYNC1, false, 0, now); break;
    case FGS_RPIO_SYNC2: cmd(c, FGS_P2OS_SYNC2, false, 0, now); break;
    default: break;
    }
}

static void enter(fgs_rpio *c, fgs_rpio_state st, double now)
{
    c->st = st;
    c->tries = 0;
    step(c, now);
}

/* A new handshake, from SYNC0; the fourth in a row without an answer reopens the port instead. */
static void start_handshake(fgs_rpio *c, double now)
{
    c->handshakes++;
    if (++c->failed_handshakes > 3) {
        fgs_clock_log("pioneer: no answer to the handshake, reopening %s in %.2f s", c->cfg->pioneer_port,
                      c->link.backoff);
        c->failed_handshakes = 0;
        reopen_later(c, now);
        return;
    }
    enter(c, FGS_RPIO_SYNC0, now);
}

/* The robot may hold an old session open: CLOSE it, let its SIPs stop, start again. */
static void close_stale(fgs_rpio *c, double now, const char *why)
{
    if (c->cfg->verbose) {
        fgs_clock_log("pioneer: %s: CLOSE, then SYNC0 again", why);
    }
    c->closes++;
    cmd(c, FGS_P2OS_CLOSE, false, 0, now);
    if (c->st != FGS_RPIO_CLOSED) {
        c->st = FGS_RPIO_CLOSING;
        c->deadline = now + CLOSE_DRAIN_S;
    }
}

static void connected(fgs_rpio *c, double now)
{
    fgs_clock_log("pioneer connected: %s, %s, %s", c->id.name, c->id.klass, c->id.subclass);
    c->st = FGS_RPIO_CONNECTED;
    c->failed_handshakes = 0;
    c->last_sip = now;
    c->connected_at = now;
    fgs_rport_connected(&c->link, c->cfg->backoff_min);
    cmd(c, FGS_P2OS_OPEN, false, 0, now);
    if (c->st == FGS_RPIO_CONNECTED && c->cfg->enable_motors) {
        cmd(c, FGS_P2OS_ENABLE, true, 1, now);
    }
}

static void packet(fgs_rpio *c, const fgs_p2os_packet *pk, double now)
{
    fgs_p2os_sip sip;
    fgs_p2os_odom o;
    bool is_sip = pk->len > 0 && (pk->payload[0] & 0xF0u) == 0x30u;
    if (c->st != FGS_RPIO_CONNECTED) {
        if (c->st != FGS_RPIO_CLOSING && fgs_p2os_decode_sync2(pk, &c->id) == FGS_OK) {
            connected(c, now); /* the identity, whatever step we were at */
            return;
        }
        if (is_sip) {
            /* an old session is open; while CLOSING they may still come
             * (and if the CLOSE was lost, the next handshake closes again) */
            if (c->st != FGS_RPIO_CLOSING) {
                close_stale(c, now, "SIPs during the handshake");
            }
            return;
        }
        if (c->st == FGS_RPIO_SYNC0 && pk->len == 1 && pk->payload[0] == FGS_P2OS_SYNC0) {
            enter(c, FGS_RPIO_SYNC1, now);
        } else if (c->st == FGS_RPIO_SYNC1 && pk->len == 1 && pk->payload[0] == FGS_P2OS_SYNC1) {
            enter(c, FGS_RPIO_SYNC2, now);
        }
        return;
    }
    if (fgs_p2os_decode_sip(pk, &sip) != FGS_OK || fgs_p2os_odometry_update(&c->odo, &sip, &o) != FGS_OK) {
        return;
    }
    c->sips++;
    c->last_sip = now;
    c->on_sip(c->ctx, &o, now - (double)(pk->len + 5) * 10.0 / (double)c->link.port.baud);
}

void fgs_rpio_poll(fgs_rpio *c, double now, bool readable)
{
    uint8_t buf[2048];
    size_t got;
    fgs_result r;
    const fgs_rcfg *cfg = c->cfg;
    if (c->st == FGS_RPIO_CLOSED) {
        if (fgs_rport_open_due(&c->link, cfg->pioneer_port, cfg->pioneer_baud, now, cfg)) {
            stats_fold(c);
            fgs_p2os_parser_init(&c->parser);
            c->st = FGS_RPIO_SYNC0;
            start_handshake(c, now);
        }
        return;
    }
    while (readable) {
        size_t off = 0;
        r = fgs_serial_read(&c->link.port, buf, sizeof buf, 0, &got);
        if (r == FGS_ERR_IO) {
            fgs_clock_log("pioneer: %s", fgs_serial_error(&c->link.port));
            reopen_later(c, now);
            return;
        }
        if (r != FGS_OK) {
            break;
        }
        while (off < got) {
            fgs_p2os_packet pk;
            size_t used;
            fgs_p2os_parser_feed(&c->parser, buf + off, got - off, &used, &pk);
            off += used;
            if (pk.len == 0) {
                break;
            }
            packet(c, &pk, now);
            if (c->st == FGS_RPIO_CLOSED) {
                return;
            }
        }
        if (got < sizeof buf) {
            break;
        }
    }
    if (c->st == FGS_RPIO_CONNECTED) {
        if (now - c->last_tx >= cfg->pulse) {
            cmd(c, FGS_P2OS_PULSE, false, 0, now);
        }
        if (c->st == FGS_RPIO_CONNECTED && now - c->last_sip > cfg->pioneer_silence) {
            fgs_clock_log("pioneer silent for %.1f s, handshaking again", now - c->last_sip);
            c->silences++;
            start_handshake(c, now);
        }
    } else if (c->st == FGS_RPIO_CLOSING) {
        if (now >= c->deadline) {
            start_handshake(c, now);
        }
    } else if (now >= c->deadline) {
        if (++c->tries >= STEP_TRIES) {
            close_stale(c, now, "no answer"); /* then SYNC0 again */
        } else {
            step(c, now); /* resend this step */
        }
    }
}

void fgs_rpio_shutdown(fgs_rpio *c, double now)
{
    if (c->st == FGS_RPIO_CONNECTED) {
        cmd(c, FGS_P2OS_VEL, true, 0, now);
        cmd(c, FGS_P2OS_RVEL, true, 0, now);
        cmd(c, FGS_P2OS_ENABLE, true, 0, now);
        cmd(c, FGS_P2OS_CLOSE, false, 0, now);
    }
}

void fgs_rpio_close(fgs_rpio *c)
{
    fgs_serial_close(&c->link.port);
    c->st = FGS_RPIO_CLOSED;
    stats_fold(c);
}

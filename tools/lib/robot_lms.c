/* fgslam-robot's LMS200 client: see robot_lms.h. */
#include "robot_lms.h"

#include <string.h>

#include "clock.h"

static const char *const state_names[] = {"closed",      "probe",       "set baud",          "baud switch",
                                          "variant",     "read config", "installation mode", "write config",
                                          "start stream", "streaming"};

const char *fgs_rlms_state_name(fgs_rlms_state st)
{
    return (unsigned)st < sizeof state_names / sizeof state_names[0] ? state_names[st] : "?";
}

static void stats_fold(fgs_rlms *c)
{
    const fgs_lms_parser_stats *s = &c->parser.stats;
    c->total.bytes += s->bytes;
    c->total.dropped += s->dropped;
    c->total.telegrams += s->telegrams;
    c->total.bad_crc += s->bad_crc;
    c->total.bad_length += s->bad_length;
    c->total.bad_header += s->bad_header;
    c->total.acks += s->acks;
    c->total.naks += s->naks;
    memset(&c->parser.stats, 0, sizeof c->parser.stats);
}

void fgs_rlms_init(fgs_rlms *c, const fgs_rcfg *cfg, fgs_rlms_scan_fn on_scan, void *ctx)
{
    memset(c, 0, sizeof *c);
    c->cfg = cfg;
    c->on_scan = on_scan;
    c->ctx = ctx;
    fgs_rport_init(&c->link, "laser", cfg->backoff_min);
    fgs_lms_parser_init(&c->parser, FGS_LMS_FROM_DEVICE);
    fgs_lms_setup_default(&c->setup);
    c->st = FGS_RLMS_CLOSED;
}

int fgs_rlms_fd(const fgs_rlms *c) { return fgs_serial_fd(&c->link.port); }

/* Closes the port; the next open is due after the backoff, which doubles. */
static void reopen_later(fgs_rlms *c, double now)
{
    fgs_rport_fail(&c->link, now, c->cfg->backoff_max);
    c->st = FGS_RLMS_CLOSED;
}

static bool send_tx(fgs_rlms *c, const uint8_t *tx, size_t n)
{
    size_t sent;
    fgs_result r = fgs_serial_write(&c->link.port, tx, n, 50, &sent);
    if (r == FGS_ERR_IO) {
        fgs_clock_log("laser: %s", fgs_serial_error(&c->link.port));
        reopen_later(c, fgs_clock_mono_s());
        return false;
    }
    return r == FGS_OK;
}

/* Sends the request of the current state and arms its deadline. */
static void request(fgs_rlms *c, double now)
{
    uint8_t tx[FGS_LMS_MAX_TELEGRAM];
    size_t n = 0;
    fgs_result r = FGS_OK;
    const fgs_rcfg *cfg = c->cfg;
    double timeout = cfg->lms_mode_timeout;
    uint8_t mode;
    switch (c->st) {
    case FGS_RLMS_PROBE:
        fgs_serial_set_baud(&c->link.port, c->probe_bauds[c->probe_idx]);
        fgs_serial_flush_input(&c->link.port);
        fgs_lms_parser_reset(&c->parser);
        r = fgs_lms_req_mode(FGS_LMS_ADDR, FGS_LMS_MODE_REQUEST, tx, sizeof tx, &n);
        /* at the wrong rate nothing comes; at 9600 a scan (0.76 s) may be on the line first */
        timeout = cfg->lms_timeout + (c->probe_bauds[c->probe_idx] <= 9600 ? 0.8 : 0.0);
        break;
    case FGS_RLMS_SET_BAUD:
        fgs_lms_baud_mode(cfg->lms_baud, &mode);
        r = fgs_lms_req_mode(FGS_LMS_ADDR, mode, tx, sizeof tx, &n);
        break;
    case FGS_RLMS_VARIANT:
        r = fgs_lms_req_variant(FGS_LMS_ADDR, cfg->lms_angle, cfg->lms_res_cdeg, tx, sizeof tx, &n);
        timeout = cfg->lms_timeout;
        break;
    case FGS_RLMS_READ_CFG:
        r = fgs_lms_req_read_config(FGS_LMS_ADDR, tx, sizeof tx, &n);
        timeout = cfg->lms_timeout;
        break;
    case FGS_RLMS_INSTALL: r = fgs_lms_req_mode(FGS_LMS_ADDR, FGS_LMS_MODE_INSTALL, tx, sizeof tx, &n); break;
    case FGS_RLMS_WRITE_CFG:
        r = fgs_lms_req_configure(FGS_LMS_ADDR, c->dev_cfg, tx, sizeof tx, &n);
        timeout = cfg->lms_config_timeout; /* EEPROM write */
        c->config_writes++;
        break;
    case FGS_RLMS_START: r = fgs_lms_req_mode(FGS_LMS_ADDR, FGS_LMS_MODE_STREAM, tx, sizeof tx, &n); break;
    default: return;
    }
    if (r != FGS_OK) {
        return;
    }
    c->deadline = now + timeout;
    if (cfg->verbose) {
        fgs_clock_log("laser: %s (try %d)", fgs_rlms_state_name(c->st), c->tries + 1);
    }
    send_tx(c, tx, n);
}

static void enter(fgs_rlms *c, fgs_rlms_state st, double now)
{
    c->st = st;
    c->tries = 0;
    if (st == FGS_RLMS_STREAMING) {
        c->last_scan = now;
        fgs_rport_connected(&c->link, c->cfg->backoff_min);
        fgs_clock_log("laser streaming at %u baud, %u deg / %.2f deg, %s", (unsigned)c->link.port.baud, c->setup.angle_deg,
                      c->setup.res_cdeg / 100.0, c->dev_cfg[FGS_LMS_CFG_UNITS] == FGS_LMS_UNITS_MM ? "mm" : "cm");
        return;
    }
    request(c, now);
}

static void start_handshake(fgs_rlms *c, double now)
{
    unsigned i, k;
    static const uint32_t others[] = {9600, 38400, 19200, 500000};
    c->nprobe = 0;
    c->probe_bauds[c->nprobe++] = c->cfg->lms_baud;
    for (i = 0; i < 4; i++) {
        bool dup = false;
        for (k = 0; k < c->nprobe; k++) {
            dup = dup || c->probe_bauds[k] == others[i];
        }
        if (!dup) {
            c->probe_bauds[c->nprobe++] = others[i];
        }
    }
    c->probe_idx = 0;
    c->handshakes++;
    enter(c, FGS_RLMS_PROBE, now);
}

/* A step's deadline passed (or the device refused a telegram: nak). */
static void step_failed(fgs_rlms *c, double now, bool nak)
{
    if (c->st == FGS_RLMS_PROBE) {
        if (++c->tries >= 2) {
            c->tries = 0;
            c->probe_idx = (c->probe_idx + 1) % c->nprobe;
            if (c->probe_idx == 0) {
                /* no answer at any rate: the adapter may be wedged, so the
                 * port is reopened, with backoff */
                fgs_clock_log("laser: no answer at any baud rate, reopening %s in %.2f s", c->cfg->lms_port,
                              c->link.backoff);
                reopen_later(c, now);
                return;
            }
        }
        request(c, now);
        return;
    }
    if (c->st == FGS_RLMS_WRITE_CFG && !nak) {
        /* no reply in lms_config_timeout: never write again blindly (the
         * EEPROM may still be busy, its ACK may have been lost); read back
         * what it holds, and write only if the units still differ */
        fgs_clock_log("laser: no reply to the configuration write in %.1f s, reading it back",
                      c->cfg->lms_config_timeout);
        enter(c, FGS_RLMS_READ_CFG, now);
        return;
    }
    if (++c->tries >= 3) {
        fgs_clock_log("laser: no answer to %s, starting over", fgs_rlms_state_name(c->st));
        start_handshake(c, now);
        return;
    }
    request(c, now);
}

static void telegram(fgs_rlms *c, const fgs_lms_telegram *t, double now)
{
    const fgs_rcfg *cfg = c->cfg;
    uint8_t code;
    fgs_result r;
    switch (c->st) {
    case FGS_RLMS_PROBE:
        if (t->cmd == FGS_LMS_REPLY_MODE) {
            /* it answered at this rate: that is the device's current baud */
            enter(c, c->link.port.baud != cfg->lms_baud ? FGS_RLMS_SET_BAUD : FGS_RLMS_VARIANT, now);
        }
        return;
    case FGS_RLMS_SET_BAUD:
        if (t->cmd == FGS_LMS_REPLY_MODE && fgs_lms_check_mode_reply(t, &code) == FGS_OK) {
            /* the device switches after its reply: give it lms_baud_settle,
             * without blocking the loop (fgs_rlms_poll switches at the deadline) */
            c->st = FGS_RLMS_BAUD_SWITCH;
            c->deadline = now + cfg->lms_baud_settle;
        }
        return;
    case FGS_RLMS_VARIANT:
        if (t->cmd == FGS_LMS_REPLY_VARIANT) {
            r = fgs_lms_check_variant_reply(t, &c->setup.angle_deg, &c->setup.res_cdeg);
            if (r == FGS_OK) {
                enter(c, FGS_RLMS_READ_CFG, now);
            } else {
                fgs_clock_log("laser refused variant %u / %.2f", cfg->lms_angle, cfg->lms_res_cdeg / 100.0);
                step_failed(c, now, false);
            }
        }
        return;
    case FGS_RLMS_READ_CFG:
        if (t->cmd == FGS_LMS_REPLY_CONFIG && fgs_lms_decode_config(t, c->dev_cfg) == FGS_OK) {
            if (c->dev_cfg[FGS_LMS_CFG_UNITS] == cfg->lms_units &&
                fgs_lms_range_mask(c->dev_cfg[FGS_LMS_CFG_MEASURING_MODE])) {
                enter(c, FGS_RLMS_START, now);
            } else {
                c->dev_cfg[FGS_LMS_CFG_UNITS] = cfg->lms_units;
                if (fgs_lms_range_mask(c->dev_cfg[FGS_LMS_CFG_MEASURING_MODE]) == 0) {
                    c->dev_cfg[FGS_LMS_CFG_MEASURING_MODE] = FGS_LMS_MEAS_8M_FA_FB_DAZZLE;
                }
                enter(c, FGS_RLMS_INSTALL, now);
            }
        }
        return;
    case FGS_RLMS_INSTALL:
        if (t->cmd == FGS_LMS_REPLY_MODE) {
            if (fgs_lms_check_mode_reply(t, &code) == FGS_OK) {
                enter(c, FGS_RLMS_WRITE_CFG, now);
            } else {
                fgs_clock_log("laser refused installation mode (code %u)", code);
                step_failed(c, now, false);
            }
        }
        return;
    case FGS_RLMS_WRITE_CFG:
        if (t->cmd == FGS_LMS_REPLY_CONFIGURE) {
            if (fgs_lms_decode_config(t, c->dev_cfg) == FGS_OK) {
                enter(c, FGS_RLMS_START, now);
            } else {
                fgs_clock_log("laser refused the configuration");
                step_failed(c, now, true); /* refused, not written: writing again is safe */
            }
        }
        return;
    case FGS_RLMS_START:
        if (t->cmd == FGS_LMS_REPLY_MODE && fgs_lms_check_mode_reply(t, &code) == FGS_OK) {
            c->setup.measuring_mode = c->dev_cfg[FGS_LMS_CFG_MEASURING_MODE];
            c->setup.mount.x = FGS_FROM_DOUBLE(cfg->laser_x);
            enter(c, FGS_RLMS_STREAMING, now);
        }
        return;
    case FGS_RLMS_STREAMING:
        if (t->cmd == FGS_LMS_REPLY_VALUES) {
            /* the scan was taken about when its first byte left the device */
            double t_scan =
                now - (double)(t->len + FGS_LMS_HEADER_BYTES + FGS_LMS_CRC_BYTES) * 10.0 / (double)c->link.port.baud;
            if (fgs_lms_decode_values(t, &c->setup, &c->scan, NULL) != FGS_OK) {
                c->decode_errors++;
                return;
            }
            c->scans++;
            c->last_scan = now;
            c->on_scan(c->ctx, &c->scan, t_scan);
        }
        return;
    default: return;
    }
}

void fgs_rlms_poll(fgs_rlms *c, double now, bool readable)
{
    uint8_t buf[4096];
    size_t got;
    fgs_result r;
    const fgs_rcfg *cfg = c->cfg;
    if (c->st == FGS_RLMS_CLOSED) {
        if (fgs_rport_open_due(&c->link, cfg->lms_port, cfg->lms_baud, now, cfg)) {
            stats_fold(c);
            fgs_lms_parser_init(&c->parser, FGS_LMS_FROM_DEVICE);
            start_handshake(c, now);
        }
        return;
    }
    while (readable) {
        size_t off = 0;
        r = fgs_serial_read(&c->link.port, buf, sizeof buf, 0, &got);
        if (r == FGS_ERR_IO) {
            fgs_clock_log("laser: %s", fgs_serial_error(&c->link.port));
            reopen_later(c, now);
            return;
        }
        if (r != FGS_OK) {
            break;
        }
        while (off < got) {
            fgs_lms_event ev;
            size_t used;
            fgs_lms_parser_feed(&c->parser, buf + off, got - off, &used, &ev);
            off += used;
            if (ev.kind == FGS_LMS_EV_NONE) {
                break;
            }
            if (ev.kind == FGS_LMS_EV_NAK && c->st != FGS_RLMS_STREAMING && c->st != FGS_RLMS_CLOSED &&
                       c->st != FGS_RLMS_BAUD_SWITCH) {
                step_failed(c, now, true); /* the device saw a bad telegram: send it again */
            } else if (ev.kind == FGS_LMS_EV_TELEGRAM) {
                telegram(c, &ev.telegram, now);
            }
            if (c->st == FGS_RLMS_CLOSED) {
                return;
            }
        }
        if (got < sizeof buf) {
            break;
        }
    }
    if (c->st == FGS_RLMS_BAUD_SWITCH) {
        if (now >= c->deadline) {
            fgs_serial_set_baud(&c->link.port, cfg->lms_baud);
            fgs_serial_flush_input(&c->link.port);
            fgs_lms_parser_reset(&c->parser);
            enter(c, FGS_RLMS_VARIANT, now);
        }
    } else if (c->st == FGS_RLMS_STREAMING) {
        if (now - c->last_scan > cfg->lms_silence) {
            fgs_clock_log("laser silent for %.1f s, handshaking again", now - c->last_scan);
            c->silences++;
            start_handshake(c, now);
        }
    } else if (now >= c->deadline) {
        step_failed(c, now, false);
    }
}

void fgs_rlms_stop(fgs_rlms *c)
{
    uint8_t tx[16];
    size_t n;
    if (c->st == FGS_RLMS_STREAMING &&
        fgs_lms_req_mode(FGS_LMS_ADDR, FGS_LMS_MODE_REQUEST, tx, sizeof tx, &n) == FGS_OK) {
        send_tx(c, tx, n);
    }
}

void fgs_rlms_close(fgs_rlms *c)
{
    fgs_serial_close(&c->link.port);
    c->st = FGS_RLMS_CLOSED;
    stats_fold(c);
}

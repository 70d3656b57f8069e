/*
 * fgs_rlms: fgslam-robot's SICK LMS200 client: opens the port (again, with
 * backoff, when it fails), finds the device's baud rate, sets it up (baud,
 * variant, configuration read, installation mode and write only when the
 * units differ, stream start) as a non-blocking state machine with
 * deadlines, and hands each decoded scan to a callback. No allocation.
 *
 *   static fgs_rlms lms;
 *   fgs_rlms_init(&lms, &cfg, on_scan, ctx);   // cfg: fgs_rcfg, kept by pointer
 *   loop: poll(fgs_rlms_fd(&lms) for POLLIN, 10 ms);
 *         fgs_rlms_poll(&lms, fgs_clock_mono_s(), readable);
 *   end:  fgs_rlms_stop(&lms); fgs_rlms_close(&lms);
 *
 * Timing (fgs_rcfg, defaults: what sicktoolbox allows a real LMS2xx):
 * lms_timeout for the probe, the variant and the configuration read,
 * lms_mode_timeout for mode changes (baud, installation mode, stream),
 * lms_config_timeout for the configuration (EEPROM) write and
 * lms_baud_settle after a baud switch. A step without its reply is sent
 * again (three tries), except the configuration write: the device may
 * still be writing its EEPROM, so it is never sent again on a timeout; the
 * client reads the configuration back and writes it only if the units
 * still differ. A NAK (the device refused the telegram, so it is not
 * writing) or a refusal sends a step again at once.
 *
 * Scans: on_scan(ctx, scan, t) with the scan's time t (monotonic seconds:
 * the arrival of its last byte minus its transmission time at the line
 * rate); the scan is the client's own storage, valid during the call.
 * One thread.
 */
#ifndef FGS_TOOLS_ROBOT_LMS_H
#define FGS_TOOLS_ROBOT_LMS_H

#include <stdbool.h>

#include "fgslam/lms200.h"
#include "robot_cfg.h"
#include "robot_port.h"

typedef enum fgs_rlms_state {
    FGS_RLMS_CLOSED,
    FGS_RLMS_PROBE,
    FGS_RLMS_SET_BAUD,
    FGS_RLMS_BAUD_SWITCH,
    FGS_RLMS_VARIANT,
    FGS_RLMS_READ_CFG,
    FGS_RLMS_INSTALL,
    FGS_RLMS_WRITE_CFG,
    FGS_RLMS_START,
    FGS_RLMS_STREAMING
} fgs_rlms_state;

typedef void (*fgs_rlms_scan_fn)(void *ctx, const fgs_scan *scan, double t_scan);

typedef struct fgs_rlms {
    const fgs_rcfg *cfg;
    fgs_rlms_scan_fn on_scan;
    void *ctx;
    fgs_rport link;   /* the port, reopened with backoff */
    fgs_lms_parser parser;
    fgs_rlms_state st;
    double deadline, last_scan; /* monotonic s */
    int tries;
    unsigned probe_idx, nprobe;
    uint32_t probe_bauds[5];
    uint8_t dev_cfg[FGS_LMS_CONFIG_BYTES];
    fgs_lms_setup setup;
    fgs_scan scan;
    fgs_lms_parser_stats total; /* parser counts of closed sessions */
    unsigned long scans, decode_errors, handshakes, silences, config_writes;
} fgs_rlms;

/* Starts closed; the first poll opens the port. All pointers must not be NULL
 * except ctx; cfg must outlive the client. */
void fgs_rlms_init(fgs_rlms *c, const fgs_rcfg *cfg, fgs_rlms_scan_fn on_scan, void *ctx);
/* One step: open when due, read (when readable), feed, advance the set-up. */
void fgs_rlms_poll(fgs_rlms *c, double now, bool readable);
/* The descriptor to poll, -1 while closed. */
int fgs_rlms_fd(const fgs_rlms *c);
/* Name of a state, for messages. */
const char *fgs_rlms_state_name(fgs_rlms_state st);
/* Shutdown: "values on request" (stops the stream) if streaming. */
void fgs_rlms_stop(fgs_rlms *c);
/* Closes the port and adds the parser's counts to c->total. */
void fgs_rlms_close(fgs_rlms *c);

#endif

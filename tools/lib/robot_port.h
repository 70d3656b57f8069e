/*
 * fgs_rport: a device port of fgslam-robot's clients (robot_lms, robot_p2os)
 * that is opened again, with exponential backoff, whenever it fails.
 *
 *   fgs_rport_init(&p, "laser", cfg->backoff_min);
 *   if (closed && fgs_rport_open_due(&p, cfg->lms_port, cfg->lms_baud, now, cfg)) { ...handshake... }
 *   on an I/O error: fgs_rport_fail(&p, now, cfg->backoff_max);
 *
 * Messages go to stderr (fgs_clock_log) under the port's name: each open,
 * the first failed open and those at the backoff limit (all with verbose).
 * The backoff goes back to backoff_min with fgs_rport_connected. One thread.
 */
#ifndef FGS_TOOLS_ROBOT_PORT_H
#define FGS_TOOLS_ROBOT_PORT_H

#include <stdbool.h>
#include <stdint.h>

#include "fgslam/serial.h"
#include "robot_cfg.h"

typedef struct fgs_rport {
    fgs_serial port;
    const char *what;      /* "laser", "pioneer": in messages */
    double next_open;      /* monotonic s */
    double backoff;        /* s until the next open after a failure */
    unsigned long reconnects;
} fgs_rport;

/* Closed, due at once. p and what must not be NULL; what must outlive p. */
void fgs_rport_init(fgs_rport *p, const char *what, double backoff_min);
/* Opens path when due; true when it is open now (it was closed before). */
bool fgs_rport_open_due(fgs_rport *p, const char *path, uint32_t baud, double now, const fgs_rcfg *cfg);
/* Closes the port after a failure; the next open after the backoff, which doubles up to backoff_max. */
void fgs_rport_fail(fgs_rport *p, double now, double backoff_max);
/* The device answered: the next failure waits backoff_min again. */
void fgs_rport_connected(fgs_rport *p, double backoff_min);

#endif

/*
 * fgs_rpio: fgslam-robot's Pioneer (P2OS/AROS/ARCOS) client: opens the port
 * (again, with backoff), connects as the vendor's hosts do, keeps the
 * watchdog fed and hands each SIP's odometry to a callback. No allocation.
 *
 *   static fgs_rpio pio;
 *   fgs_rpio_init(&pio, &cfg, on_sip, ctx);    // cfg: fgs_rcfg, kept by pointer
 *   loop: poll(fgs_rpio_fd(&pio) for POLLIN, 10 ms);
 *         fgs_rpio_poll(&pio, fgs_clock_mono_s(), readable);
 *   end:  fgs_rpio_shutdown(&pio, now); fgs_rpio_close(&pio);
 *
 * Connection (ARIA's and Player p2os's order): SYNC0, SYNC1, SYNC2, each
 * answered by its echo, SYNC2's with the robot's identity; then OPEN and
 * (enable_motors) ENABLE 1. An identity is accepted in any handshake state
 * (a robot may answer a packet it took for SYNC2 with it). CLOSE is sent only
 * when a step went unanswered four times (0.5 s each: the robot may think an
 * old session is still open) or when SIPs arrive during the handshake (it
 * is); then the handshake starts again at SYNC0. After three handshakes
 * without an answer the port is reopened. Connected: PULSE whenever nothing
 * was sent for `pulse` s; no SIP for `pioneer_silence` s starts a new
 * handshake. Shutdown: VEL 0, RVEL 0, ENABLE 0, CLOSE.
 *
 * SIPs: on_sip(ctx, odom, t) with the odometry (fgs_p2os_odometry_update) and
 * the SIP's time t (monotonic seconds: arrival minus transmission time).
 * One thread.
 */
#ifndef FGS_TOOLS_ROBOT_P2OS_H
#define FGS_TOOLS_ROBOT_P2OS_H

#include <stdbool.h>

#include "fgslam/p2os.h"
#include "robot_cfg.h"
#include "robot_port.h"

typedef enum fgs_rpio_state {
    FGS_RPIO_CLOSED,
    FGS_RPIO_SYNC0,
    FGS_RPIO_SYNC1,
    FGS_RPIO_SYNC2,
    FGS_RPIO_CLOSING, /* CLOSE sent, SIPs drain, then SYNC0 */
    FGS_RPIO_CONNECTED
} fgs_rpio_state;

typedef void (*fgs_rpio_sip_fn)(void *ctx, const fgs_p2os_odom *odom, double t_sip);

typedef struct fgs_rpio {
    const fgs_rcfg *cfg;
    fgs_rpio_sip_fn on_sip;
    void *ctx;
    fgs_rport link;   /* the port, reopened with backoff */
    fgs_p2os_parser parser;
    fgs_rpio_state st;
    double deadline, last_tx, last_sip, connected_at; /* monotonic s */
    int tries;
    int failed_handshakes; /* since the last connection */
    fgs_p2os_params params;
    fgs_p2os_odometry odo;
    fgs_p2os_robot_id id;
    double worst_tx_gap;   /* s, while connected */
    fgs_p2os_parser_stats total; /* parser counts of closed sessions */
    unsigned long sips, handshakes, silences, closes;
} fgs_rpio;

/* Starts closed; the first poll opens the port. Pointers must not be NULL
 * except ctx; cfg must outlive the client. */
void fgs_rpio_init(fgs_rpio *c, const fgs_rcfg *cfg, fgs_rpio_sip_fn on_sip, void *ctx);
/* One step: open when due, read (when readable), feed, handshake, PULSE. */
void fgs_rpio_poll(fgs_rpio *c, double now, bool readable);
/* The descriptor to poll, -1 while closed. */
int fgs_rpio_fd(const fgs_rpio *c);
/* Connected: stops and disconnects the robot (VEL 0, RVEL 0, ENABLE 0, CLOSE). */
void fgs_rpio_shutdown(fgs_rpio *c, double now);
/* Closes the port and adds the parser's counts to c->total. */
void fgs_rpio_close(fgs_rpio *c);

#endif

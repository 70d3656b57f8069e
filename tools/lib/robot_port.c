/* A device port opened again with backoff: see robot_port.h. */
#include "robot_port.h"

#include <math.h>

#include "clock.h"

void fgs_rport_init(fgs_rport *p, const char *what, double backoff_min)
{
    fgs_serial_init(&p->port);
    p->what = what;
    p->next_open = 0;
    p->backoff = backoff_min;
    p->reconnects = 0;
}

bool fgs_rport_open_due(fgs_rport *p, const char *path, uint32_t baud, double now, const fgs_rcfg *cfg)
{
    if (now < p->next_open) {
        return false;
    }
    if (fgs_serial_open(&p->port, path, baud) == FGS_OK) {
        fgs_clock_log("%s port %s open (%s)", p->what, path, fgs_serial_backend_name(&p->port));
        return true;
    }
    if (cfg->verbose || p->backoff <= cfg->backoff_min || p->backoff >= cfg->backoff_max) {
        fgs_clock_log("%s: %s (next try in %.2f s)", p->what, fgs_serial_error(&p->port), p->backoff);
    }
    p->next_open = now + p->backoff;
    p->backoff = fmin(p->backoff * 2, cfg->backoff_max);
    return false;
}

void fgs_rport_fail(fgs_rport *p, double now, double backoff_max)
{
    fgs_serial_close(&p->port);
    p->next_open = now + p->backoff;
    p->backoff = fmin(p->backoff * 2, backoff_max);
    p->reconnects++;
}

void fgs_rport_connected(fgs_rport *p, double backoff_min) { p->backoff = backoff_min; }

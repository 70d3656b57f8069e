/* Clocks and time-stamped messages of the host tools: see clock.h. */
#include "clock.h"

#include <stdarg.h>
#include <stdio.h>
#include <time.h>

static const char *log_name = "fgslam";
static double log_t0;

static double clock_s(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

double fgs_clock_mono_s(void) { return clock_s(CLOCK_MONOTONIC); }

double fgs_clock_wall_s(void) { return clock_s(CLOCK_REALTIME); }

void fgs_clock_log_start(const char *name)
{
    log_name = name;
    log_t0 = fgs_clock_mono_s();
}

void fgs_clock_log(const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "%s: %7.3f ", log_name, fgs_clock_mono_s() - log_t0);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

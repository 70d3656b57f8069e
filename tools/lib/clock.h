/*
 * fgs_clock: the clocks and the time-stamped messages the host tools share
 * (fgslam-sim, fgslam-robot and the robot's parts in tools/lib).
 *
 *   fgs_clock_log_start("fgslam-robot");       // t = 0 from here
 *   double t = fgs_clock_mono_s();             // seconds, monotonic
 *   fgs_clock_log("laser streaming at %u baud", baud);
 *       -> stderr "fgslam-robot:   1.234 laser streaming at 38400 baud\n"
 *
 * The log line gets its newline here. One thread (the name and start time
 * are file-scope state of this module, set once at start-up).
 */
#ifndef FGS_TOOLS_CLOCK_H
#define FGS_TOOLS_CLOCK_H

/* CLOCK_MONOTONIC in seconds: for deadlines and intervals. */
double fgs_clock_mono_s(void);
/* CLOCK_REALTIME in seconds since the epoch: for stamps others read. */
double fgs_clock_wall_s(void);
/* Names the program in log lines and starts their clock. */
void fgs_clock_log_start(const char *name);
/* One line on stderr: "name: seconds-since-start message\n". */
void fgs_clock_log(const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 1, 2)))
#endif
    ;

#endif

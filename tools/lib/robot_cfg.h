/*
 * fgs_rcfg: fgslam-robot's configuration: the keys, their defaults and
 * domains, and the reader of KEY=VALUE files ('#' starts a comment; dashes
 * and underscores in keys are the same).
 *
 *   fgs_rcfg c; char err[FGS_RCFG_ERROR_CHARS];
 *   fgs_rcfg_default(&c);
 *   if (fgs_rcfg_file(&c, "robot.cfg", err, sizeof err) != FGS_OK) { puts(err); ... }
 *   if (fgs_rcfg_set(&c, "lms-baud", "38400", err, sizeof err) != FGS_OK) { ... }
 *
 * Keys, defaults:
 *   lms_port (/dev/ttyS0)   lms_baud 38400 (9600|19200|38400|500000)
 *   lms_angle 180           lms_resolution 0.5 (0.25|0.5|1 deg)
 *   lms_units cm (cm|mm)    laser_x 0.0 (m ahead of the robot centre)
 *   lms_timeout 1.0 (s: probe, variant, read configuration)
 *   lms_mode_timeout 3.0 (s: mode changes)  lms_config_timeout 15 (s: EEPROM write)
 *   lms_baud_settle 0.25 (s after a baud switch)
 *   pioneer_port (/dev/ttyS1) pioneer_baud 9600
 *   map_cells 2048          resolution 0.05 (m)
 *   kf_distance, kf_angle (m, deg; unset: the library's 0.5 m / 15 deg)  save_every 10 (keyframes)
 *   out (robot-out)         surface (tile|carpet|0..1, unset: library default)
 *   seed 1                  odometry_only 0        keyframes 0 (store capacity: library default)
 *   enable_motors 1         pulse 0.5 (s)          lms_silence 2.0 (s)
 *   pioneer_silence 1.0 (s) backoff_min 0.25 (s)   backoff_max 8.0 (s)
 *   max_run 0 (s, 0: until a signal)  verbose 0
 *   fis (unset: the built-in Fuzzy Predictor model; else an FLL file, see docs/fll.md)
 * The LMS timeouts default to what sicktoolbox allows a real LMS2xx.
 *
 * Errors: FGS_ERR_ARG for an unknown key, a value outside its domain or a
 * line that is not KEY=VALUE (the field keeps its value: a refused value is
 * never stored), FGS_ERR_IO for a file that cannot be read; err (if not
 * NULL) gets a one-line message naming the key, file and line. Text fields
 * are always NUL-terminated.
 */
#ifndef FGS_TOOLS_ROBOT_CFG_H
#define FGS_TOOLS_ROBOT_CFG_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fgslam/common.h"

#define FGS_RCFG_PATH_CHARS 256
#define FGS_RCFG_ERROR_CHARS (2 * FGS_RCFG_PATH_CHARS + 64)

typedef struct fgs_rcfg {
    char lms_port[FGS_RCFG_PATH_CHARS];
    uint32_t lms_baud;
    uint16_t lms_angle, lms_res_cdeg;
    uint8_t lms_units;                 /* FGS_LMS_UNITS_CM or _MM */
    double laser_x;                    /* m */
    double lms_timeout, lms_mode_timeout, lms_config_timeout, lms_baud_settle; /* s */
    char pioneer_port[FGS_RCFG_PATH_CHARS];
    uint32_t pioneer_baud;
    long map_cells;
    double resolution;                 /* m per cell */
    double kf_distance, kf_angle_deg;  /* the library's keyframe rule (< 0: its default) */
    long save_every;                   /* keyframes between map saves */
    char out[FGS_RCFG_PATH_CHARS];
    char fis[FGS_RCFG_PATH_CHARS];     /* Fuzzy Predictor model (FLL), "" = built-in */
    bool have_surface;
    double surface;
    uint32_t seed;
    bool odometry_only;
    long keyframes;
    bool enable_motors;
    double pulse, lms_silence, pioneer_silence, backoff_min, backoff_max, max_run; /* s */
    bool verbose;
} fgs_rcfg;

/* The defaults above. c must not be NULL. */
void fgs_rcfg_default(fgs_rcfg *c);
/* Sets one key (dashes or underscores) from its text value. */
fgs_result fgs_rcfg_set(fgs_rcfg *c, const char *key, const char *value, char *err, size_t err_cap);
/* Reads a KEY=VALUE file; stops at the first bad line. */
fgs_result fgs_rcfg_file(fgs_rcfg *c, const char *path, char *err, size_t err_cap);

#endif

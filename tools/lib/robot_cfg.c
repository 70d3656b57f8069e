/* fgslam-robot's configuration reader: see robot_cfg.h. */
#include "robot_cfg.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fgslam/lms200.h"

static void say(char *err, size_t cap, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static void say(char *err, size_t cap, const char *fmt, ...)
{
    va_list ap;
    if (err == NULL || cap == 0) {
        return;
    }
    va_start(ap, fmt);
    vsnprintf(err, cap, fmt, ap);
    va_end(ap);
}

void fgs_rcfg_default(fgs_rcfg *c)
{
    memset(c, 0, sizeof *c);
    snprintf(c->lms_port, sizeof c->lms_port, "/dev/ttyS0");
    c->lms_baud = 38400;
    c->lms_angle = 180;
    c->lms_res_cdeg = 50;
    c->lms_units = FGS_LMS_UNITS_CM;
    c->lms_timeout = 1.0;        /* sicktoolbox: 1 s for a reply */
    c->lms_mode_timeout = 3.0;   /* sicktoolbox: 3 s for a mode change */
    c->lms_config_timeout = 15.0; /* sicktoolbox: 15 s for a configuration (EEPROM) write */
    c->lms_baud_settle = 0.25;   /* sicktoolbox: 250 ms after a baud switch */
    snprintf(c->pioneer_port, sizeof c->pioneer_port, "/dev/ttyS1");
    c->pioneer_baud = 9600;
    c->map_cells = 2048;
    c->resolution = 0.05;
    c->kf_distance = -1.0; /* unset: the library's keyframe rule (fgs_slam_config_default) */
    c->kf_angle_deg = -1.0;
    c->save_every = 10;
    snprintf(c->out, sizeof c->out, "robot-out");
    c->seed = 1;
    c->enable_motors = true;
    c->pulse = 0.5;
    c->lms_silence = 2.0;
    c->pioneer_silence = 1.0;
    c->backoff_min = 0.25;
    c->backoff_max = 8.0;
}

static bool num(const char *v, double lo, double hi, double *out)
{
    char *end;
    double d;
    errno = 0;
    d = strtod(v, &end);
    if (end == v || *end != '\0' || errno != 0 || !(d >= lo && d <= hi)) {
        return false;
    }
    *out = d;
    return true;
}

static bool copy_path(char *dst, const char *v)
{
    if (strlen(v) >= FGS_RCFG_PATH_CHARS) {
        return false;
    }
    memcpy(dst, v, strlen(v) + 1);
    return true;
}

fgs_result fgs_rcfg_set(fgs_rcfg *c, const char *key_in, const char *v, char *err, size_t err_cap)
{
    char key[64];
    size_t i;
    double d;
    bool ok = true;
    for (i = 0; key_in[i] != '\0' && i + 1 < sizeof key; i++) {
        key[i] = key_in[i] == '-' ? '_' : key_in[i];
    }
    key[i] = '\0';
    if (strcmp(key, "lms_port") == 0) {
        ok = copy_path(c->lms_port, v);
    } else if (strcmp(key, "pioneer_port") == 0) {
        ok = copy_path(c->pioneer_port, v);
    } else if (strcmp(key, "out") == 0) {
        ok = copy_path(c->out, v);
    } else if (strcmp(key, "fis") == 0) {
        ok = copy_path(c->fis, v);
    } else if (strcmp(key, "lms_baud") == 0) {
        uint8_t m;
        ok = num(v, 0, 1e7, &d) && fgs_lms_baud_mode((uint32_t)d, &m) == FGS_OK;
        if (ok) { /* a refused value is never cast into its field */
            c->lms_baud = (uint32_t)d;
        }
    } else if (strcmp(key, "pioneer_baud") == 0) {
        ok = num(v, 0, 1e7, &d) && (d == 9600 || d == 19200 || d == 38400 || d == 57600 || d == 115200);
        if (ok) { /* a refused value is never cast into its field */
            c->pioneer_baud = (uint32_t)d;
        }
    } else if (strcmp(key, "lms_angle") == 0) {
        ok = num(v, 100, 180, &d) && (d == 100 || d == 180);
        if (ok) { /* a refused value is never cast into its field */
            c->lms_angle = (uint16_t)d;
        }
    } else if (strcmp(key, "lms_resolution") == 0) {
        ok = num(v, 0.2, 1.0, &d) && (d == 0.25 || d == 0.5 || d == 1.0);
        if (ok) { /* a refused value is never cast into its field */
            c->lms_res_cdeg = (uint16_t)lround(d * 100);
        }
    } else if (strcmp(key, "lms_units") == 0) {
        ok = strcmp(v, "cm") == 0 || strcmp(v, "mm") == 0;
        if (ok) {
            c->lms_units = strcmp(v, "mm") == 0 ? FGS_LMS_UNITS_MM : FGS_LMS_UNITS_CM;
        }
    } else if (strcmp(key, "lms_timeout") == 0) {
        ok = num(v, 0.05, 60, &c->lms_timeout);
    } else if (strcmp(key, "lms_mode_timeout") == 0) {
        ok = num(v, 0.05, 60, &c->lms_mode_timeout);
    } else if (strcmp(key, "lms_config_timeout") == 0) {
        ok = num(v, 0.05, 120, &c->lms_config_timeout);
    } else if (strcmp(key, "lms_baud_settle") == 0) {
        ok = num(v, 0, 5, &c->lms_baud_settle);
    } else if (strcmp(key, "laser_x") == 0) {
        ok = num(v, -5, 5, &c->laser_x);
    } else if (strcmp(key, "map_cells") == 0) {
        ok = num(v, 16, 32768, &d);
        if (ok) { /* a refused value is never cast into its field */
            c->map_cells = (long)d;
        }
    } else if (strcmp(key, "resolution") == 0) {
        ok = num(v, 0.001, 10, &c->resolution);
    } else if (strcmp(key, "kf_distance") == 0) {
        ok = num(v, 0, 1000, &c->kf_distance);
    } else if (strcmp(key, "kf_angle") == 0) {
        ok = num(v, 0, 360, &c->kf_angle_deg);
    } else if (strcmp(key, "save_every") == 0) {
        ok = num(v, 1, 1e9, &d);
        if (ok) { /* a refused value is never cast into its field */
            c->save_every = (long)d;
        }
    } else if (strcmp(key, "surface") == 0) {
        c->have_surface = true;
        if (strcmp(v, "tile") == 0) {
            c->surface = 0;
        } else if (strcmp(v, "carpet") == 0) {
            c->surface = 1;
        } else {
            ok = num(v, 0, 1, &c->surface);
        }
    } else if (strcmp(key, "seed") == 0) {
        ok = num(v, 0, 4294967295.0, &d);
        if (ok) { /* a refused value is never cast into its field */
            c->seed = (uint32_t)d;
        }
    } else if (strcmp(key, "odometry_only") == 0) {
        ok = num(v, 0, 1, &d);
        if (ok) { /* a refused value is never cast into its field */
            c->odometry_only = d != 0;
        }
    } else if (strcmp(key, "keyframes") == 0) {
        ok = num(v, 0, 65535, &d);
        if (ok) { /* a refused value is never cast into its field */
            c->keyframes = (long)d;
        }
    } else if (strcmp(key, "enable_motors") == 0) {
        ok = num(v, 0, 1, &d);
        if (ok) { /* a refused value is never cast into its field */
            c->enable_motors = d != 0;
        }
    } else if (strcmp(key, "verbose") == 0) {
        ok = num(v, 0, 1, &d);
        if (ok) { /* a refused value is never cast into its field */
            c->verbose = d != 0;
        }
    } else if (strcmp(key, "pulse") == 0) {
        ok = num(v, 0.05, 1.9, &c->pulse);
    } else if (strcmp(key, "lms_silence") == 0) {
        ok = num(v, 0.1, 3600, &c->lms_silence);
    } else if (strcmp(key, "pioneer_silence") == 0) {
        ok = num(v, 0.1, 3600, &c->pioneer_silence);
    } else if (strcmp(key, "backoff_min") == 0) {
        ok = num(v, 0.01, 60, &c->backoff_min);
    } else if (strcmp(key, "backoff_max") == 0) {
        ok = num(v, 0.01, 600, &c->backoff_max);
    } else if (strcmp(key, "max_run") == 0) {
        ok = num(v, 0, 1e9, &c->max_run);
    } else {
        say(err, err_cap, "unknown key %s", key_in);
        return FGS_ERR_ARG;
    }
    if (!ok) {
        say(err, err_cap, "bad value for %s: %s", key_in, v);
        return FGS_ERR_ARG;
    }
    return FGS_OK;
}

fgs_result fgs_rcfg_file(fgs_rcfg *c, const char *path, char *err, size_t err_cap)
{
    char line[512], msg[FGS_RCFG_ERROR_CHARS];
    int n = 0;
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        say(err, err_cap, "%s: %s", path, strerror(errno));
        return FGS_ERR_IO;
    }
    while (fgets(line, sizeof line, f) != NULL) {
        char *p = line, *eq, *end, *hash = strchr(line, '#');
        n++;
        if (hash != NULL) {
            *hash = '\0';
        }
        while (*p == ' ' || *p == '\t') {
            p++;
        }
        end = p + strlen(p);
        while (end > p && (end[-1] == '\n' || end[-1] == '\r' || end[-1] == ' ' || end[-1] == '\t')) {
            *--end = '\0';
        }
        if (*p == '\0') {
            continue;
        }
        eq = strchr(p, '=');
        if (eq == NULL) {
            say(err, err_cap, "%s:%d: expected KEY=VALUE", path, n);
            fclose(f);
            return FGS_ERR_ARG;
        }
        *eq = '\0';
        end = eq;
        while (end > p && (end[-1] == ' ' || end[-1] == '\t')) {
            *--end = '\0';
        }
        eq++;
        while (*eq == ' ' || *eq == '\t') {
            eq++;
        }
        if (fgs_rcfg_set(c, p, eq, msg, sizeof msg) != FGS_OK) {
            say(err, err_cap, "%s:%d: %s", path, n, msg);
            fclose(f);
            return FGS_ERR_ARG;
        }
    }
    fclose(f);
    return FGS_OK;
}

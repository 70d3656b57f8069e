/* CARMEN log reader: line splitting, field checks, conversion to fgs_scan. */
#include "carmen.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

/* Longest line: ROBOTLASER1 with FGS_MAX_BEAMS ranges and as many
 * remissions, plus its fixed fields. */
#define MAX_TOKENS (2 * FGS_MAX_BEAMS + 32)
#define FLASER_FIXED 9      /* 6 pose values, timestamp, host, logger timestamp */
#define ROBOTLASER_FIXED 24 /* every field of ROBOTLASER1 but the two arrays */
#define DEG_RAD 0.0174532925199432958
#define LINE_CAP_MAX (64u << 20) /* no sane log line is longer */

typedef struct token {
    const char *s;
    size_t len;
} token;

struct fgs_carmen_reader {
    gzFile gz;                /* NULL for a parse-only reader */
    bool stream_failed;       /* the stream broke: report once, then the end */
    fgs_carmen_config cfg;
    double param_max_range_m; /* 0 until PARAM robot_front_laser_max */
    double param_offset_m;    /* PARAM robot_frontlaser_offset */
    uint32_t line;            /* lines read so far */
    char *buf;                /* current line */
    size_t cap;
    token tok[MAX_TOKENS];
    size_t ntok;
    fgs_carmen_counts counts;
    uint32_t error_line;
    size_t error_text;        /* where the message starts after "line N: " */
    char error[FGS_CARMEN_ERROR_CHARS];
    fgs_carmen_record scratch; /* parsed here, copied out on success only */
};

void fgs_carmen_config_default(fgs_carmen_config *cfg)
{
    cfg->max_range_m = 0.0;
    cfg->laser_offset_m = NAN;
}

/* ---- errors --------------------------------------------------------------- */
static fgs_result fail(fgs_carmen_reader *r, fgs_result code, const char *fmt, ...)
{
    va_list ap;
    int n = snprintf(r->error, sizeof r->error, "line %lu: ", (unsigned long)r->line);
    if (n < 0 || (size_t)n >= sizeof r->error) {
        n = 0;
    }
    r->error_text = (size_t)n;
    va_start(ap, fmt);
    vsnprintf(r->error + n, sizeof r->error - (size_t)n, fmt, ap);
    va_end(ap);
    r->error_line = r->line;
    return code;
}

const char *fgs_carmen_error(const fgs_carmen_reader *r) { return r != NULL ? r->error : ""; }
uint32_t fgs_carmen_error_line(const fgs_carmen_reader *r) { return r != NULL ? r->error_line : 0; }

void fgs_carmen_get_counts(const fgs_carmen_reader *r, fgs_carmen_counts *out) { *out = r->counts; }

double fgs_carmen_max_range(const fgs_carmen_reader *r)
{
    if (r->cfg.max_range_m > 0.0) {
        return r->cfg.max_range_m;
    }
    return r->param_max_range_m > 0.0 ? r->param_max_range_m : FGS_CARMEN_DEFAULT_MAX_RANGE_M;
}

double fgs_carmen_laser_offset(const fgs_carmen_reader *r)
{
    return isnan(r->cfg.laser_offset_m) ? r->param_offset_m : r->cfg.laser_offset_m;
}

/* ---- geometry --------------------------------------------------------------- */
fgs_result fgs_carmen_flaser_geometry(uint16_t n, double *angle_min_rad, double *angle_step_rad)
{
    const double deg = DEG_RAD;
    double min = -90.0 * deg, step;
    if (n == 0 || angle_min_rad == NULL || angle_step_rad == NULL) {
        return FGS_ERR_ARG;
    }
    if (n == 1) {
        min = 0.0;
        step = deg;
    } else if (n == 180 || n == 181) {
        step = deg;
    } else if (n == 360 || n == 361) {
        step = 0.5 * deg;
    } else if (n == 400 || n == 401) {
        min = -50.0 * deg;
        step = 0.25 * deg;
    } else {
        step = 180.0 * deg / (double)(n - 1);
    }
    *angle_min_rad = min;
    *angle_step_rad = step;
    return FGS_OK;
}

void fgs_carmen_pose_between(const fgs_carmen_pose *a, const fgs_carmen_pose *b, fgs_carmen_pose *out)
{
    double c = cos(a->theta), s = sin(a->theta), dx = b->x - a->x, dy = b->y - a->y;
    fgs_carmen_pose r;
    r.x = c * dx + s * dy;
    r.y = -s * dx + c * dy;
    r.theta = atan2(sin(b->theta - a->theta), cos(b->theta - a->theta));
    *out = r;
}

void fgs_carmen_pose_compose(const fgs_carmen_pose *a, const fgs_carmen_pose *b, fgs_carmen_pose *out)
{
    double c = cos(a->theta), s = sin(a->theta);
    fgs_carmen_pose r;
    r.x = a->x + c * b->x - s * b->y;
    r.y = a->y + s * b->x + c * b->y;
    r.theta = atan2(sin(a->theta + b->theta), cos(a->theta + b->theta));
    *out = r;
}

/* ---- fields ----------------------------------------------------------------- */
static void tokenize(fgs_carmen_reader *r, const char *line)
{
    const char *p = line;
    r->ntok = 0;
    for (;;) {
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') {
            p++;
        }
        if (*p == '\0') {
            return;
        }
        if (r->ntok == MAX_TOKENS) {
            r->ntok++; /* marks "too many": the caller reports it */
            return;
        }
        r->tok[r->ntok].s = p;
        while (*p != '\0' && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n') {
            p++;
        }
        r->tok[r->ntok].len = (size_t)(p - r->tok[r->ntok].s);
        r->ntok++;
    }
}

static bool tok_is(const token *t, const char *word)
{
    size_t n = strlen(word);
    return t->len == n && memcmp(t->s, word, n) == 0;
}

/* Any strtod number, NaN and infinities included: the token must be all of it. */
static bool tok_double(const token *t, double *out)
{
    char *end;
    double v;
    errno = 0;
    v = strtod(t->s, &end);
    if (end != t->s + t->len || t->len == 0) {
        return false;
    }
    *out = v; /* ERANGE: huge values become inf, tiny ones 0: the checks below decide */
    return true;
}

static bool tok_finite(const token *t, double *out)
{
    double v;
    if (!tok_double(t, &v) || !isfinite(v)) {
        return false;
    }
    *out = v;
    return true;
}

static bool tok_long(const token *t, long *out)
{
    char *end;
    long v;
    errno = 0;
    v = strtol(t->s, &end, 10);
    if (end != t->s + t->len || t->len == 0 || errno != 0) {
        return false;
    }
    *out = v;
    return true;
}

static void tok_copy(const token *t, char *dst, size_t cap)
{
    size_t n = t->len < cap - 1 ? t->len : cap - 1;
    memcpy(dst, t->s, n);
    dst[n] = '\0';
}

/* Reads `count` finite numbers starting at token `first` into out[]. */
static fgs_result read_finite(fgs_carmen_reader *r, const char *what, size_t first, size_t count, double *out)
{
    size_t i;
    for (i = 0; i < count; i++) {
        const token *t = &r->tok[first + i];
        if (!tok_finite(t, &out[i])) {
            return fail(r, FGS_ERR_PROTO, "%s: field %lu '%.*s' is not a finite number", what,
                        (unsigned long)(first + i), (int)(t->len > 24 ? 24 : t->len), t->s);
        }
    }
    return FGS_OK;
}

/* Beam count at token i: 1..FGS_MAX_BEAMS. */
static fgs_result read_count(fgs_carmen_reader *r, const char *what, size_t i, long *n)
{
    if (i >= r->ntok || !tok_long(&r->tok[i], n) || *n < 0) {
        return fail(r, FGS_ERR_PROTO, "%s: bad beam count", what);
    }
    if (*n > FGS_MAX_BEAMS) {
        return fail(r, FGS_ERR_FULL, "%s: %ld beams, more than FGS_MAX_BEAMS (%d)", what, *n, FGS_MAX_BEAMS);
    }
    return FGS_OK;
}

/* Ranges at tokens first..first+n-1 into rec->range_m and rec->scan. */
static fgs_result read_ranges(fgs_carmen_reader *r, const char *what, size_t first, fgs_carmen_record *rec,
                              double max_range_m)
{
    const double limit = max_range_m - FGS_CARMEN_MAX_TOLERANCE_M;
    uint16_t i, returns = 0;
    for (i = 0; i < rec->scan.count; i++) {
        const token *t = &r->tok[first + i];
        double v;
        if (!tok_double(t, &v)) {
            return fail(r, FGS_ERR_PROTO, "%s: range %u '%.*s' is not a number", what, (unsigned)i,
                        (int)(t->len > 24 ? 24 : t->len), t->s);
        }
        rec->range_m[i] = (float)v;
        if (v > 0.0 && v < limit) { /* false for NaN */
            bool ok;
            fgs_scan_set_range_mm(&rec->scan, i, (int32_t)lround(v * 1000.0), &ok);
            returns = (uint16_t)(returns + (ok ? 1 : 0));
        }
    }
    rec->returns = returns;
    return FGS_OK;
}

static fgs_result read_stamps(fgs_carmen_reader *r, const char *what, size_t ts, fgs_carmen_record *rec)
{
    double t, lt;
    if (!tok_finite(&r->tok[ts], &t) || !tok_finite(&r->tok[ts + 2], &lt)) {
        return fail(r, FGS_ERR_PROTO, "%s: timestamps are not finite numbers", what);
    }
    if (fabs(t) > 9.0e12) { /* stamp_us must fit int64 with room to spare */
        return fail(r, FGS_ERR_PROTO, "%s: timestamp %g out of range", what, t);
    }
    rec->timestamp = t;
    rec->logger_timestamp = lt;
    rec->scan.stamp_us = (int64_t)llround(t * 1.0e6);
    return FGS_OK;
}

static fgs_result init_scan(fgs_carmen_reader *r, const char *what, fgs_carmen_record *rec, long n, double amin,
                            double astep, double max_range_m)
{
    if (n == 0) {
        return fail(r, FGS_ERR_PROTO, "%s: no beams", what);
    }
    if (fgs_scan_init(&rec->scan, (uint16_t)n, FGS_FROM_DOUBLE(amin), FGS_FROM_DOUBLE(astep),
                      FGS_FROM_DOUBLE(max_range_m)) != FGS_OK) {
        return fail(r, FGS_ERR_PROTO, "%s: bad geometry (start %g, step %g, max %g)", what, amin, astep,
                    max_range_m);
    }
    return FGS_OK;
}

static void set_pose(fgs_carmen_pose *p, const double *v)
{
    p->x = v[0];
    p->y = v[1];
    p->theta = v[2];
}

static fgs_result parse_flaser(fgs_carmen_reader *r, fgs_carmen_record *rec)
{
    static const char what[] = "FLASER";
    double amin = 0.0, astep = 0.0, pose[6], max_range = fgs_carmen_max_range(r);
    long n;
    size_t tail;
    fgs_result e = read_count(r, what, 1, &n);
    if (e != FGS_OK) {
        return e;
    }
    if (r->ntok != 2 + (size_t)n + FLASER_FIXED) {
        return fail(r, FGS_ERR_PROTO, "FLASER: %ld beams need %lu fields, the line has %lu", n,
                    (unsigned long)(2 + (size_t)n + FLASER_FIXED), (unsigned long)r->ntok);
    }
    if (n == 0) {
        return fail(r, FGS_ERR_PROTO, "%s: no beams", what);
    }
    fgs_carmen_flaser_geometry((uint16_t)n, &amin, &astep);
    tail = 2 + (size_t)n;
    if ((e = init_scan(r, what, rec, n, amin, astep, max_range)) != FGS_OK ||
        (e = read_ranges(r, what, 2, rec, max_range)) != FGS_OK ||
        (e = read_finite(r, what, tail, 6, pose)) != FGS_OK || (e = read_stamps(r, what, tail + 6, rec)) != FGS_OK) {
        return e;
    }
    set_pose(&rec->laser, pose);
    set_pose(&rec->odom, pose + 3);
    rec->scan.mount.x = FGS_FROM_DOUBLE(fgs_carmen_laser_offset(r));
    rec->tv = 0.0;
    rec->rv = 0.0;
    return FGS_OK;
}

static fgs_result parse_robotlaser(fgs_carmen_reader *r, fgs_carmen_record *rec)
{
    static const char what[] = "ROBOTLASER1";
    double cfgv[5], tail[11], max_range;
    long type, mode, n, m;
    size_t at;
    fgs_result e;
    if (r->ntok < 9) {
        return fail(r, FGS_ERR_PROTO, "ROBOTLASER1: %lu fields, too few", (unsigned long)r->ntok);
    }
    if (!tok_long(&r->tok[1], &type) || !tok_long(&r->tok[7], &mode)) {
        return fail(r, FGS_ERR_PROTO, "ROBOTLASER1: laser type or remission mode is not an integer");
    }
    if ((e = read_finite(r, what, 2, 5, cfgv)) != FGS_OK || (e = read_count(r, what, 8, &n)) != FGS_OK) {
        return e;
    }
    at = 9 + (size_t)n; /* remission count */
    if (at >= r->ntok || !tok_long(&r->tok[at], &m) || m < 0 || m > FGS_MAX_BEAMS) {
        return fail(r, FGS_ERR_PROTO, "ROBOTLASER1: bad remission count (or too few fields for %ld beams)", n);
    }
    if (r->ntok != ROBOTLASER_FIXED + (size_t)n + (size_t)m) {
        return fail(r, FGS_ERR_PROTO, "ROBOTLASER1: %ld beams and %ld remissions need %lu fields, the line has %lu",
                    n, m, (unsigned long)(ROBOTLASER_FIXED + (size_t)n + (size_t)m), (unsigned long)r->ntok);
    }
    /* the user's fixed maximum wins, then the line's own */
    max_range = r->cfg.max_range_m > 0.0 ? r->cfg.max_range_m : cfgv[3];
    at += 1 + (size_t)m; /* first pose field */
    if ((e = init_scan(r, what, rec, n, cfgv[0], cfgv[2], max_range)) != FGS_OK ||
        (e = read_ranges(r, what, 9, rec, max_range)) != FGS_OK || (e = read_finite(r, what, at, 11, tail)) != FGS_OK ||
        (e = read_stamps(r, what, at + 11, rec)) != FGS_OK) {
        return e;
    }
    set_pose(&rec->laser, tail);
    set_pose(&rec->odom, tail + 3);
    {
        fgs_carmen_pose mount; /* the laser pose seen from the robot pose */
        fgs_carmen_pose_between(&rec->odom, &rec->laser, &mount);
        rec->scan.mount.x = FGS_FROM_DOUBLE(mount.x);
        rec->scan.mount.y = FGS_FROM_DOUBLE(mount.y);
        rec->scan.mount.theta = FGS_FROM_DOUBLE(mount.theta);
    }
    rec->tv = tail[6];
    rec->rv = tail[7];
    return FGS_OK;
}

static fgs_result parse_odom(fgs_carmen_reader *r, fgs_carmen_record *rec)
{
    double v[6];
    fgs_result e;
    if (r->ntok != 10) {
        return fail(r, FGS_ERR_PROTO, "ODOM: needs 10 fields, the line has %lu", (unsigned long)r->ntok);
    }
    if ((e = read_finite(r, "ODOM", 1, 6, v)) != FGS_OK || (e = read_stamps(r, "ODOM", 7, rec)) != FGS_OK) {
        return e;
    }
    set_pose(&rec->odom, v);
    rec->tv = v[3];
    rec->rv = v[4];
    return FGS_OK;
}

static fgs_result parse_param(fgs_carmen_reader *r, fgs_carmen_record *rec)
{
    const token *name, *value;
    double v = 0.0;
    if (r->ntok < 3) {
        return fail(r, FGS_ERR_PROTO, "PARAM: needs a name and a value");
    }
    name = &r->tok[1];
    value = &r->tok[2];
    if (tok_is(name, "robot_frontlaser_offset") || tok_is(name, "robot_front_laser_max")) {
        if (!tok_finite(value, &v)) {
            return fail(r, FGS_ERR_PROTO, "PARAM %.*s: value '%.*s' is not a number", (int)name->len, name->s,
                        (int)(value->len > 24 ? 24 : value->len), value->s);
        }
        if (tok_is(name, "robot_frontlaser_offset")) {
            r->param_offset_m = v;
        } else if (v > 0.0) {
            r->param_max_range_m = v;
        } else {
            return fail(r, FGS_ERR_PROTO, "PARAM robot_front_laser_max: %g is not positive", v);
        }
    }
    tok_copy(name, rec->param_name, sizeof rec->param_name);
    tok_copy(value, rec->param_value, sizeof rec->param_value);
    /* "PARAM name value [ipc_timestamp] host logger_timestamp": old logs lack
     * the ipc stamp, so take the first number after the value, if any */
    rec->timestamp = 0.0;
    rec->logger_timestamp = 0.0;
    if (r->ntok >= 4) {
        double t;
        if (tok_finite(&r->tok[3], &t)) {
            rec->timestamp = t;
        }
        if (tok_finite(&r->tok[r->ntok - 1], &t)) {
            rec->logger_timestamp = t;
        }
    }
    return FGS_OK;
}

/* Copies what a record of this type carries: a whole laser record is ~5 KB
 * and ODOM lines outnumber lasers 15 to 1 in the Radish logs. */
static void copy_out(const fgs_carmen_record *from, fgs_carmen_record *to)
{
    if (from->type == FGS_CARMEN_LASER) {
        *to = *from;
        return;
    }
    to->type = from->type;
    to->line = from->line;
    to->timestamp = from->timestamp;
    to->logger_timestamp = from->logger_timestamp;
    if (from->type == FGS_CARMEN_ODOM) {
        to->odom = from->odom;
        to->tv = from->tv;
        to->rv = from->rv;
    } else {
        memcpy(to->param_name, from->param_name, sizeof to->param_name);
        memcpy(to->param_value, from->param_value, sizeof to->param_value);
    }
}

fgs_result fgs_carmen_parse_line(fgs_carmen_reader *r, const char *line, fgs_carmen_record *out, bool *handled)
{
    fgs_result e;
    fgs_carmen_type type;
    fgs_carmen_record *rec;
    if (r == NULL || line == NULL || out == NULL || handled == NULL) {
        return FGS_ERR_ARG;
    }
    rec = &r->scratch;
    tokenize(r, line);
    if (r->ntok > MAX_TOKENS) {
        return fail(r, FGS_ERR_PROTO, "more than %d fields", MAX_TOKENS);
    }
    if (r->ntok == 0 || r->tok[0].s[0] == '#') {
        *handled = false;
        return FGS_OK;
    }
    if (tok_is(&r->tok[0], "FLASER")) {
        type = FGS_CARMEN_LASER;
        e = parse_flaser(r, rec);
    } else if (tok_is(&r->tok[0], "ROBOTLASER1")) {
        type = FGS_CARMEN_LASER;
        e = parse_robotlaser(r, rec);
    } else if (tok_is(&r->tok[0], "ODOM")) {
        type = FGS_CARMEN_ODOM;
        e = parse_odom(r, rec);
    } else if (tok_is(&r->tok[0], "PARAM")) {
        type = FGS_CARMEN_PARAM;
        e = parse_param(r, rec);
    } else {
        *handled = false;
        return FGS_OK;
    }
    if (e != FGS_OK) {
        return e;
    }
    rec->type = type;
    rec->line = r->line;
    copy_out(rec, out);
    *handled = true;
    return FGS_OK;
}

/* ---- files ------------------------------------------------------------------- */
static fgs_result reader_new(fgs_carmen_reader **out, const fgs_carmen_config *cfg)
{
    fgs_carmen_reader *r = calloc(1, sizeof *r);
    if (r == NULL) {
        return FGS_ERR_FULL;
    }
    if (cfg != NULL) {
        r->cfg = *cfg;
    } else {
        fgs_carmen_config_default(&r->cfg);
    }
    r->cap = 16384;
    r->buf = malloc(r->cap);
    if (r->buf == NULL) {
        free(r);
        return FGS_ERR_FULL;
    }
    *out = r;
    return FGS_OK;
}

fgs_result fgs_carmen_create(fgs_carmen_reader **out, const fgs_carmen_config *cfg)
{
    if (out == NULL) {
        return FGS_ERR_ARG;
    }
    return reader_new(out, cfg);
}

fgs_result fgs_carmen_open(fgs_carmen_reader **out, const char *path, const fgs_carmen_config *cfg, char *err,
                           size_t errlen)
{
    fgs_carmen_reader *r;
    fgs_result e;
    if (out == NULL || path == NULL) {
        return FGS_ERR_ARG;
    }
    if ((e = reader_new(&r, cfg)) != FGS_OK) {
        if (err != NULL && errlen > 0) {
            snprintf(err, errlen, "%s: out of memory", path);
        }
        return e;
    }
    r->gz = gzopen(path, "rb");
    if (r->gz == NULL) {
        if (err != NULL && errlen > 0) {
            snprintf(err, errlen, "%s: %s", path, errno != 0 ? strerror(errno) : "cannot open");
        }
        fgs_carmen_close(r);
        return FGS_ERR_IO;
    }
    gzbuffer(r->gz, 1 << 17);
    *out = r;
    return FGS_OK;
}

void fgs_carmen_close(fgs_carmen_reader *r)
{
    if (r == NULL) {
        return;
    }
    if (r->gz != NULL) {
        gzclose(r->gz);
    }
    free(r->buf);
    free(r);
}

/* Reads one line into r->buf. *got false at the end of the file. */
static fgs_result read_line(fgs_carmen_reader *r, bool *got, bool *newline)
{
    size_t len = 0;
    int zerr;
    *got = false;
    *newline = false;
    if (r->stream_failed) {
        return FGS_OK;
    }
    for (;;) {
        if (r->cap - len < 2) {
            char *bigger = r->cap < LINE_CAP_MAX ? realloc(r->buf, r->cap * 2) : NULL;
            if (bigger == NULL) {
                return fail(r, FGS_ERR_FULL, "line longer than %lu bytes: out of memory", (unsigned long)r->cap);
            }
            r->buf = bigger;
            r->cap *= 2;
        }
        if (gzgets(r->gz, r->buf + len, (int)(r->cap - len)) == NULL) {
            break;
        }
        len += strlen(r->buf + len);
        if (len > 0 && r->buf[len - 1] == '\n') {
            *newline = true;
            break;
        }
        if (gzeof(r->gz)) {
            break;
        }
    }
    r->buf[len] = '\0';
    /* zlib flags a cut gzip stream while decoded lines are still buffered:
     * only a line that ends without its newline is affected */
    if (!*newline) {
        gzerror(r->gz, &zerr);
        if (zerr != Z_OK && zerr != Z_STREAM_END) {
            r->stream_failed = true;
            r->line++;
            if (zerr == Z_BUF_ERROR) {
                return fail(r, FGS_ERR_TRUNC, "compressed log ends early (truncated gzip)");
            }
            return fail(r, FGS_ERR_IO, "read failed: %s", gzerror(r->gz, &zerr));
        }
    }
    if (len > 0) {
        r->line++;
        *got = true;
    }
    return FGS_OK;
}

fgs_result fgs_carmen_next(fgs_carmen_reader *r, fgs_carmen_record *rec)
{
    if (r == NULL || rec == NULL || r->gz == NULL) {
        return FGS_ERR_ARG;
    }
    for (;;) {
        bool got, newline, handled;
        fgs_result e = read_line(r, &got, &newline);
        if (e == FGS_OK && !got) {
            rec->type = FGS_CARMEN_END;
            rec->line = r->line;
            return FGS_OK;
        }
        if (e == FGS_OK) {
            r->counts.lines++;
            e = fgs_carmen_parse_line(r, r->buf, rec, &handled);
            if (e != FGS_OK && !newline) {
                /* a partial last line is what a crashed logger leaves */
                char reason[FGS_CARMEN_ERROR_CHARS];
                snprintf(reason, sizeof reason, "%s", r->error + r->error_text);
                e = fail(r, FGS_ERR_TRUNC, "truncated last line (no newline): %s", reason);
            }
        }
        if (e != FGS_OK) {
            r->counts.errors++;
            return e;
        }
        if (!handled) {
            r->counts.skipped++;
            continue;
        }
        switch (rec->type) {
        case FGS_CARMEN_LASER: r->counts.lasers++; break;
        case FGS_CARMEN_ODOM: r->counts.odoms++; break;
        case FGS_CARMEN_PARAM: r->counts.params++; break;
        case FGS_CARMEN_END: break;
        }
        return FGS_OK;
    }
}

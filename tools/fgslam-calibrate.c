/*
 * fgslam-calibrate: fits the Fuzzy Predictor's output universes to a robot
 * from logs with known poses, and writes the fitted model as FLL.
 *
 *   fgslam-calibrate LOG TRUTH [LOG TRUTH ...] [options] [-o OUT.fll]
 *
 * LOG: a CARMEN replay log (FLASER / ROBOTLASER1 lines with odometry);
 * TRUTH: the true poses in TUM format (t x y z qx qy qz qw), matched to the
 * scans by time (within 0.5 ms). Every step between two matched scans gives
 * the odometry's motion a (robot frame) and the true motion b; the errors
 * the radii must cover are |a.xy - b.xy| (r_s) and |wrap(a.theta -
 * b.theta)| (r_theta), as when the SLAM samples around previous estimate
 * (+) odometry. The predictor runs on a and dt (slam.c's dt rules) with a
 * reset before every step, so it predicts per-step radii.
 *
 * The fit. Each output's centroid is affine in its universe when the
 * universe and its terms are stretched together, so an output k is
 * lo_k + u_k * span_k with u_k in [0, 1] fixed by the inputs, and a radius
 * is L + sum_k span_k u_k (L = sum of the group's lo_k). For each radius
 * (r_s: trans_error, vehicle_pos; r_theta: drift, rot_error,
 * vehicle_theta) the tool picks the non-negative (L, span_k) with the
 * smallest mean radius among those that cover the error on at least
 * --coverage of the steps (a grid over the directions, the scale from the
 * coverage quantile, then a local refinement). Outputs the data give no
 * weight to keep a span of 0.2% of the group's so their terms stay valid;
 * L is shared among the group's outputs as the base model shares it
 * (the vehicle-specific output takes it when the base has none).
 * --scale-only keeps the base model's proportions and fits one factor per
 * radius. Input partitions and rules are not touched.
 *
 * Prints to stderr, for the base and the fitted model: coverage of each
 * radius, mean radii and the mean sample count N_s (default predictor
 * config). --evaluate prints that for --fis (or the built-in model) and
 * writes nothing. Exit codes: 0 ok, 1 usage, 2 input error, 3 output error.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "carmen.h"
#include "fgslam/predictor.h"
#include "fll.h"

#define EXIT_USAGE 1
#define EXIT_INPUT 2
#define EXIT_OUTPUT 3
#define MAX_PAIRS 32
#define MATCH_S 5e-4          /* truth stamp within this of the scan's */
#define MAX_STEP_M 10.0       /* slam.c's default max_step_m: larger jumps are not steps */
#define GRID 40               /* directions: simplex points 1/GRID apart */
#define MIN_SPAN_SHARE 0.002  /* an output's span at least this share of its group's */

enum { R_V, R_W, R_SURF, R_D, R_DRIFT, R_TRANS, R_ROT, R_VTH, R_VS };
static const int pos_roles[] = { R_TRANS, R_VS };
static const int head_roles[] = { R_DRIFT, R_ROT, R_VTH };

typedef struct step {
    double dx, dy, dth, dt;
    double e_s, e_th;
    double r_s, r_th; /* the last model run's radii for the step */
} step;

typedef struct steps {
    size_t n, cap;
    step *s;
} steps;

typedef struct options {
    const char *log[MAX_PAIRS];
    const char *truth[MAX_PAIRS];
    int pairs;
    const char *fis;
    const char *out;
    const char *name;
    double coverage;
    double surface;
    double pushes;
    bool scale_only;
    bool evaluate;
} options;

static fgs_fuzzy base, fitted;
static fgs_fll_info base_info;
static fgs_predictor pred;

static void usage(FILE *f)
{
    fprintf(f, "usage: fgslam-calibrate LOG TRUTH [LOG TRUTH ...] [options]\n"
               "  LOG TRUTH        replay log with odometry (CARMEN) and its true poses (TUM)\n"
               "  --fis FILE       model to start from (default: the built-in one)\n"
               "  --coverage P     share of steps each radius must cover, 0.5..0.999 (default 0.95)\n"
               "  --surface S      surface input during the fit, 0..1 (default 0, the predictor's)\n"
               "  --scale-only     keep the model's proportions, fit one factor per radius\n"
               "  --drop-pushes K  after a first fit, leave out steps with an error over K times\n"
               "                   their radius (pushes the encoders never saw), then fit again\n"
               "  --evaluate       only print coverage and sample counts of --fis on the logs\n"
               "  --name NAME      engine name in the FLL (default: the base's + _calibrated)\n"
               "  -o FILE          write the FLL here (default: stdout)\n");
}

/* ---- reading ---------------------------------------------------------------- */
typedef struct tum {
    double t, x, y, th;
} tum;

static int tum_cmp(const void *a, const void *b)
{
    double d = ((const tum *)a)->t - ((const tum *)b)->t;
    return d < 0 ? -1 : (d > 0 ? 1 : 0);
}

static tum *read_tum(const char *path, size_t *count)
{
    FILE *f = fopen(path, "r");
    char line[512];
    size_t n = 0, cap = 0;
    unsigned long ln = 0;
    tum *v = NULL;
    if (f == NULL) {
        fprintf(stderr, "fgslam-calibrate: %s: %s\n", path, strerror(errno));
        return NULL;
    }
    while (fgets(line, sizeof line, f) != NULL) {
        double t, x, y, z, qx, qy, qz, qw;
        ln++;
        if (line[0] == '#' || line[0] == '\n') {
            continue;
        }
        if (sscanf(line, "%lf %lf %lf %lf %lf %lf %lf %lf", &t, &x, &y, &z, &qx, &qy, &qz, &qw) != 8 ||
            !isfinite(t) || !isfinite(x) || !isfinite(y) || !isfinite(qz) || !isfinite(qw)) {
            fprintf(stderr, "fgslam-calibrate: %s line %lu: expected t x y z qx qy qz qw\n", path, ln);
            fclose(f);
            free(v);
            return NULL;
        }
        if (n == cap) {
            size_t ncap = cap != 0 ? 2 * cap : 1024;
            tum *bigger = realloc(v, ncap * sizeof *v);
            if (bigger == NULL) {
                fclose(f);
                free(v);
                return NULL;
            }
            v = bigger;
            cap = ncap;
        }
        v[n].t = t;
        v[n].x = x;
        v[n].y = y;
        v[n].th = 2.0 * atan2(qz, qw); /* planar: rotation about z only */
        n++;
    }
    fclose(f);
    qsort(v, n, sizeof *v, tum_cmp);
    *count = n;
    return v;
}

static const tum *match(const tum *v, size_t n, double t)
{
    size_t lo = 0, hi = n;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (v[mid].t < t) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    if (lo < n && fabs(v[lo].t - t) <= MATCH_S) {
        return &v[lo];
    }
    if (lo > 0 && fabs(v[lo - 1].t - t) <= MATCH_S) {
        return &v[lo - 1];
    }
    return NULL;
}

static double wrap(double a) { return atan2(sin(a), cos(a)); }

/* slam.c's dt: whole milliseconds, repeated or too close stamps count 1 s. */
static double step_dt(int64_t prev_us, int64_t us)
{
    double dt = (double)((us - prev_us) / 1000) / 1000.0;
    if (us <= prev_us || dt < 0.05) {
        return 1.0;
    }
    return dt > 3600.0 ? 3600.0 : dt;
}

static bool push(steps *st, const step *s)
{
    if (st->n == st->cap) {
        size_t ncap = st->cap != 0 ? 2 * st->cap : 1024;
        step *bigger = realloc(st->s, ncap * sizeof *bigger);
        if (bigger == NULL) {
            return false;
        }
        st->s = bigger;
        st->cap = ncap;
    }
    st->s[st->n++] = *s;
    return true;
}

static int read_pair(const char *log, const char *truth, steps *st)
{
    fgs_carmen_reader *r = NULL;
    fgs_carmen_record *rec = malloc(sizeof *rec);
    size_t nt = 0, before = st->n;
    tum *tv = read_tum(truth, &nt);
    fgs_carmen_pose prev_odo = { 0, 0, 0 };
    tum prev_true = { 0, 0, 0, 0 };
    int64_t prev_us = 0;
    bool have_prev = false;
    unsigned long unmatched = 0, jumps = 0;
    char err[256];
    int code = 0;
    if (tv == NULL || rec == NULL || fgs_carmen_open(&r, log, NULL, err, sizeof err) != FGS_OK) {
        if (tv != NULL && rec != NULL) {
            fprintf(stderr, "fgslam-calibrate: %s\n", err);
        }
        free(tv);
        free(rec);
        return EXIT_INPUT;
    }
    for (;;) {
        fgs_result e = fgs_carmen_next(r, rec);
        const tum *t;
        if (e != FGS_OK) {
            fprintf(stderr, "fgslam-calibrate: %s: %s (skipped)\n", log, fgs_carmen_error(r));
            continue;
        }
        if (rec->type == FGS_CARMEN_END) {
            break;
        }
        if (rec->type != FGS_CARMEN_LASER) {
            continue;
        }
        t = match(tv, nt, rec->timestamp);
        if (t == NULL) {
            unmatched++;
            have_prev = false; /* the next step starts at the next matched scan */
            continue;
        }
        if (have_prev) {
            fgs_carmen_pose a, pt, ct, b;
            step s;
            fgs_carmen_pose_between(&prev_odo, &rec->odom, &a);
            pt.x = prev_true.x; pt.y = prev_true.y; pt.theta = prev_true.th;
            ct.x = t->x; ct.y = t->y; ct.theta = t->th;
            fgs_carmen_pose_between(&pt, &ct, &b);
            if (hypot(a.x, a.y) > MAX_STEP_M) {
                jumps++;
            } else {
                s.dx = a.x;
                s.dy = a.y;
                s.dth = a.theta;
                s.dt = step_dt(prev_us, rec->scan.stamp_us);
                s.e_s = hypot(a.x - b.x, a.y - b.y);
                s.e_th = fabs(wrap(a.theta - b.theta));
                s.r_s = s.r_th = 0; /* run_model fills them */
                if (!push(st, &s)) {
                    fprintf(stderr, "fgslam-calibrate: out of memory\n");
                    code = EXIT_INPUT;
                    break;
                }
            }
        }
        prev_odo = rec->odom;
        prev_true = *t;
        prev_us = rec->scan.stamp_us;
        have_prev = true;
    }
    fgs_carmen_close(r);
    free(rec);
    free(tv);
    fprintf(stderr, "fgslam-calibrate: %s: %lu steps", log, (unsigned long)(st->n - before));
    if (unmatched > 0) {
        fprintf(stderr, ", %lu scans without a truth pose", unmatched);
    }
    if (jumps > 0) {
        fprintf(stderr, ", %lu odometry jumps left out", jumps);
    }
    fprintf(stderr, "\n");
    return code;
}

/* ---- the predictor over the steps --------------------------------------------- */
typedef struct evaluation {
    double cover_s, cover_th, joint, mean_rs, mean_rth, mean_ns;
} evaluation;

/* Per step and role: the output's value (0 for absent roles). */
static int run_model(const fgs_fuzzy *model, double surface, steps *st, double *out /* n x 9 */,
                     evaluation *ev)
{
    fgs_predictor_config cfg;
    size_t i;
    double cs = 0, ct = 0, cj = 0, rs = 0, rt = 0, ns = 0;
    fgs_predictor_config_default(&cfg);
    cfg.surface = FGS_FROM_DOUBLE(surface);
    if (fgs_predictor_init_engine(&pred, &cfg, model) != FGS_OK) {
        fprintf(stderr, "fgslam-calibrate: the model is no Fuzzy Predictor model (variable names: predictor.h)\n");
        return EXIT_INPUT;
    }
    for (i = 0; i < st->n; i++) {
        step *s = &st->s[i];
        fgs_pose m;
        fgs_prediction p;
        double r_s, r_th;
        m.x = FGS_FROM_DOUBLE(s->dx);
        m.y = FGS_FROM_DOUBLE(s->dy);
        m.theta = FGS_FROM_DOUBLE(s->dth);
        fgs_predictor_reset(&pred);
        if (fgs_predictor_step(&pred, &m, FGS_FROM_DOUBLE(s->dt), &p) != FGS_OK) {
            fprintf(stderr, "fgslam-calibrate: predictor refused step %lu\n", (unsigned long)i);
            return EXIT_INPUT;
        }
        if (out != NULL) {
            double *o = &out[9 * i];
            memset(o, 0, 9 * sizeof *o);
            o[R_DRIFT] = FGS_TO_DOUBLE(p.drift_rad);
            o[R_TRANS] = FGS_TO_DOUBLE(p.translational_m);
            o[R_ROT] = FGS_TO_DOUBLE(p.rotational_rad);
            o[R_VTH] = FGS_TO_DOUBLE(p.vehicle_theta_rad);
            o[R_VS] = FGS_TO_DOUBLE(p.vehicle_s_m);
        }
        r_s = FGS_TO_DOUBLE(p.step_r_s_m);
        r_th = FGS_TO_DOUBLE(p.step_r_theta_rad);
        s->r_s = r_s;
        s->r_th = r_th;
        cs += s->e_s <= r_s;
        ct += s->e_th <= r_th;
        cj += s->e_s <= r_s && s->e_th <= r_th;
        rs += r_s;
        rt += r_th;
        ns += p.samples;
    }
    if (ev != NULL) {
        double n = st->n > 0 ? (double)st->n : 1.0;
        ev->cover_s = cs / n;
        ev->cover_th = ct / n;
        ev->joint = cj / n;
        ev->mean_rs = rs / n;
        ev->mean_rth = rt / n;
        ev->mean_ns = ns / n;
    }
    return 0;
}

static void report(const char *what, const evaluation *e)
{
    fprintf(stderr, "fgslam-calibrate: %-10s cover r_s %.3f  r_theta %.3f  both %.3f   mean r_s %.4f m  "
                    "r_theta %.3f deg   mean N_s %.1f\n",
            what, e->cover_s, e->cover_th, e->joint, e->mean_rs, e->mean_rth * 57.29577951308232, e->mean_ns);
}

/* ---- the fit ----------------------------------------------------------------- */
typedef struct group {
    int m;                  /* outputs present */
    int role[3];
    int var[3];             /* engine variable of each */
    double lo[3], span[3];  /* base universes */
    size_t n;
    double *f;              /* n x (m + 1): 1, u_1..u_m */
    double *e;              /* errors */
    double *ratio;          /* work */
    double target;
} group;

/* k-th smallest (0-based) of v[0..n), n > k; v is reordered (quickselect). */
static double select_kth(double *v, size_t n, size_t k)
{
    long lo = 0, hi = (long)n - 1, kk = (long)k;
    while (lo < hi) {
        double pivot = v[lo + (hi - lo) / 2], t;
        long i = lo, j = hi;
        while (i <= j) {
            while (v[i] < pivot) {
                i++;
            }
            while (v[j] > pivot) {
                j--;
            }
            if (i <= j) {
                t = v[i];
                v[i] = v[j];
                v[j] = t;
                i++;
                j--;
            }
        }
        if (kk <= j) {
            hi = j;
        } else if (kk >= i) {
            lo = i;
        } else {
            return v[kk]; /* between the partitions: equal to the pivot */
        }
    }
    return v[kk];
}

/* Scale c making w cover the target share, and the mean radius c * w.f. */
static double cost(group *g, const double *w, double *scale)
{
    size_t i, k;
    double mean = 0.0, c;
    int j;
    for (i = 0; i < g->n; i++) {
        const double *f = &g->f[i * (size_t)(g->m + 1)];
        double r = 0.0;
        for (j = 0; j <= g->m; j++) {
            r += w[j] * f[j];
        }
        mean += r;
        g->ratio[i] = r > 0.0 ? g->e[i] / r : (g->e[i] > 0.0 ? INFINITY : 0.0);
    }
    k = (size_t)ceil(g->target * (double)g->n);
    k = k > 0 ? k - 1 : 0;
    /* rounding must not lose the k-th step: in Q16.16 the universes and the
     * centroids carry a few LSB, up to ~0.2 % of a radius of a few cm */
    c = select_kth(g->ratio, g->n, k) * (1.0 + (FGS_FIXED ? 5e-3 : 1e-6));
    if (scale != NULL) {
        *scale = c;
    }
    return isfinite(c) ? c * mean / (double)g->n : INFINITY;
}

/* Best direction on the simplex: grid, then moves of mass between two
 * coordinates, halving the move until it is tiny. */
static void fit_group(group *g, double *best_w)
{
    int d = g->m + 1, i, j, a[4] = { 0, 0, 0, 0 };
    double w[4], best = INFINITY, delta;
    /* enumerate a[0..d) >= 0 summing to GRID */
    for (;;) {
        int s = 0;
        for (i = 0; i < d - 1; i++) {
            s += a[i];
        }
        if (s <= GRID) {
            a[d - 1] = GRID - s;
            for (i = 0; i < d; i++) {
                w[i] = (double)a[i] / GRID;
            }
            {
                double c = cost(g, w, NULL);
                if (c < best) {
                    best = c;
                    memcpy(best_w, w, sizeof w);
                }
            }
        }
        for (i = 0; i < d - 1; i++) { /* next combination of the first d-1 counts */
            if (++a[i] <= GRID) {
                break;
            }
            a[i] = 0;
        }
        if (i == d - 1) {
            break;
        }
    }
    for (delta = 1.0 / GRID; delta > 1e-5;) {
        bool better = false;
        for (i = 0; i < d; i++) {
            for (j = 0; j < d; j++) {
                double c;
                if (i == j || best_w[j] < delta) {
                    continue;
                }
                memcpy(w, best_w, sizeof w);
                w[i] += delta;
                w[j] -= delta;
                c = cost(g, w, NULL);
                if (c < best) {
                    best = c;
                    memcpy(best_w, w, sizeof w);
                    better = true;
                }
            }
        }
        if (!better) {
            delta *= 0.5;
        }
    }
}

/* Stretches output var of f onto [lo, lo + span] with its terms. */
static void restretch(fgs_fuzzy *f, int var, double lo, double span)
{
    fgs_fuzzy_var *v = &f->vars[var];
    double olo = FGS_TO_DOUBLE(v->min), ospan = FGS_TO_DOUBLE(v->max) - olo, k = span / ospan;
    uint8_t t;
    int i;
    fgs_fuzzy_var copy = *v;
    fgs_real p[4];
    /* rebuild the terms through add_term so the derived fields follow */
    v->min = FGS_FROM_DOUBLE(lo);
    v->max = FGS_FROM_DOUBLE(lo + span);
    v->default_value = FGS_FROM_DOUBLE(lo + (FGS_TO_DOUBLE(copy.default_value) - olo) * k);
    v->term_count = 0;
    for (t = 0; t < copy.term_count; t++) {
        int used = copy.terms[t].shape == FGS_FUZZY_TRIANGLE ? 3 : (copy.terms[t].shape == FGS_FUZZY_TRAPEZOID ? 4 : 2);
        for (i = 0; i < 4; i++) {
            p[i] = i < used ? FGS_FROM_DOUBLE(lo + (FGS_TO_DOUBLE(copy.terms[t].params[i]) - olo) * k) : 0;
        }
        (void)fgs_fuzzy_add_term(f, (uint8_t)var, copy.terms[t].name, copy.terms[t].shape, p, NULL);
    }
}

static int setup_group(group *g, const int *roles, int nroles, const steps *st, const double *out, bool position)
{
    int k;
    size_t i;
    g->m = 0;
    for (k = 0; k < nroles; k++) {
        uint8_t var = pred.role[roles[k]];
        if (var != FGS_PREDICTOR_ABSENT) {
            g->role[g->m] = roles[k];
            g->var[g->m] = var;
            g->lo[g->m] = FGS_TO_DOUBLE(base.vars[var].min);
            g->span[g->m] = FGS_TO_DOUBLE(base.vars[var].max) - g->lo[g->m];
            g->m++;
        }
    }
    g->n = st->n;
    g->f = malloc(st->n * (size_t)(g->m + 1) * sizeof *g->f);
    g->e = malloc(st->n * sizeof *g->e);
    g->ratio = malloc(st->n * sizeof *g->ratio);
    if (g->f == NULL || g->e == NULL || g->ratio == NULL) {
        return EXIT_INPUT;
    }
    for (i = 0; i < st->n; i++) {
        double *f = &g->f[i * (size_t)(g->m + 1)];
        f[0] = 1.0;
        for (k = 0; k < g->m; k++) {
            f[k + 1] = (out[9 * i + g->role[k]] - g->lo[k]) / g->span[k];
        }
        g->e[i] = position ? st->s[i].e_s : st->s[i].e_th;
    }
    return 0;
}

/* Fits one radius and writes the universes into fitted. */
static void apply_group(group *g, bool scale_only)
{
    double w[4], c, base_l = 0.0, span_sum = 0.0, l;
    int k, floor_k = g->m - 1;
    for (k = 0; k < g->m; k++) {
        base_l += g->lo[k];
    }
    if (scale_only) {
        w[0] = base_l;
        for (k = 0; k < g->m; k++) {
            w[k + 1] = g->span[k];
        }
    } else {
        fit_group(g, w);
    }
    for (k = 1; k <= g->m; k++) {
        span_sum += w[k];
    }
    for (k = 1; k <= g->m; k++) { /* keep every term a real term */
        if (w[k] < MIN_SPAN_SHARE * span_sum || w[k] <= 0.0) {
            w[k] = span_sum > 0.0 ? MIN_SPAN_SHARE * span_sum : 1e-6;
        }
    }
    (void)cost(g, w, &c);
    l = c * w[0];
    for (k = 0; k < g->m; k++) {
        /* the floor L shared as the base shares it; without one, the
         * vehicle-specific output (listed last) carries it */
        double share = base_l > 0.0 ? g->lo[k] / base_l : (k == floor_k ? 1.0 : 0.0);
        restretch(&fitted, g->var[k], l * share, c * w[k + 1]);
    }
}

/* ---- main ---------------------------------------------------------------------- */
static bool parse_double(const char *s, double lo, double hi, double *out)
{
    char *end;
    double v;
    errno = 0;
    v = strtod(s, &end);
    if (end == s || *end != '\0' || errno != 0 || !(v >= lo && v <= hi)) {
        return false;
    }
    *out = v;
    return true;
}

static int parse_args(int argc, char **argv, options *o)
{
    const char *files[2 * MAX_PAIRS];
    int i, nf = 0;
    memset(o, 0, sizeof *o);
    o->coverage = 0.95;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage(stdout);
            exit(0);
        } else if (strcmp(a, "--scale-only") == 0) {
            o->scale_only = true;
        } else if (strcmp(a, "--evaluate") == 0) {
            o->evaluate = true;
        } else if (a[0] != '-') {
            if (nf == 2 * MAX_PAIRS) {
                fprintf(stderr, "fgslam-calibrate: at most %d LOG TRUTH pairs\n", MAX_PAIRS);
                return EXIT_USAGE;
            }
            files[nf++] = a;
        } else if (i + 1 == argc) {
            fprintf(stderr, "fgslam-calibrate: %s needs a value\n", a);
            return EXIT_USAGE;
        } else if (strcmp(a, "--fis") == 0) {
            o->fis = argv[++i];
        } else if (strcmp(a, "-o") == 0) {
            o->out = argv[++i];
        } else if (strcmp(a, "--name") == 0) {
            o->name = argv[++i];
        } else if (strcmp(a, "--coverage") == 0) {
            if (!parse_double(argv[++i], 0.5, 0.999, &o->coverage)) {
                fprintf(stderr, "fgslam-calibrate: --coverage takes 0.5..0.999\n");
                return EXIT_USAGE;
            }
        } else if (strcmp(a, "--drop-pushes") == 0) {
            if (!parse_double(argv[++i], 1.5, 100.0, &o->pushes)) {
                fprintf(stderr, "fgslam-calibrate: --drop-pushes takes 1.5..100\n");
                return EXIT_USAGE;
            }
        } else if (strcmp(a, "--surface") == 0) {
            if (!parse_double(argv[++i], 0.0, 1.0, &o->surface)) {
                fprintf(stderr, "fgslam-calibrate: --surface takes 0..1\n");
                return EXIT_USAGE;
            }
        } else {
            fprintf(stderr, "fgslam-calibrate: unknown option %s\n", a);
            return EXIT_USAGE;
        }
    }
    if (nf == 0 || nf % 2 != 0) {
        usage(stderr);
        return EXIT_USAGE;
    }
    for (i = 0; i < nf / 2; i++) {
        o->log[i] = files[2 * i];
        o->truth[i] = files[2 * i + 1];
    }
    o->pairs = nf / 2;
    return 0;
}

static int write_fll(const options *o)
{
    fgs_fll_info info = base_info;
    size_t n = 0;
    char *text;
    FILE *f;
    int code = 0;
    if (o->name != NULL) {
        snprintf(info.name, sizeof info.name, "%s", o->name);
    } else {
        char name[FGS_FLL_NAME_CHARS];
        snprintf(name, sizeof name, "%.40s_calibrated", base_info.name[0] != '\0' ? base_info.name : "predictor");
        memcpy(info.name, name, sizeof name);
    }
    (void)fgs_fll_write(&fitted, &info, NULL, 0, &n);
    text = malloc(n + 1);
    if (text == NULL || fgs_fll_write(&fitted, &info, text, n + 1, &n) != FGS_OK) {
        free(text);
        return EXIT_OUTPUT;
    }
    f = o->out != NULL ? fopen(o->out, "w") : stdout;
    if (f == NULL || fwrite(text, 1, n, f) != n || (f != stdout && fclose(f) != 0) ||
        (f == stdout && fflush(stdout) != 0)) {
        fprintf(stderr, "fgslam-calibrate: cannot write %s: %s\n", o->out != NULL ? o->out : "stdout",
                strerror(errno));
        code = EXIT_OUTPUT;
    }
    free(text);
    return code;
}

/* Leaves out the steps whose error is over k times the radius the last run
 * gave them: a push, motion the encoders never saw, is the recovery
 * search's job (slam.h), and would widen every radius to cover it. */
static size_t drop_pushes(steps *st, double k)
{
    size_t i, kept = 0;
    for (i = 0; i < st->n; i++) {
        const step *s = &st->s[i];
        if (s->e_s <= k * s->r_s && s->e_th <= k * s->r_th) {
            st->s[kept++] = *s;
        }
    }
    i = st->n - kept;
    st->n = kept;
    return i;
}

static void free_group(group *g)
{
    free(g->f);
    free(g->e);
    free(g->ratio);
    memset(g, 0, sizeof *g);
}

/* Fits both radii of the base model to the steps into `fitted`; out holds
 * the base model's outputs on these steps (run_model). */
static int fit(const options *o, steps *st, double *out, group *gp, group *gh, evaluation *e1)
{
    int code = 0;
    free_group(gp);
    free_group(gh);
    gp->target = gh->target = o->coverage;
    if (code == 0) code = setup_group(gp, pos_roles, 2, st, out, true);
    if (code == 0) code = setup_group(gh, head_roles, 3, st, out, false);
    if (code == 0) {
        fitted = base;
        apply_group(gp, o->scale_only);
        apply_group(gh, o->scale_only);
        code = run_model(&fitted, o->surface, st, NULL, e1);
    }
    return code;
}

int main(int argc, char **argv)
{
    options o;
    steps st = { 0, 0, NULL };
    double *out = NULL;
    group gp, gh;
    evaluation e0, e1;
    char err[FGS_FLL_ERROR_CHARS + 256];
    int code = parse_args(argc, argv, &o), i;
    if (code != 0) {
        return code;
    }
    memset(&gp, 0, sizeof gp);
    memset(&gh, 0, sizeof gh);
    if (o.fis != NULL) {
        if (fgs_fll_read_file(o.fis, &base, &base_info, err, sizeof err) != FGS_OK) {
            fprintf(stderr, "fgslam-calibrate: %s\n", err);
            return EXIT_INPUT;
        }
    } else {
        (void)fgs_predictor_build_model(&base, FGS_FUZZY_DEFAULT_RESOLUTION);
        memset(&base_info, 0, sizeof base_info);
        strcpy(base_info.name, "predictor");
    }
    for (i = 0; i < o.pairs && code == 0; i++) {
        code = read_pair(o.log[i], o.truth[i], &st);
    }
    if (code == 0 && st.n < 20) {
        fprintf(stderr, "fgslam-calibrate: %lu steps are too few to fit anything\n", (unsigned long)st.n);
        code = EXIT_INPUT;
    }
    if (code == 0) {
        out = malloc(st.n * 9 * sizeof *out);
        code = out == NULL ? EXIT_INPUT : run_model(&base, o.surface, &st, out, &e0);
    }
    if (code == 0) {
        report(o.evaluate ? "model" : "base", &e0);
    }
    if (code == 0 && !o.evaluate) {
        code = fit(&o, &st, out, &gp, &gh, &e1);
        if (code == 0 && o.pushes > 0) {
            size_t all = st.n, dropped = drop_pushes(&st, o.pushes);
            fprintf(stderr, "fgslam-calibrate: %lu of %lu steps left out as pushes (error over %.1f x the radius)\n",
                    (unsigned long)dropped, (unsigned long)all, o.pushes);
            if (dropped > 0 && st.n < 20) {
                fprintf(stderr, "fgslam-calibrate: %lu steps are too few to fit anything\n", (unsigned long)st.n);
                code = EXIT_INPUT;
            } else if (dropped > 0) {
                code = run_model(&base, o.surface, &st, out, NULL);
                if (code == 0) code = fit(&o, &st, out, &gp, &gh, &e1);
            }
        }
        if (code == 0) {
            report("calibrated", &e1);
            code = write_fll(&o);
        }
    }
    free_group(&gp);
    free_group(&gh);
    free(out);
    free(st.s);
    return code;
}

/* Fuzzy Predictor tests: the orderings the thesis states (rough above
 * slippery, faster and longer above slower and shorter, accumulation until
 * reset), eq. 3.13-3.14 recomputed here in double precision, the sample
 * cloud's geometry, determinism and the refusals. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "fgslam/predictor.h"

/* exact-value checks: Q16.16 resolves 1.5e-5, so allow a few steps there */
#if FGS_FIXED
#define EPS 1e-4
#else
#define EPS 1e-6
#endif

#define PI 3.14159265358979323846

static fgs_predictor pred; /* holds an 8 KiB engine: static */

static void init_with(const fgs_predictor_config *cfg)
{
    assert_int_equal(fgs_predictor_init(&pred, cfg), FGS_OK);
}

static void init_default(double surface)
{
    fgs_predictor_config cfg;
    fgs_predictor_config_default(&cfg);
    cfg.surface = FGS_FROM_DOUBLE(surface);
    init_with(&cfg);
}

/* One step of dist metres straight ahead with a turn of dtheta over dt s. */
static fgs_prediction step(double dist, double dtheta, double dt)
{
    fgs_pose m;
    fgs_prediction out;
    m.x = FGS_FROM_DOUBLE(dist);
    m.y = 0;
    m.theta = FGS_FROM_DOUBLE(dtheta);
    assert_int_equal(fgs_predictor_step(&pred, &m, FGS_FROM_DOUBLE(dt), &out), FGS_OK);
    return out;
}

/* Fresh predictor, one step: the per-step radii. */
static fgs_prediction once(double surface, double dist, double dtheta, double dt)
{
    init_default(surface);
    return step(dist, dtheta, dt);
}

#define RS(p) FGS_TO_DOUBLE((p).step_r_s_m)
#define RT(p) FGS_TO_DOUBLE((p).step_r_theta_rad)

static void test_config_default_is_valid_and_within_the_ga_budget(void **state)
{
    fgs_predictor_config cfg;
    (void)state;
    fgs_predictor_config_default(&cfg);
    init_with(&cfg);
    assert_true(cfg.max_samples <= FGS_GA_MAX_POP);
    assert_true(cfg.min_samples >= 24 && cfg.min_samples <= cfg.max_samples);
    assert_float_equal(FGS_TO_DOUBLE(cfg.resolution_m), 0.05, EPS);
    assert_float_equal(FGS_TO_DOUBLE(cfg.surface), 0.0, EPS); /* slippery */
}

/* Table 3.3 is never lower for rough than for slippery and table 3.2 is one
 * label higher in most cells; table 3.1 (drift) is lower for rough, but the
 * rotational error's wider universe dominates at ordinary steps. */
static void test_rough_surface_gives_larger_radii(void **state)
{
    fgs_prediction s, r;
    (void)state;
    /* 0.8 m at 0.27 m/s with a slight turn: the logs' typical step */
    s = once(0.0, 0.8, 0.1, 3.0);
    r = once(1.0, 0.8, 0.1, 3.0);
    assert_true(RT(r) > RT(s) * 1.05);
    assert_true(RS(r) >= RS(s) - EPS);
    /* a short slow step (distance L, velocity L): table 3.3 VL vs L */
    s = once(0.0, 0.4, 0.0, 4.0);
    r = once(1.0, 0.4, 0.0, 4.0);
    assert_true(RS(r) > RS(s) * 1.05);
    assert_true(RT(r) > RT(s));
    /* turning on the spot */
    s = once(0.0, 0.05, 0.5, 1.2);
    r = once(1.0, 0.05, 0.5, 1.2);
    assert_true(RS(r) > RS(s));
    assert_true(RT(r) > RT(s) * 1.1);
    /* half-way surface lies between */
    s = once(0.0, 0.4, 0.0, 4.0);
    r = once(0.5, 0.4, 0.0, 4.0);
    assert_true(RS(r) > RS(s) && RS(r) < RS(once(1.0, 0.4, 0.0, 4.0)));
}

/* Over 1 m, 0.1 -> 0.35 -> 0.7 m/s: table 3.3 rows M and H rise with the
 * velocity. Turning at 0.4 rad/s (angular velocity HIGH), table 3.2 rises
 * with the linear velocity. (Driving straight, table 3.1 lowers drift at
 * high speed, so r_theta is not monotonic there and is not tested.) */
static void test_faster_motion_gives_larger_radii(void **state)
{
    fgs_prediction a, b, c;
    (void)state;
    a = once(0.0, 1.0, 0.0, 1.0 / 0.1);
    b = once(0.0, 1.0, 0.0, 1.0 / 0.35);
    c = once(0.0, 1.0, 0.0, 1.0 / 0.7);
    assert_true(RS(b) > RS(a) * 1.1);
    assert_true(RS(c) > RS(b));
    a = once(0.0, 0.5, 0.4 * 0.5 / 0.1, 0.5 / 0.1);
    b = once(0.0, 0.5, 0.4 * 0.5 / 0.35, 0.5 / 0.35);
    c = once(0.0, 0.5, 0.4 * 0.5 / 0.7, 0.5 / 0.7);
    assert_true(RT(b) > RT(a) * 1.1);
    assert_true(RT(c) > RT(b) * 1.05);
    assert_true(RS(c) > RS(b) && RS(b) > RS(a));
}

static void test_longer_step_gives_larger_position_radius(void **state)
{
    const double d[] = { 0.0, 0.2, 0.6, 1.0, 1.4, 1.9 };
    double prev = 0.0;
    size_t i;
    (void)state;
    for (i = 0; i < sizeof d / sizeof d[0]; i++) {
        double dt = d[i] > 0 ? d[i] / 0.35 : 1.0; /* constant 0.35 m/s */
        fgs_prediction p = once(0.0, d[i], 0.0, dt);
        assert_true(RS(p) > prev);
        assert_true(RS(p) > 0.0);
        prev = RS(p);
    }
}

/* The tables have distance rows L, M, H; VERY LOW uses row L one label
 * lower, VERY HIGH row H one label higher, both clamped to the output's
 * labels. At a velocity that is fully LOW (<= 0.1 m/s), comparing d = 0
 * (VL) with 0.4 (L) and 1.6 (VH) with 1.2 (H), cell by cell:
 *   drift, slippery, L.L = M: VL gives L (smaller)
 *   translational, rough, L.L = L: VL gives VL (smaller)
 *   translational, slippery, H.L = L: VH gives M (larger)
 *   drift, slippery, H.L = VH and vehicle H: already the top label (equal).
 * A plain copy of rows L and H would make every pair equal. */
static void test_five_distance_labels_extend_the_table_rows(void **state)
{
    fgs_prediction vl, l, h, vh;
    (void)state;
    vl = once(0.0, 0.0, 0.0, 1.0);
    l = once(0.0, 0.4, 0.0, 0.4 / 0.05);
    h = once(0.0, 1.2, 0.0, 1.2 / 0.05);
    vh = once(0.0, 1.6, 0.0, 1.6 / 0.05);
    assert_true(FGS_TO_DOUBLE(vl.drift_rad) < FGS_TO_DOUBLE(l.drift_rad) - 1e-3);
    assert_true(FGS_TO_DOUBLE(vh.translational_m) > FGS_TO_DOUBLE(h.translational_m) + 1e-3);
    assert_float_equal(FGS_TO_DOUBLE(vh.drift_rad), FGS_TO_DOUBLE(h.drift_rad), EPS);
    assert_float_equal(FGS_TO_DOUBLE(vh.vehicle_s_m), FGS_TO_DOUBLE(h.vehicle_s_m), EPS);
    vl = once(1.0, 0.0, 0.0, 1.0);
    l = once(1.0, 0.4, 0.0, 0.4 / 0.05);
    assert_true(FGS_TO_DOUBLE(vl.translational_m) < FGS_TO_DOUBLE(l.translational_m) - 1e-3);
}

/* Per-step radii are the sums the thesis gives. */
static void test_step_radii_are_sums_of_the_outputs(void **state)
{
    fgs_prediction p;
    (void)state;
    p = once(0.3, 0.7, 0.2, 2.0);
    assert_float_equal(RS(p), FGS_TO_DOUBLE(p.translational_m) + FGS_TO_DOUBLE(p.vehicle_s_m), EPS);
    assert_float_equal(RT(p),
                       FGS_TO_DOUBLE(p.drift_rad) + FGS_TO_DOUBLE(p.rotational_rad) +
                           FGS_TO_DOUBLE(p.vehicle_theta_rad),
                       EPS);
    assert_true(FGS_TO_DOUBLE(p.translational_m) > 0 && FGS_TO_DOUBLE(p.vehicle_s_m) > 0);
    assert_true(FGS_TO_DOUBLE(p.drift_rad) > 0 && FGS_TO_DOUBLE(p.rotational_rad) > 0);
}

/* r_t = r + r_{t-1} until reset; d grows with the motion; reset clears both. */
static void test_accumulation_grows_until_reset(void **state)
{
    fgs_prediction p, first;
    double sum_s = 0.0, sum_t = 0.0, prev_s = 0.0;
    int i;
    (void)state;
    init_default(0.0);
    first = step(0.5, 0.1, 1.5);
    p = first;
    for (i = 0; i < 4; i++) {
        if (i > 0) {
            p = step(0.5, 0.1, 1.5);
        }
        sum_s += RS(p);
        sum_t += RT(p);
        assert_float_equal(FGS_TO_DOUBLE(p.r_s_m), sum_s, EPS);
        assert_float_equal(FGS_TO_DOUBLE(p.r_theta_rad), sum_t, EPS);
        assert_true(FGS_TO_DOUBLE(p.r_s_m) > prev_s);
        prev_s = FGS_TO_DOUBLE(p.r_s_m);
    }
    assert_float_equal(FGS_TO_DOUBLE(pred.distance_m), 2.0, EPS);
    /* the distance input grew, so later steps add more than the first */
    assert_true(RS(p) > RS(first));

    fgs_predictor_reset(&pred);
    assert_float_equal(FGS_TO_DOUBLE(pred.distance_m), 0.0, EPS);
    assert_float_equal(FGS_TO_DOUBLE(pred.r_s_m), 0.0, EPS);
    assert_float_equal(FGS_TO_DOUBLE(pred.r_theta_rad), 0.0, EPS);
    p = step(0.5, 0.1, 1.5);
    assert_float_equal(FGS_TO_DOUBLE(p.r_s_m), RS(first), EPS);
    assert_float_equal(FGS_TO_DOUBLE(p.r_theta_rad), RT(first), EPS);
}

static void test_accumulated_radii_stop_at_the_caps(void **state)
{
    fgs_predictor_config cfg;
    fgs_prediction p;
    int i;
    (void)state;
    fgs_predictor_config_default(&cfg);
    cfg.r_s_max_m = FGS_R(0.3);
    cfg.r_theta_max_rad = FGS_DEG(20.0);
    init_with(&cfg);
    for (i = 0; i < 20; i++) {
        p = step(1.0, 0.3, 2.0);
    }
    assert_float_equal(FGS_TO_DOUBLE(p.r_s_m), 0.3, EPS);
    assert_float_equal(FGS_TO_DOUBLE(p.r_theta_rad), 20.0 * PI / 180.0, EPS);
    assert_true(RS(p) < 0.3); /* the step's own radius is not capped */
}

/* Eq. 3.13-3.14, r_theta in degrees: N = c_n 2 (2 r_s / res + 1)^2 r_theta. */
static double expected_samples(const fgs_predictor_config *cfg, const fgs_prediction *p)
{
    double cells = 2.0 * FGS_TO_DOUBLE(p->r_s_m) / FGS_TO_DOUBLE(cfg->resolution_m) + 1.0;
    double n = FGS_TO_DOUBLE(cfg->c_n) * 2.0 * cells * cells * FGS_TO_DOUBLE(p->r_theta_rad) * 180.0 / PI;
    n = floor(n + 0.5);
    if (n < cfg->min_samples) {
        n = cfg->min_samples;
    }
    if (n > cfg->max_samples) {
        n = cfg->max_samples;
    }
    return n;
}

static void test_sample_count_follows_eq_3_14_and_the_clamps(void **state)
{
    fgs_predictor_config cfg;
    fgs_prediction p;
    int i;
    bool saw_free = false, saw_max = false;
    (void)state;
    fgs_predictor_config_default(&cfg);
    cfg.c_n = FGS_R(0.05);
    cfg.min_samples = 10;
    cfg.max_samples = 256;
    init_with(&cfg);
    /* a stationary step: small radii; then growing accumulation */
    p = step(0.0, 0.0, 1.0);
    assert_float_equal((double)p.samples, expected_samples(&cfg, &p), 1.0);
    for (i = 0; i < 12; i++) {
        p = step(0.6, 0.2, 2.0);
        assert_float_equal((double)p.samples, expected_samples(&cfg, &p), 1.0);
        if (p.samples > cfg.min_samples && p.samples < cfg.max_samples) {
            saw_free = true;
        }
        saw_max = saw_max || p.samples == cfg.max_samples;
    }
    assert_true(saw_free);
    assert_true(saw_max);
    /* the minimum: a huge floor */
    cfg.min_samples = 200;
    init_with(&cfg);
    p = step(0.0, 0.0, 1.0);
    assert_int_equal(p.samples, 200);
}

static void test_samples_lie_in_the_region_and_the_first_is_the_center(void **state)
{
    static fgs_pose cloud[FGS_GA_MAX_POP];
    fgs_prediction p;
    fgs_pose c;
    fgs_rng rng;
    size_t n = 0, i;
    double rs, rt, far = 0.0, r2 = 0.0, max_dt = 0.0;
    (void)state;
    init_default(0.0);
    p = step(1.0, 0.2, 2.0);
    p.samples = FGS_GA_MAX_POP;
    c.x = FGS_R(3.0);
    c.y = FGS_R(-2.0);
    c.theta = FGS_R(3.1); /* near pi: headings must wrap */
    fgs_rng_seed(&rng, 7);
    assert_int_equal(fgs_predictor_sample(&p, &c, &rng, cloud, FGS_GA_MAX_POP, &n), FGS_OK);
    assert_int_equal(n, FGS_GA_MAX_POP);
    assert_memory_equal(&cloud[0], &c, sizeof c);
    rs = FGS_TO_DOUBLE(p.r_s_m);
    rt = FGS_TO_DOUBLE(p.r_theta_rad);
    for (i = 1; i < n; i++) {
        double dx = FGS_TO_DOUBLE(cloud[i].x - c.x), dy = FGS_TO_DOUBLE(cloud[i].y - c.y);
        double dth = remainder(FGS_TO_DOUBLE(cloud[i].theta) - 3.1, 2.0 * PI);
        double r = sqrt(dx * dx + dy * dy);
        assert_true(r <= rs + 1e-5);
        assert_true(fabs(dth) <= rt + 1e-5);
        assert_true(FGS_TO_DOUBLE(cloud[i].theta) <= PI + 1e-6 && FGS_TO_DOUBLE(cloud[i].theta) > -PI - EPS);
        far = r > far ? r : far;
        max_dt = fabs(dth) > max_dt ? fabs(dth) : max_dt;
        r2 += r * r;
    }
    /* spread over the whole region, uniform over the disc's area: E[r^2] = rs^2 / 2
     * (a uniform radius would give rs^2 / 3; the estimate's sd is ~0.02 rs^2) */
    assert_true(far > 0.9 * rs);
    assert_true(max_dt > 0.9 * rt);
    assert_float_equal(r2 / (double)(n - 1), rs * rs / 2.0, 0.07 * rs * rs);

    /* capacity bounds the count */
    p.samples = 50;
    assert_int_equal(fgs_predictor_sample(&p, &c, &rng, cloud, 20, &n), FGS_OK);
    assert_int_equal(n, 20);
    assert_int_equal(fgs_predictor_sample(&p, &c, &rng, cloud, FGS_GA_MAX_POP, &n), FGS_OK);
    assert_int_equal(n, 50);
}

static void test_sampling_is_deterministic_for_a_seed(void **state)
{
    static fgs_pose a[64], b[64], d[64];
    fgs_prediction p;
    fgs_pose c = { 0, 0, 0 };
    fgs_rng r1, r2, r3;
    size_t na = 0, nb = 0, nd = 0;
    (void)state;
    init_default(0.0);
    p = step(1.0, 0.2, 2.0);
    p.samples = 64;
    fgs_rng_seed(&r1, 42);
    fgs_rng_seed(&r2, 42);
    fgs_rng_seed(&r3, 43);
    assert_int_equal(fgs_predictor_sample(&p, &c, &r1, a, 64, &na), FGS_OK);
    assert_int_equal(fgs_predictor_sample(&p, &c, &r2, b, 64, &nb), FGS_OK);
    assert_int_equal(fgs_predictor_sample(&p, &c, &r3, d, 64, &nd), FGS_OK);
    assert_int_equal(na, nb);
    assert_memory_equal(a, b, sizeof a);
    assert_memory_not_equal(&a[1], &d[1], sizeof(fgs_pose) * 63);
}

static void test_bad_input_is_refused_and_changes_nothing(void **state)
{
    fgs_prediction out, before;
    fgs_pose m = { FGS_R(0.5), 0, 0 };
    fgs_pose c = { 0, 0, 0 };
    fgs_pose cloud[4];
    fgs_rng rng;
    size_t n = 77;
    fgs_predictor_config cfg;
    (void)state;
    init_default(0.0);
    before = step(0.5, 0.1, 1.0);
    memset(&out, 0xAB, sizeof out);
    assert_int_equal(fgs_predictor_step(&pred, &m, 0, &out), FGS_ERR_RANGE);
    assert_int_equal(fgs_predictor_step(&pred, &m, FGS_R(-1.0), &out), FGS_ERR_RANGE);
#if !FGS_FIXED /* no NaN in Q16.16 */
    assert_int_equal(fgs_predictor_step(&pred, &m, FGS_FROM_DOUBLE(NAN), &out), FGS_ERR_RANGE);
    m.x = FGS_FROM_DOUBLE(NAN);
    assert_int_equal(fgs_predictor_step(&pred, &m, FGS_ONE, &out), FGS_ERR_RANGE);
    m.x = FGS_R(0.5);
    m.theta = FGS_FROM_DOUBLE(INFINITY);
    assert_int_equal(fgs_predictor_step(&pred, &m, FGS_ONE, &out), FGS_ERR_RANGE);
    m.theta = 0;
#endif
    assert_int_equal(fgs_predictor_step(NULL, &m, FGS_ONE, &out), FGS_ERR_ARG);
    assert_int_equal(((const uint8_t *)&out)[0], 0xAB); /* out untouched */
    assert_float_equal(FGS_TO_DOUBLE(pred.r_s_m), FGS_TO_DOUBLE(before.r_s_m), EPS);
    assert_float_equal(FGS_TO_DOUBLE(pred.distance_m), 0.5, EPS);

    assert_int_equal(fgs_predictor_set_surface(&pred, FGS_R(1.5)), FGS_ERR_RANGE);
    assert_int_equal(fgs_predictor_set_surface(&pred, FGS_R(-0.1)), FGS_ERR_RANGE);
#if !FGS_FIXED
    assert_int_equal(fgs_predictor_set_surface(&pred, FGS_FROM_DOUBLE(NAN)), FGS_ERR_RANGE);
#endif
    assert_int_equal(fgs_predictor_set_surface(&pred, FGS_R(0.7)), FGS_OK);

    fgs_rng_seed(&rng, 1);
#if !FGS_FIXED
    before.r_s_m = FGS_FROM_DOUBLE(NAN);
    assert_int_equal(fgs_predictor_sample(&before, &c, &rng, cloud, 4, &n), FGS_ERR_RANGE);
#endif
    before.r_s_m = FGS_R(-0.1);
    assert_int_equal(fgs_predictor_sample(&before, &c, &rng, cloud, 4, &n), FGS_ERR_RANGE);
    before.r_s_m = FGS_R(0.1);
    assert_int_equal(fgs_predictor_sample(&before, &c, &rng, cloud, 0, &n), FGS_ERR_SIZE);
    assert_int_equal(n, 77);

    fgs_predictor_config_default(&cfg);
    cfg.max_samples = FGS_GA_MAX_POP + 1;
    assert_int_equal(fgs_predictor_init(&pred, &cfg), FGS_ERR_ARG);
    fgs_predictor_config_default(&cfg);
    cfg.min_samples = 0;
    assert_int_equal(fgs_predictor_init(&pred, &cfg), FGS_ERR_ARG);
    fgs_predictor_config_default(&cfg);
    cfg.c_n = 0;
    assert_int_equal(fgs_predictor_init(&pred, &cfg), FGS_ERR_ARG);
    fgs_predictor_config_default(&cfg);
    cfg.resolution_m = 0;
    assert_int_equal(fgs_predictor_init(&pred, &cfg), FGS_ERR_ARG);
}

/* Speeds beyond the universes are clamped: a 1 m step in 1 ms counts as
 * top speed, not as garbage. */
static void test_velocities_beyond_the_universe_are_clamped(void **state)
{
    fgs_prediction a, b;
    (void)state;
    a = once(0.0, 1.0, 0.5, 0.001);
    b = once(0.0, 1.0, 0.5, 1.0 / 0.7);
    assert_float_equal(RS(a), RS(b), EPS);
    assert_float_equal(RT(a), RT(b), EPS);
}

/* ---- the thesis' rule tables, cell by cell ------------------------------
 * Tables 3.1-3.3 as ../shared/reference/thesis.txt prints them: per surface
 * (slippery, rough) the nine cells in the thesis' column order L.L, L.M,
 * L.H, M.L, ..., H.H (first input, second input). Tables 3.1 and 3.3: first
 * traveled distance, then linear velocity; table 3.2: linear velocity, then
 * angular velocity. Tables 3.4 and 3.5: distance L, M, H gives L, M, H.
 * Written from the thesis text, not from src/predictor.c: a changed cell
 * there fails here (the fuzzylite cross-check reads one exported file on
 * both sides and cannot see it). */
static const char *const thesis_drift[2][9] = {
    { "M", "L", "L", "H", "H", "M", "VH", "VH", "H" },
    { "L", "L", "VL", "H", "M", "L", "VH", "H", "H" },
};
static const char *const thesis_rot[2][9] = {
    { "VL", "L", "M", "L", "M", "H", "L", "M", "VH" },
    { "L", "M", "H", "M", "M", "VH", "M", "H", "VH" },
};
static const char *const thesis_trans[2][9] = {
    { "VL", "L", "M", "L", "M", "M", "L", "H", "VH" },
    { "L", "M", "M", "L", "M", "H", "M", "H", "VH" },
};
static const char *const thesis_vehicle[3] = { "L", "M", "H" };

/* Label of the thesis -> index among labels (VL L M H VH, or L M H). */
static int label_index(const char *label, int labels)
{
    static const char *const five[] = { "VL", "L", "M", "H", "VH" };
    int i;
    for (i = 0; i < 5; i++) {
        if (strcmp(label, five[i]) == 0) return labels == 5 ? i : i - 1;
    }
    fail_msg("unknown label %s", label);
    return -1;
}

static const char *const term_names5[] = { "very_low", "low", "medium", "high", "very_high" };
static const char *const term_names3[] = { "low", "medium", "high" };

static uint8_t var_of(const fgs_fuzzy *f, const char *name)
{
    uint8_t v;
    assert_int_equal(fgs_fuzzy_find_var(f, name, &v), FGS_OK);
    return v;
}

/* The engine's term index of label i of a variable with `labels` labels. */
static int8_t term_of(const fgs_fuzzy *f, uint8_t var, int i, int labels)
{
    uint8_t t;
    assert_true(i >= 0 && i < labels);
    assert_int_equal(fgs_fuzzy_find_term(f, var, labels == 5 ? term_names5[i] : term_names3[i], &t), FGS_OK);
    return (int8_t)t;
}

/* The thesis' rows are distance L, M, H; the five-label distance extends
 * them (src/predictor.c, docs/predictor.md): VERY LOW is row L one label
 * lower, VERY HIGH row H one label higher, clamped to the output's labels. */
static int expected_label(const char *const row3[3], int d, int labels)
{
    int row = d == 0 ? 0 : (d == 4 ? 2 : d - 1), k = label_index(row3[row], labels);
    if (d == 0 && k > 0) k--;
    if (d == 4 && k + 1 < labels) k++;
    return k;
}

/* What the model's rules say for output `out` under the given antecedents
 * (-1: absent); exactly one rule may match. */
static int8_t rule_term(const fgs_fuzzy *f, uint8_t out, const int8_t ante[FGS_FUZZY_MAX_VARS])
{
    int found = 0;
    int8_t term = -1;
    uint16_t r;
    uint8_t v;
    for (r = 0; r < f->rule_count; r++) {
        const fgs_fuzzy_rule *rule = &f->rules[r];
        bool same = rule->output == out;
        for (v = 0; same && v < f->var_count; v++) {
            same = rule->antecedent[v] == ante[v];
        }
        if (same) {
            found++;
            term = (int8_t)rule->output_term;
        }
    }
    assert_int_equal(found, 1);
    return term;
}

/* Every rule of the predictor's engine against the thesis tables: 2 x 5 x 3
 * drift and translational rules, 2 x 3 x 3 rotational, 5 + 5 vehicle-specific,
 * and no other. */
static void test_rule_tables_are_the_thesis_tables_cell_by_cell(void **state)
{
    const fgs_fuzzy *f;
    uint8_t v_in, w_in, s_in, d_in, drift, trans, rot, veh_t, veh_s, v;
    int8_t ante[FGS_FUZZY_MAX_VARS];
    int s, d, x, y;
    (void)state;
    init_default(0.0);
    f = &pred.engine;
    v_in = var_of(f, "lin_velocity");
    w_in = var_of(f, "ang_velocity");
    s_in = var_of(f, "surface");
    d_in = var_of(f, "distance");
    drift = var_of(f, "drift");
    trans = var_of(f, "trans_error");
    rot = var_of(f, "rot_error");
    veh_t = var_of(f, "vehicle_theta");
    veh_s = var_of(f, "vehicle_pos");
    assert_int_equal(f->rule_count, 2 * 5 * 3 * 2 + 2 * 3 * 3 + 5 * 2);
    for (v = 0; v < FGS_FUZZY_MAX_VARS; v++) ante[v] = -1;
    for (s = 0; s < 2; s++) {
        uint8_t surface_term;
        assert_int_equal(fgs_fuzzy_find_term(f, s_in, s == 0 ? "slippery" : "rough", &surface_term), FGS_OK);
        ante[s_in] = (int8_t)surface_term;
        /* tables 3.1 and 3.3: distance x linear velocity */
        for (d = 0; d < 5; d++) {
            for (x = 0; x < 3; x++) {
                const char *drift_row[3], *trans_row[3];
                int k;
                for (k = 0; k < 3; k++) {
                    drift_row[k] = thesis_drift[s][3 * k + x];
                    trans_row[k] = thesis_trans[s][3 * k + x];
                }
                ante[d_in] = term_of(f, d_in, d, 5);
                ante[v_in] = term_of(f, v_in, x, 3);
                assert_int_equal(rule_term(f, drift, ante), term_of(f, drift, expected_label(drift_row, d, 5), 5));
                assert_int_equal(rule_term(f, trans, ante), term_of(f, trans, expected_label(trans_row, d, 5), 5));
            }
        }
        ante[d_in] = -1;
        /* table 3.2: linear velocity x angular velocity */
        for (x = 0; x < 3; x++) {
            for (y = 0; y < 3; y++) {
                ante[v_in] = term_of(f, v_in, x, 3);
                ante[w_in] = term_of(f, w_in, y, 3);
                assert_int_equal(rule_term(f, rot, ante),
                                 term_of(f, rot, label_index(thesis_rot[s][3 * x + y], 5), 5));
            }
        }
        ante[v_in] = ante[w_in] = -1;
    }
    /* tables 3.4 and 3.5: the distance alone */
    ante[s_in] = -1;
    for (d = 0; d < 5; d++) {
        ante[d_in] = term_of(f, d_in, d, 5);
        assert_int_equal(rule_term(f, veh_t, ante), term_of(f, veh_t, expected_label(thesis_vehicle, d, 3), 3));
        assert_int_equal(rule_term(f, veh_s, ante), term_of(f, veh_s, expected_label(thesis_vehicle, d, 3), 3));
    }
}

/* An input value where term t is fully true and every other term of the
 * variable false (checked): a triangle's peak, a shoulder's open end. */
static fgs_real crisp(const fgs_fuzzy *f, uint8_t var, int8_t t)
{
    const fgs_fuzzy_var *vr = &f->vars[var];
    const fgs_fuzzy_term *term = &vr->terms[t];
    fgs_real x = term->shape == FGS_FUZZY_SHOULDER_LEFT ? vr->min
                 : term->shape == FGS_FUZZY_SHOULDER_RIGHT ? vr->max : term->params[1];
    uint8_t k;
    for (k = 0; k < vr->term_count; k++) {
        assert_float_equal(FGS_TO_DOUBLE(fgs_fuzzy_membership(&vr->terms[k], x)), k == (uint8_t)t ? 1.0 : 0.0, 1e-4);
    }
    return x;
}

/* The output term whose own centroid (over the universe) lies nearest v. */
static int8_t nearest_term(const fgs_fuzzy *f, uint8_t out, fgs_real v)
{
    const fgs_fuzzy_var *vr = &f->vars[out];
    double lo = FGS_TO_DOUBLE(vr->min), hi = FGS_TO_DOUBLE(vr->max), best = 1e9;
    int8_t pick = -1;
    uint8_t k;
    for (k = 0; k < vr->term_count; k++) {
        double num = 0, den = 0, c;
        int i;
        for (i = 0; i < 2000; i++) {
            double x = lo + (i + 0.5) * (hi - lo) / 2000, m;
            m = FGS_TO_DOUBLE(fgs_fuzzy_membership(&vr->terms[k], FGS_FROM_DOUBLE(x)));
            num += m * x;
            den += m;
        }
        c = num / den;
        if (fabs(c - FGS_TO_DOUBLE(v)) < best) {
            best = fabs(c - FGS_TO_DOUBLE(v));
            pick = (int8_t)k;
        }
    }
    return pick;
}

/* What the engine outputs at crisp inputs: one rule fires per output, so
 * the defuzzified value lies at the thesis' label, for every cell. */
static void test_engine_outputs_the_thesis_label_at_crisp_inputs(void **state)
{
    fgs_fuzzy *f;
    uint8_t v_in, w_in, s_in, d_in, drift, trans, rot, veh_t, veh_s;
    int s, d, x, y;
    (void)state;
    init_default(0.0);
    f = &pred.engine;
    v_in = var_of(f, "lin_velocity");
    w_in = var_of(f, "ang_velocity");
    s_in = var_of(f, "surface");
    d_in = var_of(f, "distance");
    drift = var_of(f, "drift");
    trans = var_of(f, "trans_error");
    rot = var_of(f, "rot_error");
    veh_t = var_of(f, "vehicle_theta");
    veh_s = var_of(f, "vehicle_pos");
    for (s = 0; s < 2; s++) {
        uint8_t st;
        assert_int_equal(fgs_fuzzy_find_term(f, s_in, s == 0 ? "slippery" : "rough", &st), FGS_OK);
        for (d = 0; d < 5; d++) {
            for (x = 0; x < 3; x++) {
                for (y = 0; y < 3; y++) {
                    const char *drift_row[3], *trans_row[3];
                    fgs_real out;
                    int k;
                    for (k = 0; k < 3; k++) {
                        drift_row[k] = thesis_drift[s][3 * k + x];
                        trans_row[k] = thesis_trans[s][3 * k + x];
                    }
                    assert_int_equal(fgs_fuzzy_set_input(f, s_in, crisp(f, s_in, (int8_t)st)), FGS_OK);
                    assert_int_equal(fgs_fuzzy_set_input(f, d_in, crisp(f, d_in, term_of(f, d_in, d, 5))), FGS_OK);
                    assert_int_equal(fgs_fuzzy_set_input(f, v_in, crisp(f, v_in, term_of(f, v_in, x, 3))), FGS_OK);
                    assert_int_equal(fgs_fuzzy_set_input(f, w_in, crisp(f, w_in, term_of(f, w_in, y, 3))), FGS_OK);
                    fgs_fuzzy_process(f);
                    assert_int_equal(fgs_fuzzy_output(f, drift, &out, NULL), FGS_OK);
                    assert_int_equal(nearest_term(f, drift, out), term_of(f, drift, expected_label(drift_row, d, 5), 5));
                    assert_int_equal(fgs_fuzzy_output(f, trans, &out, NULL), FGS_OK);
                    assert_int_equal(nearest_term(f, trans, out), term_of(f, trans, expected_label(trans_row, d, 5), 5));
                    assert_int_equal(fgs_fuzzy_output(f, rot, &out, NULL), FGS_OK);
                    assert_int_equal(nearest_term(f, rot, out), term_of(f, rot, label_index(thesis_rot[s][3 * x + y], 5), 5));
                    assert_int_equal(fgs_fuzzy_output(f, veh_t, &out, NULL), FGS_OK);
                    assert_int_equal(nearest_term(f, veh_t, out), term_of(f, veh_t, expected_label(thesis_vehicle, d, 3), 3));
                    assert_int_equal(fgs_fuzzy_output(f, veh_s, &out, NULL), FGS_OK);
                    assert_int_equal(nearest_term(f, veh_s, out), term_of(f, veh_s, expected_label(thesis_vehicle, d, 3), 3));
                }
            }
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config_default_is_valid_and_within_the_ga_budget),
        cmocka_unit_test(test_rough_surface_gives_larger_radii),
        cmocka_unit_test(test_faster_motion_gives_larger_radii),
        cmocka_unit_test(test_longer_step_gives_larger_position_radius),
        cmocka_unit_test(test_five_distance_labels_extend_the_table_rows),
        cmocka_unit_test(test_step_radii_are_sums_of_the_outputs),
        cmocka_unit_test(test_accumulation_grows_until_reset),
        cmocka_unit_test(test_accumulated_radii_stop_at_the_caps),
        cmocka_unit_test(test_sample_count_follows_eq_3_14_and_the_clamps),
        cmocka_unit_test(test_samples_lie_in_the_region_and_the_first_is_the_center),
        cmocka_unit_test(test_sampling_is_deterministic_for_a_seed),
        cmocka_unit_test(test_bad_input_is_refused_and_changes_nothing),
        cmocka_unit_test(test_velocities_beyond_the_universe_are_clamped),
        cmocka_unit_test(test_rule_tables_are_the_thesis_tables_cell_by_cell),
        cmocka_unit_test(test_engine_outputs_the_thesis_label_at_crisp_inputs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

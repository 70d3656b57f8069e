/* Result text, pose algebra, scalar math, random numbers, scans. */
#include "fgslam/common.h"

#if !FGS_FIXED && FGS_LIBM
#include <math.h>
#endif

const char *fgs_strerror(fgs_result r)
{
    switch (r) {
    case FGS_OK: return "ok";
    case FGS_ERR_ARG: return "invalid argument";
    case FGS_ERR_FULL: return "capacity exhausted";
    case FGS_ERR_RANGE: return "value out of range";
    case FGS_ERR_SIZE: return "buffer too small";
    case FGS_ERR_CRC: return "checksum mismatch";
    case FGS_ERR_PROTO: return "malformed input";
    case FGS_ERR_TRUNC: return "truncated input";
    case FGS_ERR_IO: return "I/O error";
    case FGS_ERR_TIMEOUT: return "timeout";
    case FGS_ERR_STATE: return "invalid state";
    case FGS_ERR_UNSUPPORTED: return "unsupported";
    }
    return "unknown error";
}

/* ---- scalar math ---------------------------------------------------------- */
#if FGS_FIXED
/* sin(k pi / 512), k = 0..256, Q16.16 (a quarter wave). */
static const int32_t sin_table[257] = {
    0, 402, 804, 1206, 1608, 2010, 2412, 2814, 3216, 3617,
    4019, 4420, 4821, 5222, 5623, 6023, 6424, 6824, 7224, 7623,
    8022, 8421, 8820, 9218, 9616, 10014, 10411, 10808, 11204, 11600,
    11996, 12391, 12785, 13180, 13573, 13966, 14359, 14751, 15143, 15534,
    15924, 16314, 16703, 17091, 17479, 17867, 18253, 18639, 19024, 19409,
    19792, 20175, 20557, 20939, 21320, 21699, 22078, 22457, 22834, 23210,
    23586, 23961, 24335, 24708, 25080, 25451, 25821, 26190, 26558, 26925,
    27291, 27656, 28020, 28383, 28745, 29106, 29466, 29824, 30182, 30538,
    30893, 31248, 31600, 31952, 32303, 32652, 33000, 33347, 33692, 34037,
    34380, 34721, 35062, 35401, 35738, 36075, 36410, 36744, 37076, 37407,
    37736, 38064, 38391, 38716, 39040, 39362, 39683, 40002, 40320, 40636,
    40951, 41264, 41576, 41886, 42194, 42501, 42806, 43110, 43412, 43713,
    44011, 44308, 44604, 44898, 45190, 45480, 45769, 46056, 46341, 46624,
    46906, 47186, 47464, 47741, 48015, 48288, 48559, 48828, 49095, 49361,
    49624, 49886, 50146, 50404, 50660, 50914, 51166, 51417, 51665, 51911,
    52156, 52398, 52639, 52878, 53114, 53349, 53581, 53812, 54040, 54267,
    54491, 54714, 54934, 55152, 55368, 55582, 55794, 56004, 56212, 56418,
    56621, 56823, 57022, 57219, 57414, 57607, 57798, 57986, 58172, 58356,
    58538, 58718, 58896, 59071, 59244, 59415, 59583, 59750, 59914, 60075,
    60235, 60392, 60547, 60700, 60851, 60999, 61145, 61288, 61429, 61568,
    61705, 61839, 61971, 62101, 62228, 62353, 62476, 62596, 62714, 62830,
    62943, 63054, 63162, 63268, 63372, 63473, 63572, 63668, 63763, 63854,
    63944, 64031, 64115, 64197, 64277, 64354, 64429, 64501, 64571, 64639,
    64704, 64766, 64827, 64884, 64940, 64993, 65043, 65091, 65137, 65180,
    65220, 65259, 65294, 65328, 65358, 65387, 65413, 65436, 65457, 65476,
    65492, 65505, 65516, 65525, 65531, 65535, 65536,
};

/* atan(k / 256), k = 0..256, Q16.16 radians. */
static const int32_t atan_table[257] = {
    0, 256, 512, 768, 1024, 1280, 1536, 1792, 2047, 2303,
    2559, 2814, 3070, 3325, 3580, 3836, 4091, 4346, 4600, 4855,
    5110, 5364, 5618, 5872, 6126, 6380, 6633, 6887, 7140, 7392,
    7645, 7898, 8150, 8402, 8653, 8905, 9156, 9407, 9657, 9908,
    10158, 10408, 10657, 10906, 11155, 11403, 11652, 11899, 12147, 12394,
    12641, 12887, 13133, 13379, 13624, 13869, 14114, 14358, 14601, 14845,
    15088, 15330, 15572, 15814, 16055, 16296, 16536, 16776, 17015, 17254,
    17492, 17730, 17968, 18205, 18441, 18677, 18913, 19148, 19382, 19616,
    19850, 20083, 20315, 20547, 20779, 21009, 21240, 21469, 21699, 21927,
    22156, 22383, 22610, 22836, 23062, 23288, 23512, 23737, 23960, 24183,
    24406, 24627, 24849, 25069, 25289, 25509, 25727, 25946, 26163, 26380,
    26597, 26813, 27028, 27242, 27456, 27670, 27882, 28094, 28306, 28517,
    28727, 28936, 29145, 29354, 29561, 29768, 29975, 30180, 30386, 30590,
    30794, 30997, 31200, 31402, 31603, 31803, 32003, 32203, 32401, 32600,
    32797, 32994, 33190, 33385, 33580, 33774, 33968, 34160, 34353, 34544,
    34735, 34925, 35115, 35304, 35492, 35680, 35867, 36053, 36239, 36424,
    36608, 36792, 36975, 37158, 37340, 37521, 37701, 37881, 38060, 38239,
    38417, 38594, 38771, 38947, 39123, 39297, 39472, 39645, 39818, 39990,
    40162, 40333, 40503, 40673, 40842, 41010, 41178, 41346, 41512, 41678,
    41844, 42008, 42172, 42336, 42499, 42661, 42823, 42984, 43145, 43304,
    43464, 43622, 43780, 43938, 44095, 44251, 44407, 44562, 44716, 44870,
    45024, 45176, 45328, 45480, 45631, 45781, 45931, 46080, 46229, 46377,
    46525, 46672, 46818, 46964, 47109, 47254, 47398, 47542, 47685, 47827,
    47969, 48111, 48251, 48392, 48531, 48671, 48809, 48947, 49085, 49222,
    49359, 49495, 49630, 49765, 49899, 50033, 50167, 50299, 50432, 50563,
    50695, 50826, 50956, 51086, 51215, 51344, 51472,
};

/* Q16.16 radians -> Q0.32 turns: a * 2^32 / (2 pi) / 2^16, wrapping. */
static uint32_t turns(fgs_real a)
{
    return (uint32_t)(((int64_t)a * 683565276) >> 16);
}

/* Sine of q in [0, 2^30] (a quarter turn): 8 bits index, 16 bits between. */
static fgs_real sin_quarter(uint32_t q)
{
    uint32_t i = q >> 22;
    int32_t frac = (int32_t)((q >> 6) & 0xFFFFu);
    if (i >= 256u) {
        return sin_table[256];
    }
    return sin_table[i] + (((sin_table[i + 1] - sin_table[i]) * frac + 32768) >> 16);
}

static fgs_real sin_turns(uint32_t t)
{
    uint32_t q = t & 0x3FFFFFFFu;
    switch (t >> 30) {
    case 0: return sin_quarter(q);
    case 1: return sin_quarter(0x40000000u - q);
    case 2: return -sin_quarter(q);
    default: return -sin_quarter(0x40000000u - q);
    }
}

fgs_real fgs_sin(fgs_real a) { return sin_turns(turns(a)); }
fgs_real fgs_cos(fgs_real a) { return sin_turns(turns(a) + 0x40000000u); }

/* atan of t in [0, 1] as Q8.24 (exact quotient bits beyond Q16). */
static fgs_real atan_unit(uint32_t t24)
{
    uint32_t i = t24 >> 16;
    int32_t frac = (int32_t)(t24 & 0xFFFFu);
    if (i >= 256u) {
        return atan_table[256];
    }
    return atan_table[i] + (((atan_table[i + 1] - atan_table[i]) * frac + 32768) >> 16);
}

fgs_real fgs_atan2(fgs_real y, fgs_real x)
{
    /* magnitudes as uint32: |INT32_MIN| fits */
    uint32_t ax = x < 0 ? 0u - (uint32_t)x : (uint32_t)x;
    uint32_t ay = y < 0 ? 0u - (uint32_t)y : (uint32_t)y;
    fgs_real r;
    if (ax == 0 && ay == 0) {
        return 0;
    }
    if (ay <= ax) {
        r = atan_unit((uint32_t)(((uint64_t)ay << 24) / ax));
    } else {
        r = FGS_R(1.5707963267949) - atan_unit((uint32_t)(((uint64_t)ax << 24) / ay));
    }
    if (x < 0) {
        r = FGS_PI - r;
    }
    return y < 0 ? -r : r;
}

/* floor(sqrt(v)) rounded to nearest, bit by bit: no division, no float. */
static uint32_t isqrt64(uint64_t v)
{
    uint64_t res = 0, bit = (uint64_t)1 << 62;
    while (bit > v) {
        bit >>= 2;
    }
    while (bit != 0) {
        if (v >= res + bit) {
            v -= res + bit;
            res = (res >> 1) + bit;
        } else {
            res >>= 1;
        }
        bit >>= 2;
    }
    if (v > res && res < 0xFFFFFFFFu) {
        res++; /* remainder past res: (res + 1/2)^2 < v */
    }
    return (uint32_t)res;
}

fgs_real fgs_sqrt(fgs_real a)
{
    /* sqrt(a / 2^16) * 2^16 = sqrt(a * 2^16) */
    return a > 0 ? (fgs_real)isqrt64((uint64_t)a << 16) : 0;
}

fgs_real fgs_floor(fgs_real a) { return FGS_I(a >> 16); }

fgs_real fgs_abs(fgs_real a) { return a < 0 ? (a == INT32_MIN ? FGS_REAL_MAX : -a) : a; }

fgs_real fgs_hypot(fgs_real x, fgs_real y)
{
    /* Q32.32 squares: each < 2^62, the sum fits uint64 */
    uint64_t s = (uint64_t)((int64_t)x * x) + (uint64_t)((int64_t)y * y);
    uint32_t r = isqrt64(s);
    return r > (uint32_t)INT32_MAX ? FGS_REAL_MAX : (fgs_real)r;
}

bool fgs_is_bad(fgs_real a) { return a == FGS_REAL_BAD; }

fgs_real fgs_seconds_from_ms(int64_t ms)
{
    if (ms > (int64_t)32767 * 1000) {
        return FGS_REAL_MAX;
    }
    if (ms < -(int64_t)32767 * 1000) {
        return FGS_REAL_MIN;
    }
    return (fgs_real)((ms * 65536) / 1000);
}

fgs_real fgs_angle_wrap(fgs_real a)
{
    /* (a + pi) mod 2 pi in 64 bits: no overflow near the Q16.16 limits */
    int64_t t = ((int64_t)a + FGS_PI) % FGS_TWO_PI;
    fgs_real r;
    if (t < 0) {
        t += FGS_TWO_PI;
    }
    r = (fgs_real)t - FGS_PI; /* [-pi, pi) */
    return r == -FGS_PI ? FGS_PI : r;
}

#elif FGS_LIBM /* float, hosted: the C library's (correctly rounded) functions */
fgs_real fgs_sin(fgs_real a) { return sinf(a); }
fgs_real fgs_cos(fgs_real a) { return cosf(a); }
fgs_real fgs_atan2(fgs_real y, fgs_real x) { return atan2f(y, x); }
fgs_real fgs_sqrt(fgs_real a) { return a > 0.0f ? sqrtf(a) : 0.0f; }
fgs_real fgs_floor(fgs_real a) { return floorf(a); }
fgs_real fgs_hypot(fgs_real x, fgs_real y) { return sqrtf(x * x + y * y); }
#else /* float, no libm */

/* pi/2 in three parts (Cody-Waite): the first two have 8 and 12
 * significant bits, so n * PIO2_1 and n * PIO2_2 are exact for n < 4096. */
#define PIO2_1 FGS_R(1.5703125)
#define PIO2_2 FGS_R(4.838705062866211e-4)
#define PIO2_3 FGS_R(-4.371139006309477e-8)
#define REDUCE_MAX FGS_R(6000.0) /* |a| below: n < 4096 */

/* Taylor series on |r| <= pi/4: truncation below 2e-9. */
static fgs_real sin_poly(fgs_real r)
{
    fgs_real r2 = r * r;
    return r + r * r2 * (FGS_R(-1.0 / 6.0) + r2 * (FGS_R(1.0 / 120.0) + r2 * (FGS_R(-1.0 / 5040.0) +
                                                                          r2 * FGS_R(1.0 / 362880.0))));
}

static fgs_real cos_poly(fgs_real r)
{
    fgs_real r2 = r * r;
    return FGS_ONE + r2 * (FGS_R(-0.5) + r2 * (FGS_R(1.0 / 24.0) + r2 * (FGS_R(-1.0 / 720.0) +
           r2 * (FGS_R(1.0 / 40320.0) + r2 * FGS_R(-1.0 / 3628800.0)))));
}

/* a = n pi/2 + r, |r| <= pi/4; returns n mod 4. Past REDUCE_MAX the angle
 * is wrapped first, which costs what float has left at that size. */
static unsigned reduce(fgs_real a, fgs_real *r)
{
    int32_t n;
    fgs_real fn;
    if (!(a < REDUCE_MAX && a > -REDUCE_MAX)) {
        a = fgs_angle_wrap(a); /* NaN and inf give 0 */
    }
    n = (int32_t)(a * FGS_R(0.636619772367581) + (a >= 0 ? FGS_R(0.5) : FGS_R(-0.5)));
    fn = FGS_I(n);
    *r = ((a - fn * PIO2_1) - fn * PIO2_2) - fn * PIO2_3;
    return (unsigned)n & 3u;
}

fgs_real fgs_sin(fgs_real a)
{
    fgs_real r;
    switch (reduce(a, &r)) {
    case 0: return sin_poly(r);
    case 1: return cos_poly(r);
    case 2: return -sin_poly(r);
    default: return -cos_poly(r);
    }
}

fgs_real fgs_cos(fgs_real a)
{
    fgs_real r;
    switch (reduce(a, &r)) {
    case 0: return cos_poly(r);
    case 1: return -sin_poly(r);
    case 2: return -cos_poly(r);
    default: return sin_poly(r);
    }
}

/* atan(t), 0 <= t <= 1: beyond tan(pi/12) shift by pi/6, then the series
 * to u^9 (|u| <= 0.268: truncation below 5e-8). */
static fgs_real atan_unit(fgs_real t)
{
    fgs_real base = 0, u = t, u2;
    if (t > FGS_R(0.267949192431123)) {
        u = (t * FGS_R(1.73205080756888) - FGS_ONE) / (t + FGS_R(1.73205080756888));
        base = FGS_R(0.523598775598299);
    }
    u2 = u * u;
    return base + u * (FGS_ONE + u2 * (FGS_R(-1.0 / 3.0) + u2 * (FGS_R(1.0 / 5.0) +
                       u2 * (FGS_R(-1.0 / 7.0) + u2 * FGS_R(1.0 / 9.0)))));
}

fgs_real fgs_atan2(fgs_real y, fgs_real x)
{
    fgs_real ax = fgs_abs(x), ay = fgs_abs(y), r;
    if (fgs_is_bad(x) || fgs_is_bad(y) || (ax == 0 && ay == 0)) {
        return 0;
    }
    r = ay <= ax ? atan_unit(ay / ax) : FGS_R(1.5707963267949) - atan_unit(ax / ay);
    if (x < 0) {
        r = FGS_PI - r;
    }
    return y < 0 ? -r : r;
}

fgs_real fgs_sqrt(fgs_real a)
{
    union { fgs_real f; uint32_t u; } v;
    fgs_real g;
    int i;
    if (!(a > 0) || fgs_is_bad(a)) {
        return a > 0 ? a : 0; /* +inf stays; NaN and <= 0 give 0 */
    }
    /* halved exponent as the first guess (within 4 %), then Newton */
    v.f = a;
    v.u = (v.u >> 1) + 0x1FBD1DF5u;
    g = v.f;
    for (i = 0; i < 3; i++) {
        g = FGS_R(0.5) * (g + a / g);
    }
    return g;
}

fgs_real fgs_floor(fgs_real a)
{
    fgs_real t;
    if (!(a > FGS_R(-8388608.0) && a < FGS_R(8388608.0))) {
        return a; /* integral already (or NaN / inf) */
    }
    t = (fgs_real)(int32_t)a;
    return t > a ? t - FGS_ONE : t;
}

fgs_real fgs_hypot(fgs_real x, fgs_real y) { return fgs_sqrt(x * x + y * y); }
#endif

#if !FGS_FIXED /* float, with or without libm */
fgs_real fgs_abs(fgs_real a) { return a < 0 ? -a : a; }
bool fgs_is_bad(fgs_real a) { return !(a == a) || a > FGS_REAL_MAX || a < FGS_REAL_MIN; }

fgs_real fgs_seconds_from_ms(int64_t ms)
{
    /* via int32 (past 24 days the step is absurd anyway): an int64 -> float
     * conversion is a library call on 32-bit targets */
    int32_t m = ms > INT32_MAX ? INT32_MAX : (ms < -INT32_MAX ? -INT32_MAX : (int32_t)ms);
    return (fgs_real)m / FGS_R(1000.0);
}

fgs_real fgs_angle_wrap(fgs_real a)
{
    if (fgs_is_bad(a)) {
        return 0;
    }
    if (a > FGS_PI || a <= -FGS_PI) {
        /* one division instead of a loop: absurd inputs stay O(1) */
        fgs_real turns = fgs_floor(FGS_DIV(a + FGS_PI, FGS_TWO_PI));
        a -= FGS_MUL(turns, FGS_TWO_PI);
        if (a <= -FGS_PI) {
            a += FGS_TWO_PI;
        } else if (a > FGS_PI) {
            a -= FGS_TWO_PI;
        }
    }
    return a;
}
#endif

fgs_real fgs_ratio(int32_t num, int32_t den)
{
    if (den == 0) {
        return num > 0 ? FGS_REAL_MAX : (num < 0 ? FGS_REAL_MIN : 0);
    }
#if FGS_FIXED
    return fgs_sat64(((int64_t)num * 65536) / den);
#else
    return (fgs_real)num / (fgs_real)den;
#endif
}

void fgs_pose_compose(const fgs_pose *a, const fgs_pose *b, fgs_pose *out)
{
    fgs_real c = fgs_cos(a->theta), s = fgs_sin(a->theta);
    fgs_pose r;
    /* |c|, |s| <= 1: only the sums can leave the range (float: the plain
     * operations, in the order they always had) */
    r.x = fgs_sub_sat(fgs_add_sat(a->x, FGS_MUL(c, b->x)), FGS_MUL(s, b->y));
    r.y = fgs_add_sat(fgs_add_sat(a->y, FGS_MUL(s, b->x)), FGS_MUL(c, b->y));
    r.theta = fgs_angle_wrap(fgs_add_sat(a->theta, b->theta));
    *out = r;
}

void fgs_pose_between(const fgs_pose *a, const fgs_pose *b, fgs_pose *out)
{
    fgs_real c = fgs_cos(a->theta), s = fgs_sin(a->theta);
    fgs_real dx = fgs_sub_sat(b->x, a->x), dy = fgs_sub_sat(b->y, a->y);
    fgs_pose r;
    r.x = fgs_add_sat(FGS_MUL(c, dx), FGS_MUL(s, dy));
    r.y = fgs_sub_sat(FGS_MUL(c, dy), FGS_MUL(s, dx));
    r.theta = fgs_angle_wrap(fgs_sub_sat(b->theta, a->theta));
    *out = r;
}

/* ---- random numbers: xoshiro128** (Blackman and Vigna) ------------------ */
static uint32_t rotl32(uint32_t x, int k) { return (x << k) | (x >> (32 - k)); }

void fgs_rng_seed(fgs_rng *rng, uint32_t seed)
{
    /* splitmix32 spreads any seed, including 0, over the four words */
    uint32_t z = seed;
    int i;
    for (i = 0; i < 4; i++) {
        z += 0x9E3779B9u;
        uint32_t t = z;
        t = (t ^ (t >> 16)) * 0x85EBCA6Bu;
        t = (t ^ (t >> 13)) * 0xC2B2AE35u;
        rng->s[i] = t ^ (t >> 16);
    }
    if ((rng->s[0] | rng->s[1] | rng->s[2] | rng->s[3]) == 0) {
        rng->s[0] = 1;
    }
}

uint32_t fgs_rng_next(fgs_rng *rng)
{
    uint32_t *s = rng->s;
    uint32_t result = rotl32(s[1] * 5u, 7) * 9u;
    uint32_t t = s[1] << 9;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl32(s[3], 11);
    return result;
}

uint32_t fgs_rng_below(fgs_rng *rng, uint32_t n)
{
    /* multiply-shift: bias below 2^-32 * n, irrelevant for GA choices */
    return (uint32_t)(((uint64_t)fgs_rng_next(rng) * n) >> 32);
}

fgs_real fgs_rng_unit(fgs_rng *rng)
{
#if FGS_FIXED
    return (fgs_real)(fgs_rng_next(rng) >> 16);
#else
    return (fgs_real)(fgs_rng_next(rng) >> 8) * (1.0f / 16777216.0f);
#endif
}

fgs_real fgs_rng_sym(fgs_rng *rng)
{
    return 2 * fgs_rng_unit(rng) - FGS_ONE;
}

/* ---- scans ---------------------------------------------------------------- */
fgs_result fgs_scan_init(fgs_scan *scan, uint16_t count, fgs_real angle_min_rad,
                         fgs_real angle_step_rad, fgs_real range_max_m)
{
    uint16_t i;
    if (scan == NULL || count == 0 || count > FGS_MAX_BEAMS || fgs_is_bad(angle_min_rad) ||
        fgs_is_bad(angle_step_rad) || angle_step_rad == 0 || fgs_is_bad(range_max_m) ||
        range_max_m <= 0) {
        return FGS_ERR_ARG;
    }
    scan->count = count;
    scan->angle_min_rad = angle_min_rad;
    scan->angle_step_rad = angle_step_rad;
    scan->range_max_m = range_max_m;
    scan->mount.x = 0;
    scan->mount.y = 0;
    scan->mount.theta = 0;
    scan->stamp_us = 0;
    for (i = 0; i < FGS_MAX_BEAMS; i++) {
        scan->range_mm[i] = FGS_RANGE_NONE;
    }
    return FGS_OK;
}

fgs_result fgs_scan_check(const fgs_scan *scan)
{
    if (scan == NULL) {
        return FGS_ERR_ARG;
    }
    if (scan->count == 0 || scan->count > FGS_MAX_BEAMS || fgs_is_bad(scan->angle_min_rad) ||
        fgs_is_bad(scan->angle_step_rad) || fgs_is_bad(scan->mount.x) || fgs_is_bad(scan->mount.y) ||
        fgs_is_bad(scan->mount.theta) || fgs_abs(scan->mount.x) > FGS_I(100) || fgs_abs(scan->mount.y) > FGS_I(100)) {
        return FGS_ERR_RANGE;
    }
    return FGS_OK;
}

fgs_result fgs_scan_set_range_mm(fgs_scan *scan, uint16_t i, int32_t range_mm, bool *accepted)
{
    bool ok;
    int32_t max_mm;
    if (scan == NULL || i >= scan->count) {
        return FGS_ERR_ARG;
    }
    /* whole metres and the fraction apart: 80 m * 1000 overflows Q16.16;
     * a maximum past what uint16 millimetres hold is no limit at all */
    if (fgs_is_bad(scan->range_max_m) || scan->range_max_m >= FGS_I(66)) {
        max_mm = 65535;
    } else {
        max_mm = FGS_TO_INT(scan->range_max_m) * 1000 +
                 FGS_TO_INT(FGS_MUL(scan->range_max_m - FGS_I(FGS_TO_INT(scan->range_max_m)), FGS_I(1000)));
    }
    ok = range_mm > 0 && range_mm < max_mm && range_mm <= 65534;
    scan->range_mm[i] = ok ? (uint16_t)range_mm : FGS_RANGE_NONE;
    if (accepted != NULL) {
        *accepted = ok;
    }
    return FGS_OK;
}

void fgs_pose_jitter(fgs_rng *rng, const fgs_pose *c, fgs_real dxy, fgs_real dth, fgs_pose *out)
{
    fgs_pose p = *c;
    p.x += FGS_MUL(fgs_rng_sym(rng), dxy);
    p.y += FGS_MUL(fgs_rng_sym(rng), dxy);
    p.theta += FGS_MUL(fgs_rng_sym(rng), dth);
    *out = p;
}

/*
 * fgslam common definitions: the number type, the one result enum, poses,
 * laser scans and the explicit random-number state.
 *
 * Errors: every function that can fail returns fgs_result. FGS_OK is 0, every
 * error is negative. Out-parameters are written only on FGS_OK. Counts are
 * returned through out-parameters, never mixed with result codes.
 *
 * Units: metres, radians (angles in (-pi, pi] after fgs_angle_wrap), seconds;
 * ranges stored as uint16 millimetres (0 = no return).
 *
 * Number type: fgs_real is float, or int32 Q16.16 when FGS_FIXED is 1. Core
 * code writes arithmetic through the FGS_ macros below so both builds share
 * one source. Nothing in the core is thread-safe; one object, one thread.
 */
#ifndef FGS_COMMON_H
#define FGS_COMMON_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "config.h"

#if defined(__GNUC__)
#define FGS_API __attribute__((visibility("default")))
#else
#define FGS_API
#endif

/* ---- Number type ---------------------------------------------------------
 * Q formats of the fixed build (FGS_FIXED 1):
 *   fgs_real          Q16.16 in int32: metres, radians, seconds, ratios and
 *                     cell coordinates; range +-32768, step 1.5e-5 (15 um,
 *                     0.0009 deg). FGS_REAL_MAX / FGS_REAL_MIN are the
 *                     saturation limits (symmetric, so negation is safe).
 *   angles inside fgs_sin/fgs_cos: Q0.32 turns in uint32 (2^32 = one turn,
 *                     wraps by itself); tables: quarter-wave sine and atan
 *                     on [0, 1], 257 entries each, linearly interpolated.
 *   products          64-bit intermediate (Q32.32), shifted back by 16.
 * FGS_MUL and FGS_DIV keep the 64-bit intermediate and truncate (towards
 * minus infinity for products, towards zero for quotients); a result beyond
 * +-32768 wraps, so code that can meet one uses the _sat functions below,
 * which clamp to FGS_REAL_MIN..FGS_REAL_MAX instead. FGS_I(n) needs |n| <=
 * 32767. In the float build every FGS_ macro is the plain float operation. */
#if FGS_FIXED
typedef int32_t fgs_real;
#define FGS_ONE ((fgs_real)65536)
#define FGS_REAL_MAX ((fgs_real)INT32_MAX)
#define FGS_REAL_MIN ((fgs_real)-INT32_MAX)
#define FGS_R(c) ((fgs_real)((c) * 65536.0 + ((c) >= 0 ? 0.5 : -0.5))) /* constants only */
#define FGS_I(n) ((fgs_real)((int32_t)(n) * 65536))
#define FGS_MUL(a, b) ((fgs_real)(((int64_t)(a) * (int64_t)(b)) >> 16))
#define FGS_DIV(a, b) ((fgs_real)((((int64_t)(a)) * 65536) / (b)))
#define FGS_TO_INT(a) ((int32_t)((a) >> 16)) /* floor */
#define FGS_MM(mm) ((fgs_real)(((int64_t)(mm) * 65536) / 1000)) /* millimetres -> metres */
/* The fixed build's NaN: INT32_MIN, outside the symmetric range, so no
 * saturating operation ever yields it; fgs_is_bad detects it, as it does NaN
 * and infinity in the float build. */
#define FGS_REAL_BAD ((fgs_real)INT32_MIN)
#define FGS_TO_DOUBLE(a) ((double)(a) / 65536.0) /* tools and tests only */
/* Tools and tests only (the core never sees a double): NaN and +-inf become
 * FGS_REAL_BAD, finite values saturate, the rest round to nearest. */
static inline fgs_real fgs_real_from_double(double d)
{
    if (d - d != 0) {
        return FGS_REAL_BAD;
    }
    return d >= 32767.9999 ? FGS_REAL_MAX : (d <= -32767.9999 ? FGS_REAL_MIN : FGS_R(d));
}
#define FGS_FROM_DOUBLE(d) fgs_real_from_double(d)
#else
typedef float fgs_real;
#define FGS_ONE 1.0f
#define FGS_REAL_MAX 0x1.fffffep127f /* FLT_MAX, exact also in x87 excess precision */
#define FGS_REAL_MIN (-0x1.fffffep127f)
#define FGS_R(c) ((fgs_real)(c))
#define FGS_I(n) ((fgs_real)(n))
#define FGS_MUL(a, b) ((a) * (b))
#define FGS_DIV(a, b) ((a) / (b))
#define FGS_TO_INT(a) ((int32_t)fgs_floor(a))
#define FGS_MM(mm) ((fgs_real)(mm) * 0.001f) /* millimetres -> metres */
#define FGS_TO_DOUBLE(a) ((double)(a))
#define FGS_FROM_DOUBLE(d) ((fgs_real)(d))
#endif

#define FGS_PI FGS_R(3.14159265358979)
#define FGS_TWO_PI (2 * FGS_PI) /* exactly twice FGS_PI, so wrapping is consistent in Q16.16 */
#define FGS_DEG(d) FGS_R((d) * 0.0174532925199433) /* degrees -> radians constant */

/* Saturating arithmetic: the result clamped to FGS_REAL_MIN..FGS_REAL_MAX
 * (fixed build), never wrapped. Division by 0 gives FGS_REAL_MAX with the
 * sign of a (0 for 0 / 0) in both builds; in the float build the others are
 * the plain operations. */
#if FGS_FIXED
static inline fgs_real fgs_sat64(int64_t v)
{
    return v > INT32_MAX ? FGS_REAL_MAX : (v < -INT32_MAX ? FGS_REAL_MIN : (fgs_real)v);
}
static inline fgs_real fgs_add_sat(fgs_real a, fgs_real b) { return fgs_sat64((int64_t)a + b); }
static inline fgs_real fgs_sub_sat(fgs_real a, fgs_real b) { return fgs_sat64((int64_t)a - b); }
static inline fgs_real fgs_mul_sat(fgs_real a, fgs_real b) { return fgs_sat64(((int64_t)a * b) >> 16); }
static inline fgs_real fgs_div_sat(fgs_real a, fgs_real b)
{
    if (b == 0) {
        return a > 0 ? FGS_REAL_MAX : (a < 0 ? FGS_REAL_MIN : 0);
    }
    return fgs_sat64(((int64_t)a * 65536) / b);
}
#else
static inline fgs_real fgs_add_sat(fgs_real a, fgs_real b) { return a + b; }
static inline fgs_real fgs_sub_sat(fgs_real a, fgs_real b) { return a - b; }
static inline fgs_real fgs_mul_sat(fgs_real a, fgs_real b) { return a * b; }
static inline fgs_real fgs_div_sat(fgs_real a, fgs_real b)
{
    if (b == 0) {
        return a > 0 ? FGS_REAL_MAX : (a < 0 ? FGS_REAL_MIN : 0);
    }
    return a / b;
}
#endif

/* ---- Results ------------------------------------------------------------- */
typedef enum fgs_result {
    FGS_OK = 0,
    FGS_ERR_ARG = -1,     /* caller's bug: NULL pointer, parameter out of its domain */
    FGS_ERR_FULL = -2,    /* a capacity (compile-time or buffer) is exhausted */
    FGS_ERR_RANGE = -3,   /* input value rejected: NaN, infinite, absurd */
    FGS_ERR_SIZE = -4,    /* caller's buffer is too small */
    FGS_ERR_CRC = -5,     /* checksum or CRC mismatch */
    FGS_ERR_PROTO = -6,   /* malformed telegram, packet, line or file */
    FGS_ERR_TRUNC = -7,   /* input ended in the middle of a record */
    FGS_ERR_IO = -8,      /* operating-system I/O failed (port and tools only) */
    FGS_ERR_TIMEOUT = -9, /* nothing arrived in time */
    FGS_ERR_STATE = -10,  /* call not valid in the object's current state */
    FGS_ERR_UNSUPPORTED = -11 /* well-formed but not implemented here */
} fgs_result;

/* Static English text for a result code; never NULL. */
FGS_API const char *fgs_strerror(fgs_result r);

/* ---- Poses --------------------------------------------------------------- */
typedef struct fgs_pose {
    fgs_real x;     /* metres */
    fgs_real y;     /* metres */
    fgs_real theta; /* radians */
} fgs_pose;

/* Angle folded into (-pi, pi]. */
FGS_API fgs_real fgs_angle_wrap(fgs_real a);
/* out = a (+) b: b expressed in a's frame, composed onto a. out may alias. */
FGS_API void fgs_pose_compose(const fgs_pose *a, const fgs_pose *b, fgs_pose *out);
/* out = a^-1 (+) b: the motion from a to b, in a's frame. out may alias. */
FGS_API void fgs_pose_between(const fgs_pose *a, const fgs_pose *b, fgs_pose *out);

/* ---- Scalar math -----------------------------------------------------------
 * Fixed build: tables (Q formats above), no libm: sin/cos within 2.5e-5,
 * atan2 within 3e-5 rad, sqrt within 1 LSB + 1e-6 relative, any input.
 * Float build (config.h, FGS_LIBM): libm's when hosted; freestanding, the
 * core's own: Taylor polynomials after a three-part Cody-Waite reduction,
 * within 1e-6 of libm for |a| < 6000 rad (beyond that the angle is wrapped
 * first and keeps what a float of that size holds), atan2 within 1e-6,
 * sqrt by Newton within 1 ulp. Bare-metal targets thus link no libm. */
FGS_API fgs_real fgs_sin(fgs_real a);
FGS_API fgs_real fgs_cos(fgs_real a);
/* Angle of (x, y) in [-pi, pi]; 0 for (0, 0). */
FGS_API fgs_real fgs_atan2(fgs_real y, fgs_real x);
/* 0 for a <= 0. */
FGS_API fgs_real fgs_sqrt(fgs_real a);
FGS_API fgs_real fgs_floor(fgs_real a);
/* Saturates: |FGS_REAL_MIN| stays FGS_REAL_MAX. */
FGS_API fgs_real fgs_abs(fgs_real a);
/* sqrt(x^2 + y^2) with no intermediate overflow (fixed: 64-bit), saturated. */
FGS_API fgs_real fgs_hypot(fgs_real x, fgs_real y);
/* true for NaN or infinity; in the fixed build for FGS_REAL_BAD. */
FGS_API bool fgs_is_bad(fgs_real a);
/* num / den of two integers (fitness scores, counts) as a number, with no
 * FGS_I() of either (that overflows Q16.16 past 32767); saturated, and
 * den 0 gives FGS_REAL_MAX with num's sign (0 for 0 / 0). */
FGS_API fgs_real fgs_ratio(int32_t num, int32_t den);
/* ms milliseconds in seconds, saturated at FGS_REAL_MIN..FGS_REAL_MAX. */
FGS_API fgs_real fgs_seconds_from_ms(int64_t ms);

/* ---- Random numbers -------------------------------------------------------
 * xoshiro128** state, passed explicitly: same seed, same sequence. */
typedef struct fgs_rng {
    uint32_t s[4];
} fgs_rng;

FGS_API void fgs_rng_seed(fgs_rng *rng, uint32_t seed);
FGS_API uint32_t fgs_rng_next(fgs_rng *rng);
/* Uniform integer in [0, n); n > 0. */
FGS_API uint32_t fgs_rng_below(fgs_rng *rng, uint32_t n);
/* Uniform in [0, 1). */
FGS_API fgs_real fgs_rng_unit(fgs_rng *rng);
/* Uniform in [-1, 1). */
FGS_API fgs_real fgs_rng_sym(fgs_rng *rng);
/* *out = c moved uniformly within +-dxy (x, y) and +-dth (heading). */
FGS_API void fgs_pose_jitter(fgs_rng *rng, const fgs_pose *c, fgs_real dxy, fgs_real dth, fgs_pose *out);

/* ---- Laser scans ----------------------------------------------------------
 * Geometry comes with every scan: any beam count up to FGS_MAX_BEAMS works. */
#define FGS_RANGE_NONE 0u /* "no return" in range_mm */

typedef struct fgs_scan {
    uint16_t count;          /* beams in range_mm, 1..FGS_MAX_BEAMS */
    fgs_real angle_min_rad;  /* angle of beam 0 in the laser frame (CCW, 0 = forward) */
    fgs_real angle_step_rad; /* angle between beams (negative: clockwise order) */
    fgs_real range_max_m;    /* readings at or beyond this mean no return */
    fgs_pose mount;          /* laser pose in the robot frame */
    int64_t stamp_us;        /* time of the scan, microseconds, any epoch */
    uint16_t range_mm[FGS_MAX_BEAMS];
} fgs_scan;

/* Sets count and geometry, clears every range to no return. */
FGS_API fgs_result fgs_scan_init(fgs_scan *scan, uint16_t count, fgs_real angle_min_rad,
                                 fgs_real angle_step_rad, fgs_real range_max_m);
/* FGS_OK when the scan's geometry is usable: 1..FGS_MAX_BEAMS beams, finite
 * angles and mount, the laser within 100 m of the robot. FGS_ERR_RANGE otherwise. */
FGS_API fgs_result fgs_scan_check(const fgs_scan *scan);

/* Stores one range in millimetres: <= 0, >= range_max or > 65534 become no
 * return; *accepted (may be NULL) says whether a real return was stored.
 * FGS_ERR_ARG if i >= count. (Readers of metres as floating point convert and
 * reject NaN first; the core itself never sees a double.) */
FGS_API fgs_result fgs_scan_set_range_mm(fgs_scan *scan, uint16_t i, int32_t range_mm, bool *accepted);

#endif /* FGS_COMMON_H */

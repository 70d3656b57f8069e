/*
 * fgs_p2os: Pioneer P2OS/AROS/ARCOS packet codec and odometry unwrapping.
 * No I/O, no malloc, integer arithmetic only.
 *
 * Packet: 0xFA 0xFB, byte count N (the bytes after it, checksum included,
 * at most FGS_P2OS_MAX_COUNT), N - 2 payload bytes, checksum (2 bytes, high
 * byte first). Client payload: command number, then optionally an argument
 * type (0x3B positive int, 0x1B negative int as its magnitude, 0x2B string
 * with a length byte) and the argument (ints little-endian). Server payload:
 * packet type (0x32/0x33 standard SIP: stopped/moving), then its fields.
 * Checksum: the payload summed as big-endian 16-bit words (mod 2^16); an
 * odd last byte is XORed into the sum.
 *
 * Connection (client side): SYNC0, SYNC1, SYNC2, each echoed by the robot,
 * the SYNC2 echo followed by its name, class and subclass; then OPEN, then
 * ENABLE 1 for the motors. The robot sends a SIP every 100 ms. It stops the
 * motors when no packet has come for its watchdog time (about 2 s): send
 * PULSE (or any command) more often than that. CLOSE ends the connection.
 *
 * Usage (client):
 *   uint8_t tx[FGS_P2OS_MAX_PACKET]; size_t n;
 *   fgs_p2os_build(FGS_P2OS_SYNC0, tx, sizeof tx, &n);         // write n bytes
 *   fgs_p2os_build_int(FGS_P2OS_VEL, -200, tx, sizeof tx, &n);  // 200 mm/s back
 *   static fgs_p2os_parser p; fgs_p2os_parser_init(&p);
 *   fgs_p2os_odometry odo; fgs_p2os_params par; fgs_p2os_params_p3at(&par);
 *   fgs_p2os_odometry_init(&odo, &par);
 *   ... fgs_p2os_parser_feed(&p, in, len, &used, &pk); if (pk.len) {
 *       fgs_p2os_sip sip; fgs_p2os_odom o;
 *       if (fgs_p2os_decode_sip(&pk, &sip) == FGS_OK) fgs_p2os_odometry_update(&odo, &sip, &o); }
 *
 * Units of the robot: positions and velocities are in the robot's units,
 * turned into mm and mm/s by the conversion factors of fgs_p2os_params (the
 * P3-AT's are given by fgs_p2os_params_p3at; other Pioneers differ: they
 * are configuration, never constants in the code).
 *
 * Errors: FGS_ERR_ARG (NULL, argument out of range), FGS_ERR_SIZE (short
 * output buffer), FGS_ERR_PROTO (payload of the wrong type or length),
 * FGS_ERR_RANGE (an int argument beyond +-32767). Out-parameters are written
 * only on FGS_OK. One parser per byte stream, one thread.
 */
#ifndef FGS_P2OS_H
#define FGS_P2OS_H

#include "common.h"

#define FGS_P2OS_HEADER0 0xFAu
#define FGS_P2OS_HEADER1 0xFBu
#define FGS_P2OS_MAX_COUNT 249u  /* byte count limit (payload + checksum) */
#define FGS_P2OS_MAX_PACKET (3u + FGS_P2OS_MAX_COUNT)
#define FGS_P2OS_MAX_PAYLOAD (FGS_P2OS_MAX_COUNT - 2u)

/* Argument types. */
#define FGS_P2OS_ARG_INT 0x3Bu   /* positive integer */
#define FGS_P2OS_ARG_NINT 0x1Bu  /* negative integer, magnitude sent */
#define FGS_P2OS_ARG_STR 0x2Bu   /* length byte, then the characters */

/* Client command numbers. */
#define FGS_P2OS_SYNC0 0u
#define FGS_P2OS_SYNC1 1u
#define FGS_P2OS_SYNC2 2u
#define FGS_P2OS_PULSE 0u   /* after the connection: resets the watchdog */
#define FGS_P2OS_OPEN 1u
#define FGS_P2OS_CLOSE 2u
#define FGS_P2OS_POLLING 3u
#define FGS_P2OS_ENABLE 4u  /* int: 1 enable, 0 disable motors */
#define FGS_P2OS_SETA 5u
#define FGS_P2OS_SETV 6u
#define FGS_P2OS_SETO 7u    /* reset the odometry origin */
#define FGS_P2OS_SETRV 10u  /* int: maximum rotation speed, deg/s */
#define FGS_P2OS_VEL 11u    /* int: translation, mm/s */
#define FGS_P2OS_CONFIG 18u /* request a configuration packet (type 0x20) */
#define FGS_P2OS_RVEL 21u   /* int: rotation, deg/s, counter-clockwise positive */
#define FGS_P2OS_SETRA 23u  /* int: rotation acceleration (+) or deceleration (-), deg/s^2 */
#define FGS_P2OS_SONAR 28u  /* int: sonar on (1) / off (0) */
#define FGS_P2OS_STOP 29u
#define FGS_P2OS_VEL2 32u   /* int: low byte right, high byte left wheel (signed, vel2 units) */
#define FGS_P2OS_E_STOP 55u

/* Server packet types. */
#define FGS_P2OS_SIP_STOPPED 0x32u
#define FGS_P2OS_SIP_MOVING 0x33u
#define FGS_P2OS_CONFIG_PACKET 0x20u /* reply to CONFIG */

/* ---- checksum and building --------------------------------------------------- */
/* Checksum of n payload bytes (command or type byte included). */
FGS_API uint16_t fgs_p2os_checksum(const uint8_t *payload, size_t n);

/* Frames n payload bytes (1..FGS_P2OS_MAX_PAYLOAD) into out. payload may be
 * out + 3 (built in place). */
FGS_API fgs_result fgs_p2os_frame(const uint8_t *payload, size_t n, uint8_t *out, size_t cap, size_t *out_len);
/* A command without argument. */
FGS_API fgs_result fgs_p2os_build(uint8_t cmd, uint8_t *out, size_t cap, size_t *out_len);
/* A command with an int argument (-32767..32767): the sign picks 0x3B/0x1B. */
FGS_API fgs_result fgs_p2os_build_int(uint8_t cmd, int32_t arg, uint8_t *out, size_t cap, size_t *out_len);
/* A command with a string argument of len bytes (no NUL needed). */
FGS_API fgs_result fgs_p2os_build_str(uint8_t cmd, const char *s, size_t len, uint8_t *out, size_t cap,
                                      size_t *out_len);

/* ---- parser -------------------------------------------------------------------- */
typedef struct fgs_p2os_packet {
    const uint8_t *payload; /* inside the parser, valid until its next feed */
    uint8_t len;            /* payload bytes; 0 = no packet */
} fgs_p2os_packet;

typedef struct fgs_p2os_parser_stats {
    uint32_t bytes;
    uint32_t dropped;       /* garbage and the bytes of bad packets */
    uint32_t packets;
    uint32_t bad_checksum;
    uint32_t bad_count;     /* byte count below 3 or above FGS_P2OS_MAX_COUNT */
} fgs_p2os_parser_stats;

typedef struct fgs_p2os_parser {
    uint16_t have;
    uint16_t emitted;
    fgs_p2os_parser_stats stats;
    uint8_t buf[FGS_P2OS_MAX_PACKET];
} fgs_p2os_parser;

FGS_API void fgs_p2os_parser_init(fgs_p2os_parser *p);
FGS_API void fgs_p2os_parser_reset(fgs_p2os_parser *p);
/* Consumes bytes until a packet with a good checksum is complete (pk->len >
 * 0) or input is used up (pk->len == 0); *used bytes were consumed. Resyncs
 * on the header after garbage, a bad count or a bad checksum, searching the
 * bytes it already holds. */
FGS_API fgs_result fgs_p2os_parser_feed(fgs_p2os_parser *p, const uint8_t *in, size_t n, size_t *used,
                                        fgs_p2os_packet *pk);

/* ---- client commands (decoded by a robot emulator) --------------------------------- */
typedef struct fgs_p2os_command {
    uint8_t cmd;
    uint8_t arg_type;     /* 0 when none */
    int32_t value;        /* int argument, sign applied */
    const char *str;      /* string argument (not NUL-terminated), inside the packet */
    uint8_t str_len;
} fgs_p2os_command;

FGS_API fgs_result fgs_p2os_decode_command(const fgs_p2os_packet *pk, fgs_p2os_command *out);

/* ---- SYNC2 reply: robot identity ----------------------------------------------------- */
#define FGS_P2OS_ID_CHARS 32
typedef struct fgs_p2os_robot_id {
    char name[FGS_P2OS_ID_CHARS];
    char klass[FGS_P2OS_ID_CHARS];    /* "Pioneer" */
    char subclass[FGS_P2OS_ID_CHARS]; /* "p3at", "p3at-sh", ... */
} fgs_p2os_robot_id;

/* The SYNC2 echo: payload 0x02 then three NUL-terminated strings (longer
 * ones are cut to FGS_P2OS_ID_CHARS - 1). FGS_ERR_PROTO otherwise. */
FGS_API fgs_result fgs_p2os_decode_sync2(const fgs_p2os_packet *pk, fgs_p2os_robot_id *id);
FGS_API fgs_result fgs_p2os_build_sync2_reply(const fgs_p2os_robot_id *id, uint8_t *out, size_t cap,
                                              size_t *out_len);

/* ---- standard SIP ----------------------------------------------------------------------- */
#define FGS_P2OS_MAX_SONARS 32
typedef struct fgs_p2os_sip {
    uint8_t type;           /* 0x32 stopped, 0x33 moving */
    uint16_t xpos, ypos;    /* 15 bits, wrapping, position units */
    int16_t thpos;          /* heading units */
    int16_t lvel, rvel;     /* velocity units */
    uint8_t battery_dv;     /* 0.1 V */
    uint16_t stall_bumpers; /* bit 0 left stall, 1-7 first bumper bank, 8 right stall, 9-15 second bank */
    int16_t control;
    uint16_t flags;         /* bit 0 motors enabled */
    uint8_t compass;
    uint8_t sonar_count;    /* readings in this SIP */
    uint8_t sonar_index[FGS_P2OS_MAX_SONARS];
    uint16_t sonar_range[FGS_P2OS_MAX_SONARS];
    uint8_t trailing;       /* bytes after the sonar readings, not decoded (firmware-specific) */
} fgs_p2os_sip;

/* Decodes a standard SIP; FGS_ERR_PROTO for another type or a short packet,
 * FGS_ERR_FULL for more than FGS_P2OS_MAX_SONARS readings. */
FGS_API fgs_result fgs_p2os_decode_sip(const fgs_p2os_packet *pk, fgs_p2os_sip *sip);
/* Builds a whole standard SIP packet (emulators): the fields through the
 * sonar readings, then `trailing` zero bytes. */
FGS_API fgs_result fgs_p2os_build_sip(const fgs_p2os_sip *sip, uint8_t *out, size_t cap, size_t *out_len);

/* ---- conversion factors and odometry ------------------------------------------------------ */
typedef struct fgs_p2os_params {
    int32_t dist_conv_q16;    /* mm per position unit, Q16.16 (65536 = 1.0) */
    int32_t vel_conv_q16;     /* mm/s per velocity unit, Q16.16 */
    int32_t angle_conv_nrad;  /* nanoradians per heading unit (2 pi / 4096 = 1533981) */
    int32_t diff_conv_urad;   /* rad/s per mm/s of wheel difference, x 1e6 (0.0034 -> 3400) */
    int32_t vel2_divisor;     /* mm/s per VEL2 unit */
    int32_t watchdog_ms;      /* the robot's watchdog time */
} fgs_p2os_params;

/* Pioneer 3-AT with AROS/ARCOS (p3at-sh parameter file): positions in mm
 * (1.0), velocities in mm/s (1.0), heading 2 pi / 4096 rad, DiffConvFactor
 * 0.0034, VEL2 divisor 20, watchdog 2000 ms. The older P2OS P3-AT
 * (p3at parameter file) has DistConvFactor 0.465: set dist_conv_q16 30474. */
FGS_API void fgs_p2os_params_p3at(fgs_p2os_params *p);

/* VEL2 argument for left/right wheel speeds in mm/s (each clamped to the
 * signed byte range after dividing by vel2_divisor). */
FGS_API fgs_result fgs_p2os_vel2_arg(const fgs_p2os_params *p, int32_t left_mms, int32_t right_mms, int32_t *arg);

typedef struct fgs_p2os_odom {
    int32_t x_mm, y_mm;     /* continuous: wrap-around of the 15-bit counters removed */
    int32_t theta_urad;     /* heading in (-pi, pi], micro-radians */
    int32_t left_mms, right_mms;
    int32_t v_mms;          /* (left + right) / 2 */
    int32_t w_mrads;        /* (right - left) * DiffConvFactor / 2, milliradians/s */
    uint8_t battery_dv;
    bool left_stall, right_stall;
    uint8_t bumpers_a;      /* bits 1-7 of STALL_BUMPERS */
    uint8_t bumpers_b;      /* bits 9-15 */
    bool motors_enabled;
    bool moving;            /* SIP type 0x33 */
} fgs_p2os_odom;

typedef struct fgs_p2os_odometry {
    fgs_p2os_params params;
    bool started;
    uint16_t last_x, last_y;
    int64_t x_units, y_units; /* unwrapped, position units */
    uint32_t sips;
} fgs_p2os_odometry;

FGS_API void fgs_p2os_odometry_init(fgs_p2os_odometry *o, const fgs_p2os_params *p);
/* The next SIP becomes the origin of x and y (after SETO, or a reconnect). */
FGS_API void fgs_p2os_odometry_restart(fgs_p2os_odometry *o);
/* Folds one SIP in. Each step between SIPs is taken as the shorter way round
 * the 15-bit counter (|step| < 16384 units, 16 m at 1 mm per unit). */
FGS_API fgs_result fgs_p2os_odometry_update(fgs_p2os_odometry *o, const fgs_p2os_sip *sip, fgs_p2os_odom *out);

#endif /* FGS_P2OS_H */

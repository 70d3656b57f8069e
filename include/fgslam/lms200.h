/*
 * fgs_lms: SICK LMS200 (LMS2xx) serial telegram codec. No I/O, no malloc,
 * integer arithmetic (plus the fgs_real macros where a scan is filled in).
 *
 * Telegram: STX 0x02, address, LEN (uint16 little-endian), command, data,
 * CRC16 (uint16 little-endian, SICK's routine, generator 0x8005) over every
 * byte from STX to the end of the data. LEN counts the command byte and the
 * data. A device reply carries its address with the high bit set (0x80 for
 * the default address 0) and ends its data with one status byte, which LEN
 * counts too. The device acknowledges every host telegram with one bare byte,
 * ACK 0x06 or NAK 0x15, before any reply.
 *
 * Host side, usage:
 *   uint8_t tx[FGS_LMS_MAX_TELEGRAM]; size_t n;
 *   fgs_lms_req_mode(FGS_LMS_ADDR, FGS_LMS_MODE_STREAM, tx, sizeof tx, &n);  // then write n bytes
 *   static fgs_lms_parser p; fgs_lms_parser_init(&p, FGS_LMS_FROM_DEVICE);
 *   while (bytes left) {
 *       fgs_lms_event ev; size_t used;
 *       fgs_lms_parser_feed(&p, in, len, &used, &ev); in += used; len -= used;
 *       if (ev.kind == FGS_LMS_EV_TELEGRAM && ev.telegram.cmd == FGS_LMS_REPLY_VALUES)
 *           fgs_lms_decode_values(&ev.telegram, &setup, &scan, &info);
 *   }
 * Device side (emulators) uses fgs_lms_parser_init(&p, FGS_LMS_FROM_HOST),
 * fgs_lms_frame_reply and fgs_lms_build_values.
 *
 * Parser: resynchronises on STX after garbage; rejects a LEN outside
 * [minimum, FGS_LMS_MAX_LEN], a B0 telegram whose LEN disagrees with its own
 * value count, and a CRC mismatch; in each case it drops only the STX and
 * searches the bytes it already holds for the next STX, so a good telegram
 * behind a bad one is still found. Every byte fed ends up counted exactly
 * once: as dropped, as part of a good telegram, as ACK/NAK, or still pending.
 *
 * Errors: FGS_ERR_ARG for NULL or out-of-domain parameters, FGS_ERR_SIZE for
 * a short output buffer, FGS_ERR_PROTO for a telegram of the wrong command or
 * layout, FGS_ERR_STATE for a well-formed reply that refuses the request or
 * disagrees with the setup, FGS_ERR_FULL for more values than FGS_MAX_BEAMS,
 * FGS_ERR_UNSUPPORTED for measuring modes without ranges. Out-parameters are
 * written only on FGS_OK. One parser per byte stream, one thread.
 *
 * Memory: a parser is about 830 bytes (one telegram buffer); no other state.
 */
#ifndef FGS_LMS200_H
#define FGS_LMS200_H

#include "common.h"

/* ---- framing --------------------------------------------------------------- */
#define FGS_LMS_STX 0x02u
#define FGS_LMS_ACK 0x06u
#define FGS_LMS_NAK 0x15u
#define FGS_LMS_ADDR 0x00u        /* factory address of the device */
#define FGS_LMS_REPLY_BIT 0x80u   /* set in the address of every device reply */
#define FGS_LMS_HEADER_BYTES 4u   /* STX, address, LEN */
#define FGS_LMS_CRC_BYTES 2u
#define FGS_LMS_MAX_LEN 812u      /* LEN limit: 401 values in a B0 reply need 806 */
#define FGS_LMS_MAX_TELEGRAM (FGS_LMS_HEADER_BYTES + FGS_LMS_MAX_LEN + FGS_LMS_CRC_BYTES)
#define FGS_LMS_MAX_VALUES 401u   /* 100 deg at 0.25 deg */
#define FGS_LMS_PASSWORD "SICK_LMS" /* installation mode password (8 characters) */
#define FGS_LMS_PASSWORD_BYTES 8u
#define FGS_LMS_CONFIG_BYTES 34u  /* configuration block of 0x74/0x77 */
#define FGS_LMS_STATUS_BYTES 152u /* status block of 0xB1, before the status byte */

/* ---- host commands ----------------------------------------------------------- */
#define FGS_LMS_CMD_RESET 0x10u
#define FGS_LMS_CMD_MODE 0x20u        /* operating mode / baud rate */
#define FGS_LMS_CMD_REQ_VALUES 0x30u  /* data 0x01: one scan of all values */
#define FGS_LMS_CMD_STATUS 0x31u
#define FGS_LMS_CMD_ERRORS 0x32u      /* error and test messages */
#define FGS_LMS_CMD_TYPE 0x3Au        /* device type string */
#define FGS_LMS_CMD_VARIANT 0x3Bu     /* scan angle, angular resolution */
#define FGS_LMS_CMD_READ_CONFIG 0x74u
#define FGS_LMS_CMD_CONFIGURE 0x77u   /* installation mode only */

/* ---- device replies (command | 0x80) ------------------------------------------ */
#define FGS_LMS_REPLY_POWER_ON 0x90u
#define FGS_LMS_REPLY_RESET 0x91u
#define FGS_LMS_REPLY_NOT_ACK 0x92u   /* telegram not understood */
#define FGS_LMS_REPLY_MODE 0xA0u
#define FGS_LMS_REPLY_VALUES 0xB0u
#define FGS_LMS_REPLY_STATUS 0xB1u
#define FGS_LMS_REPLY_ERRORS 0xB2u
#define FGS_LMS_REPLY_TYPE 0xBAu
#define FGS_LMS_REPLY_VARIANT 0xBBu
#define FGS_LMS_REPLY_CONFIG 0xF4u
#define FGS_LMS_REPLY_CONFIGURE 0xF7u

/* ---- operating modes (data byte of 0x20) ----------------------------------------- */
#define FGS_LMS_MODE_INSTALL 0x00u    /* followed by the password */
#define FGS_LMS_MODE_STREAM 0x24u     /* continuous output of all values */
#define FGS_LMS_MODE_REQUEST 0x25u    /* values on request only: stops the stream */
#define FGS_LMS_MODE_BAUD_38400 0x40u
#define FGS_LMS_MODE_BAUD_19200 0x41u
#define FGS_LMS_MODE_BAUD_9600 0x42u  /* the baud rate after power-on */
#define FGS_LMS_MODE_BAUD_500K 0x48u  /* RS-422 only */

/* Mode-change reply codes (first data byte of 0xA0). */
#define FGS_LMS_MODE_OK 0x00u
#define FGS_LMS_MODE_BAD_PASSWORD 0x01u
#define FGS_LMS_MODE_FAULT 0x02u

/* Units: configuration byte and bits 14-15 of the B0 count word. */
#define FGS_LMS_UNITS_CM 0u
#define FGS_LMS_UNITS_MM 1u

/* Measuring modes (configuration byte 5): they decide the range bits. */
#define FGS_LMS_MEAS_8M_FA_FB_DAZZLE 0x00u /* 13 bits range, bit 15 dazzle (factory default) */
#define FGS_LMS_MEAS_8M_REFLECTOR 0x01u    /* 13 bits */
#define FGS_LMS_MEAS_8M_FA_FB_FC 0x02u     /* 13 bits */
#define FGS_LMS_MEAS_16M_REFLECTOR 0x03u   /* 14 bits */
#define FGS_LMS_MEAS_16M_FA_FB 0x04u       /* 14 bits */
#define FGS_LMS_MEAS_32M_REFLECTOR 0x05u   /* 15 bits */
#define FGS_LMS_MEAS_32M_FA 0x06u          /* 15 bits */
#define FGS_LMS_MEAS_32M_IMMEDIATE 0x0Fu   /* 16 bits, no flags */
#define FGS_LMS_MEAS_REFLECTIVITY 0x3Fu    /* echo amplitudes, not ranges */

/* Offsets inside the configuration block. */
#define FGS_LMS_CFG_MEASURING_MODE 5u
#define FGS_LMS_CFG_UNITS 6u

/* ---- CRC ------------------------------------------------------------------------- */
/* SICK's telegram CRC over n bytes (from STX to the end of the data). */
FGS_API uint16_t fgs_lms_crc(const uint8_t *bytes, size_t n);

/* ---- building telegrams -------------------------------------------------------------
 * All builders write one whole telegram into out (cap bytes) and its length
 * to *out_len; FGS_ERR_SIZE if cap is short, FGS_ERR_ARG on a bad parameter. */

/* Host -> device telegram: command cmd with data_len bytes of data. */
FGS_API fgs_result fgs_lms_frame_request(uint8_t addr, uint8_t cmd, const uint8_t *data, size_t data_len,
                                         uint8_t *out, size_t cap, size_t *out_len);
/* Device -> host telegram: addr gets the reply bit, status ends the data. */
FGS_API fgs_result fgs_lms_frame_reply(uint8_t addr, uint8_t cmd, const uint8_t *data, size_t data_len,
                                       uint8_t status, uint8_t *out, size_t cap, size_t *out_len);

/* 0x20 mode change. FGS_LMS_MODE_INSTALL carries FGS_LMS_PASSWORD. */
FGS_API fgs_result fgs_lms_req_mode(uint8_t addr, uint8_t mode, uint8_t *out, size_t cap, size_t *out_len);
/* Mode byte for a baud rate: 9600, 19200, 38400, 500000; FGS_ERR_ARG otherwise. */
FGS_API fgs_result fgs_lms_baud_mode(uint32_t baud, uint8_t *mode);
/* Baud rate of a baud mode byte; FGS_ERR_ARG if mode is no baud mode. */
FGS_API fgs_result fgs_lms_mode_baud(uint8_t mode, uint32_t *baud);
/* 0x3B variant: angle_deg 100 or 180, res_cdeg 25, 50 or 100 (0.01 deg);
 * 180 deg at 0.25 deg is no variant (FGS_ERR_ARG). */
FGS_API fgs_result fgs_lms_req_variant(uint8_t addr, uint16_t angle_deg, uint16_t res_cdeg, uint8_t *out,
                                       size_t cap, size_t *out_len);
/* 0x74: read the configuration block. */
FGS_API fgs_result fgs_lms_req_read_config(uint8_t addr, uint8_t *out, size_t cap, size_t *out_len);
/* 0x77: write the configuration block (the device must be in installation mode). */
FGS_API fgs_result fgs_lms_req_configure(uint8_t addr, const uint8_t cfg[FGS_LMS_CONFIG_BYTES], uint8_t *out,
                                         size_t cap, size_t *out_len);
/* 0x30 0x01: request one scan of all values. */
FGS_API fgs_result fgs_lms_req_values(uint8_t addr, uint8_t *out, size_t cap, size_t *out_len);

/* ---- parser ------------------------------------------------------------------------ */
typedef enum fgs_lms_direction {
    FGS_LMS_FROM_DEVICE = 0, /* host side: replies, ACK/NAK bytes */
    FGS_LMS_FROM_HOST = 1    /* device side: requests */
} fgs_lms_direction;

typedef struct fgs_lms_telegram {
    uint8_t addr;          /* as received (reply bit included) */
    uint8_t cmd;
    uint16_t len;          /* the LEN field */
    const uint8_t *data;   /* data after the command; inside the parser, valid until its next feed */
    uint16_t data_len;     /* data bytes, the status byte not included */
    uint8_t status;        /* replies: the trailing status byte; requests: 0 */
} fgs_lms_telegram;

typedef enum fgs_lms_event_kind {
    FGS_LMS_EV_NONE = 0,     /* input used up, nothing complete */
    FGS_LMS_EV_TELEGRAM = 1, /* a telegram with a good CRC */
    FGS_LMS_EV_ACK = 2,      /* FROM_DEVICE only: a bare ACK between telegrams */
    FGS_LMS_EV_NAK = 3       /* FROM_DEVICE only: a bare NAK between telegrams */
} fgs_lms_event_kind;

typedef struct fgs_lms_event {
    fgs_lms_event_kind kind;
    fgs_lms_telegram telegram; /* kind TELEGRAM */
} fgs_lms_event;

typedef struct fgs_lms_parser_stats {
    uint32_t bytes;       /* bytes fed */
    uint32_t dropped;     /* bytes discarded: garbage and the bytes of bad telegrams */
    uint32_t telegrams;   /* good telegrams */
    uint32_t bad_crc;     /* candidates rejected for their CRC */
    uint32_t bad_length;  /* candidates rejected for their LEN */
    uint32_t bad_header;  /* STX followed by an address or command of the wrong direction */
    uint32_t acks;
    uint32_t naks;
} fgs_lms_parser_stats;

typedef struct fgs_lms_parser {
    fgs_lms_direction dir;
    uint16_t have;        /* bytes in buf */
    uint16_t emitted;     /* length of the telegram at buf[0] handed out, to discard next feed */
    fgs_lms_parser_stats stats;
    uint8_t buf[FGS_LMS_MAX_TELEGRAM];
} fgs_lms_parser;

FGS_API void fgs_lms_parser_init(fgs_lms_parser *p, fgs_lms_direction dir);
/* Forgets partial input (counted as dropped); statistics stay. */
FGS_API void fgs_lms_parser_reset(fgs_lms_parser *p);
/* Consumes bytes from in (n of them) until one event completes; *used says
 * how many were consumed (possibly 0: a telegram held back from an earlier
 * resync is handed out first), *ev what completed (kind NONE when all input
 * is used up). Call again with the rest. FGS_ERR_ARG on NULL pointers. */
FGS_API fgs_result fgs_lms_parser_feed(fgs_lms_parser *p, const uint8_t *in, size_t n, size_t *used,
                                       fgs_lms_event *ev);

/* ---- decoding replies ------------------------------------------------------------------ */
/* 0xA0: FGS_OK when the mode change was accepted, FGS_ERR_STATE when it was
 * refused, FGS_ERR_PROTO for another telegram. *code (may be NULL) gets the
 * reply code (FGS_LMS_MODE_...) with FGS_OK and with FGS_ERR_STATE. */
FGS_API fgs_result fgs_lms_check_mode_reply(const fgs_lms_telegram *t, uint8_t *code);
/* 0xBB: FGS_OK when accepted, with the variant the device now has;
 * FGS_ERR_STATE when refused; FGS_ERR_PROTO otherwise. */
FGS_API fgs_result fgs_lms_check_variant_reply(const fgs_lms_telegram *t, uint16_t *angle_deg,
                                               uint16_t *res_cdeg);
/* 0xF4 (read) or 0xF7 (write, FGS_ERR_STATE if not accepted): copies the
 * configuration block into cfg. */
FGS_API fgs_result fgs_lms_decode_config(const fgs_lms_telegram *t, uint8_t cfg[FGS_LMS_CONFIG_BYTES]);

/* What the host set the device to: needed to turn B0 values into a scan. */
typedef struct fgs_lms_setup {
    uint16_t angle_deg;     /* 100 or 180 */
    uint16_t res_cdeg;      /* 25, 50, 100 */
    uint8_t measuring_mode; /* FGS_LMS_MEAS_... */
    bool index_byte;        /* B0 carries a real-time scan index before the status (availability bit 1) */
    fgs_pose mount;         /* laser pose on the robot, copied into each scan */
} fgs_lms_setup;

/* 180 deg, 0.5 deg, measuring mode 0x00, no index byte, mount at the origin. */
FGS_API void fgs_lms_setup_default(fgs_lms_setup *s);

typedef struct fgs_lms_scan_info {
    uint16_t count;         /* values in the telegram */
    uint8_t units;          /* FGS_LMS_UNITS_CM / _MM from the count word */
    bool partial;           /* count word bit 13 */
    uint8_t partial_index;  /* bits 11-12: start offset in 0.25 deg steps */
    uint8_t status;         /* the telegram's status byte */
    bool has_index;
    uint8_t index;          /* real-time scan index, when present */
    uint16_t returns;       /* values stored as ranges */
    uint16_t no_return;     /* 0, "no measurement" and "beyond range" codes */
    uint16_t dazzle;        /* dazzle code or dazzle bit */
    uint16_t errors;        /* other reserved codes (operation overflow, SNR, channel errors) */
    uint16_t clipped;       /* real readings beyond 65.534 m (cm units), stored as no return */
} fgs_lms_scan_info;

/* Decodes a 0xB0 telegram into scan (count, geometry, mount, ranges in mm;
 * stamp_us set to 0: the caller stamps it). Reserved codes and the dazzle
 * bit become FGS_RANGE_NONE. FGS_ERR_STATE if the count does not fit the
 * setup's variant; info may be NULL. */
FGS_API fgs_result fgs_lms_decode_values(const fgs_lms_telegram *t, const fgs_lms_setup *setup, fgs_scan *scan,
                                         fgs_lms_scan_info *info);

/* The variant a full scan of count values comes from (101, 201, 401: 100
 * deg at 1, 0.5, 0.25 deg; 181, 361: 180 deg at 1, 0.5 deg). FGS_ERR_ARG
 * for any other count. */
FGS_API fgs_result fgs_lms_variant_for_count(uint16_t count, uint16_t *angle_deg, uint16_t *res_cdeg);

/* Range bits of a measuring mode (0x1FFF, 0x3FFF, 0x7FFF, 0xFFFF); 0 for
 * unknown or non-range modes. Values from mask - 8 to mask are reserved codes. */
FGS_API uint16_t fgs_lms_range_mask(uint8_t measuring_mode);

/* ---- device side --------------------------------------------------------------------------- */
/* A whole 0xB0 reply: n raw values (already coded: ranges in units, or
 * reserved codes), units, partial flag/index, optional index byte. */
typedef struct fgs_lms_values_meta {
    uint8_t units;
    bool partial;
    uint8_t partial_index;
    bool has_index;
    uint8_t index;
    uint8_t status;
} fgs_lms_values_meta;

FGS_API fgs_result fgs_lms_build_values(uint8_t addr, const uint16_t *values, uint16_t n,
                                        const fgs_lms_values_meta *meta, uint8_t *out, size_t cap,
                                        size_t *out_len);

#endif /* FGS_LMS200_H */

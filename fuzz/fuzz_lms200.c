/* libFuzzer harness: the SICK LMS200 stream parser and reply decoders
 * (port/lms200.c), with every decoded scan traced into a small grid.
 *
 * Input: byte 0 picks the direction (bit 0), the measuring mode (bits 1-3),
 * the index byte (bit 4) and the variant (bits 5-7); byte 1 the chunk size
 * the stream is fed in (0: all at once); the rest is the serial stream.
 * Checked: the parser's byte accounting (every byte fed is dropped, part of
 * a good telegram, an ACK/NAK, or pending), progress on every call, each
 * telegram re-framing to the very bytes it came from, and the decoders'
 * beam counts. */
#include <string.h>

#include "fgslam/grid.h"
#include "fgslam/lms200.h"
#include "fuzz.h"

static const uint8_t modes[8] = {
    FGS_LMS_MEAS_8M_FA_FB_DAZZLE, FGS_LMS_MEAS_8M_REFLECTOR, FGS_LMS_MEAS_8M_FA_FB_FC, FGS_LMS_MEAS_16M_REFLECTOR,
    FGS_LMS_MEAS_16M_FA_FB,       FGS_LMS_MEAS_32M_REFLECTOR, FGS_LMS_MEAS_32M_FA,     FGS_LMS_MEAS_32M_IMMEDIATE};
static const uint16_t variants[8][2] = {{180, 50}, {180, 100}, {100, 25}, {100, 50},
                                        {100, 100}, {180, 25}, {0, 50},   {180, 0}};

static fgs_lms_parser parser;
static fgs_scan scan;
static fgs_grid grid;
static uint8_t grid_mem[1u << 16];

static void check_telegram(const fgs_lms_parser *p, const fgs_lms_telegram *t, const fgs_lms_setup *setup,
                           size_t *telegram_bytes)
{
    uint8_t again[FGS_LMS_MAX_TELEGRAM];
    size_t n = 0;
    fgs_result r;
    fgs_lms_scan_info info;
    uint8_t cfg[FGS_LMS_CONFIG_BYTES], code;
    uint16_t a, b;
    bool reply = p->dir == FGS_LMS_FROM_DEVICE;

    FUZZ_CHECK(t->len <= FGS_LMS_MAX_LEN);
    FUZZ_CHECK((size_t)t->data_len + 1u + (reply ? 1u : 0u) == t->len);
    FUZZ_CHECK(t->data == p->buf + 5);
    /* the parser hands out exactly what a sender would have framed */
    if (reply) {
        r = fgs_lms_frame_reply(t->addr, t->cmd, t->data, t->data_len, t->status, again, sizeof again, &n);
    } else {
        r = fgs_lms_frame_request(t->addr, t->cmd, t->data, t->data_len, again, sizeof again, &n);
    }
    FUZZ_CHECK(r == FGS_OK);
    FUZZ_CHECK(n == FGS_LMS_HEADER_BYTES + t->len + FGS_LMS_CRC_BYTES);
    FUZZ_CHECK(memcmp(again, p->buf, n) == 0);
    *telegram_bytes += n;

    (void)fgs_lms_check_mode_reply(t, &code);
    (void)fgs_lms_check_variant_reply(t, &a, &b);
    (void)fgs_lms_decode_config(t, cfg);
    r = fgs_lms_decode_values(t, setup, &scan, &info);
    if (r == FGS_OK) {
        fgs_pose at = {0, 0, 0};
        fgs_grid_update_stats st;
        uint16_t i;
        FUZZ_CHECK(scan.count >= 1 && scan.count <= FGS_MAX_BEAMS);
        FUZZ_CHECK(info.count == scan.count);
        FUZZ_CHECK((uint32_t)info.returns + info.no_return + info.dazzle + info.errors + info.clipped == info.count);
        for (i = 0; i < scan.count; i++) {
            FUZZ_CHECK(scan.range_mm[i] != 0xFFFFu);
        }
        FUZZ_CHECK(fgs_grid_add_scan(&grid, &at, &scan, &st) == FGS_OK);
        FUZZ_CHECK(st.beams_used + st.beams_none <= scan.count);
        FUZZ_CHECK(st.beams_used + st.beams_none + st.beams_clipped >= scan.count);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fgs_lms_setup setup;
    size_t pos = 0, chunk, telegram_bytes = 0, idle = 0;
    uint32_t acks = 0;
    fgs_pose origin = {FGS_R(-3.2), FGS_R(-3.2), 0};
    if (size < 2) {
        return 0;
    }
    fgs_lms_parser_init(&parser, (data[0] & 1u) ? FGS_LMS_FROM_HOST : FGS_LMS_FROM_DEVICE);
    fgs_lms_setup_default(&setup);
    setup.measuring_mode = modes[(data[0] >> 1) & 7u];
    setup.index_byte = (data[0] & 0x10u) != 0;
    setup.angle_deg = variants[data[0] >> 5][0];
    setup.res_cdeg = variants[data[0] >> 5][1];
    chunk = data[1] == 0 ? size : data[1];
    data += 2;
    size -= 2;
    /* init once (the kernel table costs more than a parse), cleared per input */
    if (grid.mem == NULL && fgs_grid_init(&grid, grid_mem, sizeof grid_mem, 64, 64, FGS_R(0.1), &origin) != FGS_OK) {
        abort();
    }
    fgs_grid_clear(&grid);
    /* feed, then drain what the parser still holds back (n = 0) */
    for (;;) {
        fgs_lms_event ev;
        size_t n = size - pos < chunk ? size - pos : chunk, used = 0;
        FUZZ_CHECK(fgs_lms_parser_feed(&parser, data + pos, n, &used, &ev) == FGS_OK);
        FUZZ_CHECK(used <= n);
        pos += used;
        if (ev.kind == FGS_LMS_EV_TELEGRAM) {
            check_telegram(&parser, &ev.telegram, &setup, &telegram_bytes);
        } else if (ev.kind == FGS_LMS_EV_ACK || ev.kind == FGS_LMS_EV_NAK) {
            FUZZ_CHECK(parser.dir == FGS_LMS_FROM_DEVICE && used > 0);
            acks++;
        } else {
            FUZZ_CHECK(ev.kind == FGS_LMS_EV_NONE);
            FUZZ_CHECK(used == n);
            if (pos == size) {
                break;
            }
        }
        /* a call that consumes nothing must hand out a held-back telegram,
         * and there are never more of those than bytes */
        idle = used == 0 ? idle + 1 : 0;
        FUZZ_CHECK(idle <= size + 1);
    }
    FUZZ_CHECK(parser.stats.bytes == size);
    FUZZ_CHECK(parser.stats.acks + parser.stats.naks == acks);
    FUZZ_CHECK(parser.emitted == 0);
    FUZZ_CHECK((size_t)parser.stats.dropped + telegram_bytes + acks + parser.have == size);
    fgs_lms_parser_reset(&parser);
    FUZZ_CHECK((size_t)parser.stats.dropped + telegram_bytes + acks == size);
    return 0;
}

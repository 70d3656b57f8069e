/* libFuzzer harness: the map snapshot loader (src/snapshot.c).
 *
 * Input: byte 0 bit 0 set: the CRCs are made right before parsing, so the
 * fuzzer reaches the checks behind them (bit 1: the payload CRC over the
 * bytes the header's length names, or over all that follow); the rest is
 * the file (version 2; a version 1 header, byte 8 = 1, gets its CRCs at
 * its own offsets). Checked: describe says "ok" exactly when parse
 * succeeds; the memory asked for is bounded by the stored window; an
 * accepted snapshot writes back to a snapshot of the same cells (its window
 * the seen box and the field's reach: no larger than the stored one), which
 * restores into its own grid; a refused one leaves the grid memory
 * untouched. */
#include <string.h>

#include "fgslam/snapshot.h"
#include "fuzz.h"

static void wr32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t *buf, *mem;
    size_t n;
    fgs_snapshot_info info, info2;
    fgs_grid g;
    fgs_result r;
    if (size < 1) {
        return 0;
    }
    n = size - 1;
    buf = malloc(n > 0 ? n : 1);
    if (buf == NULL) {
        abort();
    }
    memcpy(buf, data + 1, n);
    if ((data[0] & 1u) && n >= 12) {
        size_t hb = buf[8] == 1 ? 72u : FGS_SNAPSHOT_HEADER_BYTES;
        if (n >= hb) {
            uint32_t plen = (uint32_t)buf[60] | ((uint32_t)buf[61] << 8) | ((uint32_t)buf[62] << 16) |
                            ((uint32_t)buf[63] << 24);
            size_t avail = n - hb;
            size_t cover = (data[0] & 2u) || plen > avail ? avail : plen;
            wr32(buf + 64, fgs_snapshot_crc32(0, buf + hb, cover));
            wr32(buf + hb - 4, fgs_snapshot_crc32(0, buf, hb - 4));
        }
    }
    r = fgs_snapshot_peek(buf, n, &info);
    if (r != FGS_OK) {
        FUZZ_CHECK(strcmp(fgs_snapshot_describe(buf, n), "ok") != 0);
        free(buf);
        return 0;
    }
    FUZZ_CHECK(info.total_bytes <= n);
    FUZZ_CHECK(info.grid_bytes == fgs_grid_tiled_bytes_needed(info.width, info.height, info.tiles));
    /* the window (at most 2 n cells) and the fields' reach around it bound the tiles */
    FUZZ_CHECK(info.tiles <= (uint32_t)((info.win_w + 40) / FGS_GRID_TILE + 2) *
                                 (uint32_t)((info.win_h + 40) / FGS_GRID_TILE + 2));
    mem = malloc(info.grid_bytes);
    if (mem == NULL) {
        abort();
    }
    memset(mem, 0x5A, info.grid_bytes);
    r = fgs_snapshot_parse(buf, n, &g, mem, info.grid_bytes, &info2);
    FUZZ_CHECK((r == FGS_OK) == (strcmp(fgs_snapshot_describe(buf, n), "ok") == 0));
    if (r != FGS_OK) {
        size_t i;
        for (i = 0; i < info.grid_bytes; i++) {
            FUZZ_CHECK(mem[i] == 0x5A);
        }
    } else {
        fgs_snapshot_meta m;
        uint8_t *again;
        size_t cap, len = 0;
        m.stamp_us = info2.stamp_us;
        m.seq = info2.seq;
        m.flags = info2.flags;
        cap = fgs_snapshot_bytes(&g, m.flags);
        FUZZ_CHECK(cap >= FGS_SNAPSHOT_HEADER_BYTES && cap - FGS_SNAPSHOT_HEADER_BYTES <= info2.payload_bytes);
        again = malloc(cap);
        if (again == NULL) {
            abort();
        }
        FUZZ_CHECK(fgs_snapshot_write(&g, &m, again, cap, &len) == FGS_OK);
        FUZZ_CHECK(len == cap);
        FUZZ_CHECK(memcmp(again + 12, buf + 12, 12) == 0); /* flags, width, height */
        FUZZ_CHECK(fgs_snapshot_restore(again, len, &g, NULL) == FGS_OK);
        {
            /* the written snapshot holds the same cells */
            fgs_grid g2;
            fgs_snapshot_info i3;
            uint8_t *mem2;
            int32_t x, y;
            FUZZ_CHECK(fgs_snapshot_peek(again, len, &i3) == FGS_OK);
            mem2 = malloc(i3.grid_bytes);
            if (mem2 == NULL) {
                abort();
            }
            FUZZ_CHECK(fgs_snapshot_parse(again, len, &g2, mem2, i3.grid_bytes, NULL) == FGS_OK);
            for (y = info2.win_y; y < info2.win_y + info2.win_h; y++) {
                for (x = info2.win_x; x < info2.win_x + info2.win_w; x++) {
                    FUZZ_CHECK(fgs_grid_get(&g, x, y) == fgs_grid_get(&g2, x, y));
                }
            }
            free(mem2);
        }
        if (fgs_snapshot_restore(buf, n, &g, NULL) != FGS_OK) {
            /* only a geometry that did not survive the micrometre round trip may differ */
            FUZZ_CHECK(memcmp(again + 24, buf + 24, 24) != 0);
        }
        free(again);
    }
    free(mem);
    free(buf);
    return 0;
}

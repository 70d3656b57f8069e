/*
 * fgs_snapshot: a map snapshot format for fgs_grid (serialise / parse in
 * caller memory; no I/O, no allocation: tools/lib/snapshot_io.h does files).
 *
 * Layout, little-endian, FGS_SNAPSHOT_HEADER_BYTES (88) of header then the
 * payload:
 *    0  magic "FGSMAP" 0x1A 0x0A (8 bytes: the last two catch text-mode
 *       and truncating transfers, as PNG's do)
 *    8  u16 version (FGS_SNAPSHOT_VERSION, 2)  10  u16 header bytes (88)
 *   12  u32 flags (FGS_SNAPSHOT_FIELD: the likelihood field is stored)
 *   16  i32 width, cells                        20  i32 height, cells (the grid's extent)
 *   24  u32 resolution, micrometres             28  u32 reserved, 0
 *   32  i64 origin x, micrometres               40  i64 origin y, micrometres
 *   48  i64 stamp_us (caller's: time of the last scan in the map)
 *   56  u32 sequence (caller's: save counter)   60  u32 payload bytes
 *   64  u32 CRC-32 of the payload
 *   68  i32 window x, 72 i32 window y, 76 i32 window width, 80 i32 window
 *       height (cells): the part of the extent stored, the seen box and
 *       FGS_GRID_FIELD_RADIUS around it (every cell and field byte outside
 *       is 0); 0 x 0 for an empty map
 *   84  u32 CRC-32 of bytes 0..83
 * Payload: the window's cells as one flat plane ((ww*wh+1)/2 bytes, two
 * 4-bit counters per byte, low nibble first, rows from the window's y; an
 * unused high nibble at the end must be 0), then, with FGS_SNAPSHOT_FIELD,
 * the window's field (ww*wh bytes). Without the field the loader
 * recomputes it from the occupied cells' centres (the sub-cell end points
 * the live field remembers are not kept: the difference is within a cell).
 * The grid's tiles are not part of the format: a loaded grid gets its own.
 * CRC-32 is the IEEE 802.3 / zlib one. Metres go as integer micrometres so
 * the file is the same for the float and the Q16.16 build.
 *
 * Version 1 (read, no longer written): a 72-byte header, the header CRC
 * at 68, no window: the payload is the whole extent.
 *
 * Usage (writing without a copy of the map: the header, then the payload
 * a chunk at a time):
 *   uint8_t hdr[FGS_SNAPSHOT_HEADER_BYTES], chunk[4096];
 *   fgs_snapshot_meta m = {stamp_us, seq, FGS_SNAPSHOT_FIELD};
 *   fgs_snapshot_header(&grid, &m, hdr);  // write hdr, then:
 *   for (at = 0; at < total - sizeof hdr; at += k) fgs_snapshot_payload(&grid, m.flags, at, chunk, k);
 * (total = fgs_snapshot_bytes(&grid, m.flags)), or into one buffer:
 * fgs_snapshot_write(&grid, &m, buf, cap, &len).
 * Reading:
 *   fgs_snapshot_info info;
 *   if (fgs_snapshot_peek(buf, n, &info) != FGS_OK) puts(fgs_snapshot_describe(buf, n));
 *   mem = ... info.grid_bytes ...;
 *   fgs_snapshot_parse(buf, n, &grid, mem, info.grid_bytes, &info);
 * fgs_snapshot_restore loads into an existing grid of the same geometry
 * (e.g. a fgs_slam's map) instead.
 *
 * Errors: FGS_ERR_ARG (NULL, grid geometry the format cannot hold),
 * FGS_ERR_SIZE (caller's buffer short), FGS_ERR_PROTO (not a snapshot, or
 * a header field out of its domain), FGS_ERR_UNSUPPORTED (newer version or
 * unknown flags), FGS_ERR_TRUNC (fewer bytes than the header announces),
 * FGS_ERR_CRC (header or payload damaged), FGS_ERR_STATE (restore: the
 * geometry differs), FGS_ERR_FULL (restore: the grid's pool has fewer free
 * tiles than the map needs). Nothing is written to a grid or its memory
 * unless the whole snapshot checked out, except that a restore that runs
 * out of tiles half way (the fields' stamps reach tiles no stored cell is
 * in) leaves the grid cleared. fgs_snapshot_describe names the first problem.
 */
#ifndef FGS_SNAPSHOT_H
#define FGS_SNAPSHOT_H

#include "common.h"
#include "grid.h"

#define FGS_SNAPSHOT_VERSION 2u
#define FGS_SNAPSHOT_HEADER_BYTES 88u
#define FGS_SNAPSHOT_FIELD 0x1u   /* flag: the field plane follows the cells */
#define FGS_SNAPSHOT_FLAGS_KNOWN 0x1u
/* Largest |origin| the format accepts: 1000 km, in micrometres. */
#define FGS_SNAPSHOT_MAX_ORIGIN_UM ((int64_t)1000000000000)

typedef struct fgs_snapshot_meta {
    int64_t stamp_us; /* stored as is */
    uint32_t seq;     /* stored as is */
    uint32_t flags;   /* FGS_SNAPSHOT_FIELD or 0 */
} fgs_snapshot_meta;

typedef struct fgs_snapshot_info {
    uint16_t version;
    uint32_t flags;
    int32_t width, height;       /* the extent */
    int32_t win_x, win_y, win_w, win_h; /* the stored window (version 1: the extent) */
    size_t header_bytes;         /* 88 (version 1: 72) */
    uint32_t resolution_um;
    int64_t origin_x_um, origin_y_um;
    fgs_real resolution_m;
    fgs_real origin_x, origin_y; /* metres */
    int64_t stamp_us;
    uint32_t seq;
    uint32_t payload_bytes;
    uint32_t payload_crc;
    size_t total_bytes;          /* header + payload */
    uint32_t tiles;              /* pool a new grid loads it in: the window's tiles and the fields' reach */
    size_t grid_bytes;           /* fgs_grid_tiled_bytes_needed(width, height, tiles) */
} fgs_snapshot_info;

/* CRC-32 (IEEE, reflected, as zlib's crc32): start with crc 0, feed pieces. */
FGS_API uint32_t fgs_snapshot_crc32(uint32_t crc, const uint8_t *bytes, size_t n);

/* Bytes of a snapshot of g with these flags (0 if g cannot be stored). */
FGS_API size_t fgs_snapshot_bytes(const fgs_grid *g, uint32_t flags);

/* The header for g (payload CRC computed over the window, in chunks on
 * the stack). */
FGS_API fgs_result fgs_snapshot_header(const fgs_grid *g, const fgs_snapshot_meta *meta,
                                       uint8_t out[FGS_SNAPSHOT_HEADER_BYTES]);
/* Bytes [offset, offset + n) of g's payload with these flags into out.
 * FGS_ERR_ARG past the payload's end. */
FGS_API fgs_result fgs_snapshot_payload(const fgs_grid *g, uint32_t flags, size_t offset, uint8_t *out, size_t n);
/* Header and payload into out (cap bytes). */
FGS_API fgs_result fgs_snapshot_write(const fgs_grid *g, const fgs_snapshot_meta *meta, uint8_t *out, size_t cap,
                                      size_t *out_len);

/* Checks the header (and that n covers the whole snapshot) without reading
 * the payload. */
FGS_API fgs_result fgs_snapshot_peek(const uint8_t *buf, size_t n, fgs_snapshot_info *info);
/* Checks everything, then initialises g over mem (bytes >= info.grid_bytes)
 * with the stored map. info may be NULL. Bytes after the snapshot are
 * ignored (info->total_bytes says where it ended). */
FGS_API fgs_result fgs_snapshot_parse(const uint8_t *buf, size_t n, fgs_grid *g, void *mem, size_t bytes,
                                      fgs_snapshot_info *info);
/* Like parse, into an initialised grid with the same width, height,
 * resolution and origin (to the micrometre); its previous content is
 * replaced. */
FGS_API fgs_result fgs_snapshot_restore(const uint8_t *buf, size_t n, fgs_grid *g, fgs_snapshot_info *info);
/* The first problem of buf as static English text ("ok" when it parses). */
FGS_API const char *fgs_snapshot_describe(const uint8_t *buf, size_t n);

#endif /* FGS_SNAPSHOT_H */

/* Map snapshots: header, CRC-32, checked parsing; see include/fgslam/snapshot.h. */
#include "fgslam/snapshot.h"

static const uint8_t magic[8] = {'F', 'G', 'S', 'M', 'A', 'P', 0x1A, 0x0A};

#define OFF_VERSION 8u
#define OFF_HEADER_BYTES 10u
#define OFF_FLAGS 12u
#define OFF_WIDTH 16u
#define OFF_HEIGHT 20u
#define OFF_RES 24u
#define OFF_RESERVED 28u
#define OFF_ORIGIN_X 32u
#define OFF_ORIGIN_Y 40u
#define OFF_STAMP 48u
#define OFF_SEQ 56u
#define OFF_PAYLOAD_BYTES 60u
#define OFF_PAYLOAD_CRC 64u
#define OFF_HEADER_CRC_V1 68u
#define OFF_WIN_X 68u /* version 2 */
#define OFF_WIN_Y 72u
#define OFF_WIN_W 76u
#define OFF_WIN_H 80u
#define OFF_HEADER_CRC 84u
#define HEADER_BYTES_V1 72u

/* Resolution the format takes: the grid's own minimum up to 1 km. */
#define RES_MIN_UM 1000u
#define RES_MAX_UM 1000000000u

/* |origin| the build can hold: Q16.16 ends at 32768 m. */
#if FGS_FIXED
#define ORIGIN_MAX_KM 30
#else
#define ORIGIN_MAX_KM 1000
#endif

/* ---- CRC-32 ------------------------------------------------------------------
 * Reflected 0xEDB88320, four bits at a time: a 64-byte table instead of 1 KiB. */
uint32_t fgs_snapshot_crc32(uint32_t crc, const uint8_t *bytes, size_t n)
{
    static const uint32_t t[16] = {0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u,
                                   0x4DB26158u, 0x5005713Cu, 0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
                                   0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu};
    size_t i;
    if (bytes == NULL) {
        return crc;
    }
    crc = ~crc;
    for (i = 0; i < n; i++) {
        crc ^= bytes[i];
        crc = (crc >> 4) ^ t[crc & 15u];
        crc = (crc >> 4) ^ t[crc & 15u];
    }
    return ~crc;
}

/* ---- little-endian fields ------------------------------------------------------ */
static void put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t *p, uint32_t v)
{
    int i;
    for (i = 0; i < 4; i++) {
        p[i] = (uint8_t)(v >> (8 * i));
    }
}

static void put_i64(uint8_t *p, int64_t v)
{
    uint64_t u = (uint64_t)v;
    int i;
    for (i = 0; i < 8; i++) {
        p[i] = (uint8_t)(u >> (8 * i));
    }
}

static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | ((uint16_t)p[1] << 8)); }

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static int64_t get_i64(const uint8_t *p)
{
    uint64_t u = 0;
    int i;
    for (i = 7; i >= 0; i--) {
        u = (u << 8) | p[i];
    }
    /* two's complement without implementation-defined conversion */
    if (u >> 63) {
        return -(int64_t)(~u) - 1;
    }
    return (int64_t)u;
}

/* ---- metres <-> micrometres -------------------------------------------------------
 * Whole metres, millimetres and micrometres apart: every step stays inside
 * Q16.16 in the fixed build and exact for decimal values in the float one. */
static bool real_to_um(fgs_real v, int64_t *um)
{
    fgs_real km, frac, mm_r, um_r;
    int32_t whole, mm, u;
    if (fgs_is_bad(v)) {
        return false;
    }
    km = FGS_DIV(v, FGS_I(1000));
    if (km > FGS_I(ORIGIN_MAX_KM) || km < -FGS_I(ORIGIN_MAX_KM)) {
        return false;
    }
    whole = FGS_TO_INT(v); /* floor: frac in [0, 1) */
    frac = v - FGS_I(whole);
    mm_r = FGS_MUL(frac, FGS_I(1000));
    mm = FGS_TO_INT(mm_r);
    um_r = FGS_MUL(mm_r - FGS_I(mm), FGS_I(1000)) + FGS_ONE / 2;
    u = FGS_TO_INT(um_r);
    *um = (int64_t)whole * 1000000 + (int64_t)mm * 1000 + u;
    return true;
}

static bool um_in_range(int64_t um)
{
    const int64_t lim = (int64_t)ORIGIN_MAX_KM * 1000000000;
    return um >= -lim && um <= lim;
}

static fgs_real um_to_real(int64_t um)
{
#if FGS_FIXED
    /* rounded in 64 bits (|um| <= 30 km: um * 2^16 < 2^51), so a Q16.16 value
     * survives real_to_um and back exactly (1 LSB = 15 um) */
    return (fgs_real)((um * 65536 + (um >= 0 ? 500000 : -500000)) / 1000000);
#else
    int32_t whole = (int32_t)(um / 1000000), rem = (int32_t)(um % 1000000); /* same sign */
    return FGS_I(whole) + FGS_DIV(FGS_I(rem / 1000), FGS_I(1000)) +
           FGS_DIV(FGS_DIV(FGS_I(rem % 1000), FGS_I(1000)), FGS_I(1000));
#endif
}

/* ---- geometry of a grid --------------------------------------------------------------- */
static size_t cells_bytes(int32_t w, int32_t h) { return ((size_t)w * (size_t)h + 1u) / 2u; }

static size_t payload_bytes(int32_t w, int32_t h, uint32_t flags)
{
    return cells_bytes(w, h) + ((flags & FGS_SNAPSHOT_FIELD) ? (size_t)w * (size_t)h : 0u);
}

typedef struct geometry {
    uint32_t res_um;
    int64_t ox_um, oy_um;
    int32_t wx, wy, ww, wh; /* window: what is stored */
} geometry;

static int32_t clamp_to(int32_t v, int32_t lo, int32_t hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* The seen box and the field's reach around it: every non-zero cell and
 * field byte of the grid lies inside. Empty when nothing was seen. */
static void window_of(const fgs_grid *g, geometry *out)
{
    if (g->seen_min_x > g->seen_max_x || g->seen_min_y > g->seen_max_y) {
        out->wx = out->wy = out->ww = out->wh = 0;
        return;
    }
    out->wx = clamp_to(g->seen_min_x - FGS_GRID_FIELD_RADIUS, 0, g->width - 1);
    out->wy = clamp_to(g->seen_min_y - FGS_GRID_FIELD_RADIUS, 0, g->height - 1);
    out->ww = clamp_to(g->seen_max_x + FGS_GRID_FIELD_RADIUS, 0, g->width - 1) - out->wx + 1;
    out->wh = clamp_to(g->seen_max_y + FGS_GRID_FIELD_RADIUS, 0, g->height - 1) - out->wy + 1;
}

static bool grid_geometry(const fgs_grid *g, geometry *out)
{
    int64_t res;
    if (g == NULL || g->dir == NULL || g->pool == NULL || fgs_grid_tiled_bytes_needed(g->width, g->height, 1) == 0 ||
        !real_to_um(g->resolution_m, &res) || res < RES_MIN_UM || res > RES_MAX_UM ||
        !real_to_um(g->origin_x, &out->ox_um) || !real_to_um(g->origin_y, &out->oy_um)) {
        return false;
    }
    out->res_um = (uint32_t)res;
    window_of(g, out);
    return true;
}

/* Tiles a grid needs to load a window: those of the window grown by the
 * coarse field's reach (FGS_GRID_FIELD_RADIUS coarse cells and the coarse
 * cell itself), which bounds what the fields' stamps reach. */
static uint32_t window_tiles(int32_t w, int32_t h, int32_t wx, int32_t wy, int32_t ww, int32_t wh)
{
    const int32_t m = FGS_GRID_COARSE * (FGS_GRID_FIELD_RADIUS + 1);
    int32_t x0, y0, x1, y1;
    if (ww <= 0 || wh <= 0) {
        return 1; /* a pool has at least one slot */
    }
    x0 = clamp_to(wx - m, 0, w - 1) >> FGS_GRID_TILE_SHIFT;
    y0 = clamp_to(wy - m, 0, h - 1) >> FGS_GRID_TILE_SHIFT;
    x1 = clamp_to(wx + ww - 1 + m, 0, w - 1) >> FGS_GRID_TILE_SHIFT;
    y1 = clamp_to(wy + wh - 1 + m, 0, h - 1) >> FGS_GRID_TILE_SHIFT;
    return (uint32_t)(x1 - x0 + 1) * (uint32_t)(y1 - y0 + 1);
}

/* ---- writing ------------------------------------------------------------------------------ */
size_t fgs_snapshot_bytes(const fgs_grid *g, uint32_t flags)
{
    geometry geo;
    if ((flags & ~FGS_SNAPSHOT_FLAGS_KNOWN) != 0 || !grid_geometry(g, &geo)) {
        return 0;
    }
    return FGS_SNAPSHOT_HEADER_BYTES + payload_bytes(geo.ww, geo.wh, flags);
}

fgs_result fgs_snapshot_payload(const fgs_grid *g, uint32_t flags, size_t offset, uint8_t *out, size_t n)
{
    geometry geo;
    size_t cb, cells, total, i;
    if (out == NULL || (flags & ~FGS_SNAPSHOT_FLAGS_KNOWN) != 0 || !grid_geometry(g, &geo)) {
        return FGS_ERR_ARG;
    }
    cells = (size_t)geo.ww * (size_t)geo.wh;
    cb = cells_bytes(geo.ww, geo.wh);
    total = payload_bytes(geo.ww, geo.wh, flags);
    if (offset > total || n > total - offset) {
        return FGS_ERR_ARG;
    }
    for (i = 0; i < n; i++) {
        size_t o = offset + i, k;
        if (o < cb) {
            uint8_t b = 0;
            int j;
            for (j = 0; j < 2; j++) {
                k = 2u * o + (size_t)j;
                if (k < cells) {
                    int32_t x = geo.wx + (int32_t)(k % (size_t)geo.ww), y = geo.wy + (int32_t)(k / (size_t)geo.ww);
                    b = (uint8_t)(b | (fgs_grid_get(g, x, y) << (4 * j)));
                }
            }
            out[i] = b;
        } else {
            k = o - cb;
            out[i] = fgs_grid_field(g, geo.wx + (int32_t)(k % (size_t)geo.ww), geo.wy + (int32_t)(k / (size_t)geo.ww));
        }
    }
    return FGS_OK;
}

/* CRC-32 of g's payload, a stack chunk at a time. */
static uint32_t payload_crc(const fgs_grid *g, uint32_t flags, size_t total)
{
    uint8_t chunk[256];
    uint32_t crc = 0;
    size_t at;
    for (at = 0; at < total; at += sizeof chunk) {
        size_t n = total - at < sizeof chunk ? total - at : sizeof chunk;
        (void)fgs_snapshot_payload(g, flags, at, chunk, n);
        crc = fgs_snapshot_crc32(crc, chunk, n);
    }
    return crc;
}

fgs_result fgs_snapshot_header(const fgs_grid *g, const fgs_snapshot_meta *meta,
                               uint8_t out[FGS_SNAPSHOT_HEADER_BYTES])
{
    geometry geo;
    uint8_t h[FGS_SNAPSHOT_HEADER_BYTES];
    size_t i, total;
    if (meta == NULL || out == NULL || (meta->flags & ~FGS_SNAPSHOT_FLAGS_KNOWN) != 0 || !grid_geometry(g, &geo)) {
        return FGS_ERR_ARG;
    }
    total = payload_bytes(geo.ww, geo.wh, meta->flags);
    for (i = 0; i < sizeof magic; i++) {
        h[i] = magic[i];
    }
    put_u16(h + OFF_VERSION, FGS_SNAPSHOT_VERSION);
    put_u16(h + OFF_HEADER_BYTES, FGS_SNAPSHOT_HEADER_BYTES);
    put_u32(h + OFF_FLAGS, meta->flags);
    put_u32(h + OFF_WIDTH, (uint32_t)g->width);
    put_u32(h + OFF_HEIGHT, (uint32_t)g->height);
    put_u32(h + OFF_RES, geo.res_um);
    put_u32(h + OFF_RESERVED, 0);
    put_i64(h + OFF_ORIGIN_X, geo.ox_um);
    put_i64(h + OFF_ORIGIN_Y, geo.oy_um);
    put_i64(h + OFF_STAMP, meta->stamp_us);
    put_u32(h + OFF_SEQ, meta->seq);
    put_u32(h + OFF_PAYLOAD_BYTES, (uint32_t)total);
    put_u32(h + OFF_PAYLOAD_CRC, payload_crc(g, meta->flags, total));
    put_u32(h + OFF_WIN_X, (uint32_t)geo.wx);
    put_u32(h + OFF_WIN_Y, (uint32_t)geo.wy);
    put_u32(h + OFF_WIN_W, (uint32_t)geo.ww);
    put_u32(h + OFF_WIN_H, (uint32_t)geo.wh);
    put_u32(h + OFF_HEADER_CRC, fgs_snapshot_crc32(0, h, OFF_HEADER_CRC));
    for (i = 0; i < sizeof h; i++) {
        out[i] = h[i];
    }
    return FGS_OK;
}

fgs_result fgs_snapshot_write(const fgs_grid *g, const fgs_snapshot_meta *meta, uint8_t *out, size_t cap,
                              size_t *out_len)
{
    size_t total;
    fgs_result r;
    if (out == NULL || out_len == NULL || meta == NULL) {
        return FGS_ERR_ARG;
    }
    total = fgs_snapshot_bytes(g, meta->flags);
    if (total == 0) {
        return FGS_ERR_ARG;
    }
    if (cap < total) {
        return FGS_ERR_SIZE;
    }
    if ((r = fgs_snapshot_header(g, meta, out)) != FGS_OK) {
        return r;
    }
    if ((r = fgs_snapshot_payload(g, meta->flags, 0, out + FGS_SNAPSHOT_HEADER_BYTES,
                                  total - FGS_SNAPSHOT_HEADER_BYTES)) != FGS_OK) {
        return r;
    }
    *out_len = total;
    return FGS_OK;
}

/* ---- reading ---------------------------------------------------------------------------------
 * One checker behind peek, parse, restore and describe: the code and the
 * reason of the first problem. deep: the payload too. */
static fgs_result check(const uint8_t *buf, size_t n, bool deep, fgs_snapshot_info *info, const char **why)
{
    fgs_snapshot_info in;
    uint32_t reserved;
    size_t i, need, hb;
    *why = "ok";
    if (buf == NULL) {
        *why = "no buffer";
        return FGS_ERR_ARG;
    }
    if (n == 0) {
        *why = "empty: no snapshot";
        return FGS_ERR_TRUNC;
    }
    for (i = 0; i < sizeof magic && i < n; i++) {
        if (buf[i] != magic[i]) {
            *why = "not a fgslam map snapshot (bad magic)";
            return FGS_ERR_PROTO;
        }
    }
    if (n < OFF_HEADER_BYTES + 2u) {
        *why = "truncated inside the header";
        return FGS_ERR_TRUNC;
    }
    in.version = get_u16(buf + OFF_VERSION);
    if (in.version == 0) {
        *why = "bad version 0";
        return FGS_ERR_PROTO;
    }
    if (in.version > FGS_SNAPSHOT_VERSION) {
        *why = "snapshot version newer than this build reads";
        return FGS_ERR_UNSUPPORTED;
    }
    hb = in.version == 1 ? HEADER_BYTES_V1 : FGS_SNAPSHOT_HEADER_BYTES;
    if (get_u16(buf + OFF_HEADER_BYTES) != hb) {
        *why = in.version == 1 ? "header length field is wrong for version 1" : "header length field is wrong for version 2";
        return FGS_ERR_PROTO;
    }
    if (n < hb) {
        *why = "truncated inside the header";
        return FGS_ERR_TRUNC;
    }
    if (fgs_snapshot_crc32(0, buf, hb - 4u) != get_u32(buf + hb - 4u)) {
        *why = "header damaged (CRC mismatch)";
        return FGS_ERR_CRC;
    }
    in.header_bytes = hb;
    in.flags = get_u32(buf + OFF_FLAGS);
    in.width = (int32_t)get_u32(buf + OFF_WIDTH);
    in.height = (int32_t)get_u32(buf + OFF_HEIGHT);
    in.resolution_um = get_u32(buf + OFF_RES);
    reserved = get_u32(buf + OFF_RESERVED);
    in.origin_x_um = get_i64(buf + OFF_ORIGIN_X);
    in.origin_y_um = get_i64(buf + OFF_ORIGIN_Y);
    in.stamp_us = get_i64(buf + OFF_STAMP);
    in.seq = get_u32(buf + OFF_SEQ);
    in.payload_bytes = get_u32(buf + OFF_PAYLOAD_BYTES);
    in.payload_crc = get_u32(buf + OFF_PAYLOAD_CRC);
    if ((in.flags & ~FGS_SNAPSHOT_FLAGS_KNOWN) != 0) {
        *why = "unknown flags (written by a newer build)";
        return FGS_ERR_UNSUPPORTED;
    }
    if (reserved != 0) {
        *why = "reserved header field is not 0";
        return FGS_ERR_PROTO;
    }
    if (fgs_grid_tiled_bytes_needed(in.width, in.height, 1) == 0) {
        *why = "map dimensions out of range (1..32768 cells a side)";
        return FGS_ERR_PROTO;
    }
    if (in.version == 1) {
        in.win_x = in.win_y = 0; /* version 1 stores the whole extent */
        in.win_w = in.width;
        in.win_h = in.height;
    } else {
        in.win_x = (int32_t)get_u32(buf + OFF_WIN_X);
        in.win_y = (int32_t)get_u32(buf + OFF_WIN_Y);
        in.win_w = (int32_t)get_u32(buf + OFF_WIN_W);
        in.win_h = (int32_t)get_u32(buf + OFF_WIN_H);
        if (in.win_x < 0 || in.win_y < 0 || in.win_w < 0 || in.win_h < 0 || in.win_x > in.width - in.win_w ||
            in.win_y > in.height - in.win_h || (in.win_w == 0) != (in.win_h == 0)) {
            *why = "stored window outside the map";
            return FGS_ERR_PROTO;
        }
    }
    in.tiles = window_tiles(in.width, in.height, in.win_x, in.win_y, in.win_w, in.win_h);
    in.grid_bytes = fgs_grid_tiled_bytes_needed(in.width, in.height, in.tiles);
    if (in.grid_bytes == 0) {
        *why = "map needs more tiles than a grid holds";
        return FGS_ERR_PROTO;
    }
    if (in.resolution_um < RES_MIN_UM || in.resolution_um > RES_MAX_UM) {
        *why = "resolution out of range (1 mm .. 1 km)";
        return FGS_ERR_PROTO;
    }
    if (!um_in_range(in.origin_x_um) || !um_in_range(in.origin_y_um)) {
        *why = "origin out of range for this build";
        return FGS_ERR_PROTO;
    }
    if (in.payload_bytes != payload_bytes(in.win_w, in.win_h, in.flags)) {
        *why = "payload length disagrees with the dimensions";
        return FGS_ERR_PROTO;
    }
    need = hb + (size_t)in.payload_bytes;
    if (n < need) {
        *why = "truncated: fewer bytes than the header announces";
        return FGS_ERR_TRUNC;
    }
    in.total_bytes = need;
    in.resolution_m = um_to_real((int64_t)in.resolution_um);
    in.origin_x = um_to_real(in.origin_x_um);
    in.origin_y = um_to_real(in.origin_y_um);
    if (deep) {
        const uint8_t *cells = buf + hb;
        size_t nc = (size_t)in.win_w * (size_t)in.win_h;
        if (fgs_snapshot_crc32(0, cells, in.payload_bytes) != in.payload_crc) {
            *why = "payload damaged (CRC mismatch)";
            return FGS_ERR_CRC;
        }
        if ((nc & 1u) && (cells[nc / 2u] & 0xF0u) != 0) {
            *why = "unused last nibble is not 0";
            return FGS_ERR_PROTO;
        }
    }
    if (info != NULL) {
        *info = in;
    }
    return FGS_OK;
}

fgs_result fgs_snapshot_peek(const uint8_t *buf, size_t n, fgs_snapshot_info *info)
{
    const char *why;
    return check(buf, n, false, info, &why);
}

const char *fgs_snapshot_describe(const uint8_t *buf, size_t n)
{
    const char *why;
    (void)check(buf, n, true, NULL, &why);
    return why;
}

/* Stored cells into a cleared grid through the public setter, which keeps
 * the field, the occupied count and the seen box consistent; then the
 * stored field, when there is one, replaces the recomputed one inside the
 * window (outside it both are 0). false when the grid ran out of tiles. */
static bool load(const uint8_t *buf, const fgs_snapshot_info *in, fgs_grid *g)
{
    const uint8_t *cells = buf + in->header_bytes;
    const uint8_t *field = cells + cells_bytes(in->win_w, in->win_h);
    uint32_t full = g->tiles_full;
    int32_t x, y;
    size_t idx = 0;
    for (y = 0; y < in->win_h; y++) {
        for (x = 0; x < in->win_w; x++, idx++) {
            uint8_t v = (uint8_t)((cells[idx >> 1] >> ((idx & 1u) * 4u)) & 0x0Fu);
            if (v != 0) {
                (void)fgs_grid_set(g, in->win_x + x, in->win_y + y, v);
            }
        }
    }
    if (in->flags & FGS_SNAPSHOT_FIELD) {
        idx = 0;
        for (y = 0; y < in->win_h; y++) {
            for (x = 0; x < in->win_w; x++, idx++) {
                (void)fgs_grid_set_field(g, in->win_x + x, in->win_y + y, field[idx]);
            }
        }
    }
    return g->tiles_full == full;
}

fgs_result fgs_snapshot_parse(const uint8_t *buf, size_t n, fgs_grid *g, void *mem, size_t bytes,
                              fgs_snapshot_info *info)
{
    fgs_snapshot_info in;
    fgs_pose origin;
    const char *why;
    fgs_result r;
    if (g == NULL || mem == NULL) {
        return FGS_ERR_ARG;
    }
    if ((r = check(buf, n, true, &in, &why)) != FGS_OK) {
        return r;
    }
    if (bytes < in.grid_bytes) {
        return FGS_ERR_SIZE;
    }
    origin.x = in.origin_x;
    origin.y = in.origin_y;
    origin.theta = 0;
    if ((r = fgs_grid_init_tiled(g, mem, bytes, in.width, in.height, in.tiles, in.resolution_m, &origin)) != FGS_OK) {
        return r; /* not reached: check() kept every field in the grid's domain */
    }
    (void)load(buf, &in, g); /* in.tiles covers every stamp: never short */
    if (info != NULL) {
        *info = in;
    }
    return FGS_OK;
}

/* Tiles holding a non-zero stored cell: what a restore needs at least
 * (the fields' stamps may reach a few more). Counted a band of tile rows
 * at a time, in a bit set of tile columns on the stack. */
static uint32_t tiles_with_cells(const uint8_t *buf, const fgs_snapshot_info *in)
{
    uint8_t cols[(FGS_GRID_MAX_SIDE / FGS_GRID_TILE + 7) / 8];
    const uint8_t *cells = buf + in->header_bytes;
    uint32_t count = 0;
    int32_t y = 0, x, band;
    size_t i;
    while (y < in->win_h) {
        band = (in->win_y + y) >> FGS_GRID_TILE_SHIFT;
        for (i = 0; i < sizeof cols; i++) {
            cols[i] = 0;
        }
        for (; y < in->win_h && ((in->win_y + y) >> FGS_GRID_TILE_SHIFT) == band; y++) {
            size_t idx = (size_t)y * (size_t)in->win_w;
            for (x = 0; x < in->win_w; x++, idx++) {
                if ((cells[idx >> 1] >> ((idx & 1u) * 4u)) & 0x0Fu) {
                    int32_t t = (in->win_x + x) >> FGS_GRID_TILE_SHIFT;
                    if (!(cols[t >> 3] & (1u << (t & 7)))) {
                        cols[t >> 3] = (uint8_t)(cols[t >> 3] | (1u << (t & 7)));
                        count++;
                    }
                }
            }
        }
    }
    return count;
}

fgs_result fgs_snapshot_restore(const uint8_t *buf, size_t n, fgs_grid *g, fgs_snapshot_info *info)
{
    fgs_snapshot_info in;
    geometry geo;
    const char *why;
    fgs_result r;
    if (g == NULL || !grid_geometry(g, &geo)) {
        return FGS_ERR_ARG;
    }
    if ((r = check(buf, n, true, &in, &why)) != FGS_OK) {
        return r;
    }
    if (in.width != g->width || in.height != g->height || in.resolution_um != geo.res_um ||
        in.origin_x_um != geo.ox_um || in.origin_y_um != geo.oy_um) {
        return FGS_ERR_STATE;
    }
    if (tiles_with_cells(buf, &in) > g->tiles) {
        return FGS_ERR_FULL;
    }
    fgs_grid_clear(g);
    if (!load(buf, &in, g)) {
        fgs_grid_clear(g); /* no half map */
        return FGS_ERR_FULL;
    }
    if (info != NULL) {
        *info = in;
    }
    return FGS_OK;
}

/* The keyframe store: array, spatial hash, thinning (see keyframes.h). */
#include "fgslam/keyframes.h"

#define ALIGN 8u

static size_t align_up(size_t n) { return (n + (ALIGN - 1u)) & ~(size_t)(ALIGN - 1u); }

/* Buckets: the power of two at or above the capacity. */
static uint32_t bucket_count(uint32_t capacity)
{
    uint32_t b = 16;
    while (b < capacity && b < (1u << 30)) b <<= 1;
    return b;
}

size_t fgs_kf_bytes_needed(uint32_t capacity)
{
    if (capacity == 0 || capacity > (1u << 28)) {
        return 0;
    }
    return ALIGN + align_up((size_t)capacity * sizeof(fgs_keyframe)) +
           align_up((size_t)capacity * sizeof(uint32_t)) + align_up((size_t)bucket_count(capacity) * sizeof(uint32_t)) +
           (size_t)capacity * FGS_MAX_BEAMS * sizeof(uint16_t);
}

fgs_result fgs_kf_init(fgs_kf_store *st, void *buf, size_t bytes, uint32_t capacity)
{
    size_t need = fgs_kf_bytes_needed(capacity);
    uint8_t *p = (uint8_t *)buf;
    uint32_t i;
    if (st == NULL || buf == NULL || need == 0) {
        return FGS_ERR_ARG;
    }
    if (bytes < need) {
        return FGS_ERR_SIZE;
    }
    p += (ALIGN - ((uintptr_t)p & (ALIGN - 1u))) & (ALIGN - 1u);
    st->kf = (fgs_keyframe *)(void *)p;
    p += align_up((size_t)capacity * sizeof(fgs_keyframe));
    st->next = (uint32_t *)(void *)p;
    p += align_up((size_t)capacity * sizeof(uint32_t));
    st->buckets = bucket_count(capacity);
    st->bucket = (uint32_t *)(void *)p;
    p += align_up((size_t)st->buckets * sizeof(uint32_t));
    for (i = 0; i < capacity; i++) {
        st->kf[i].range_mm = (uint16_t *)(void *)p;
        p += FGS_MAX_BEAMS * sizeof(uint16_t);
    }
    for (i = 0; i < st->buckets; i++) {
        st->bucket[i] = FGS_KF_NONE;
    }
    st->capacity = capacity;
    st->count = 0;
    st->thinned = 0;
    return FGS_OK;
}

uint32_t fgs_kf_count(const fgs_kf_store *st) { return st->count; }

fgs_keyframe *fgs_kf_at(const fgs_kf_store *st, uint32_t i) { return i < st->count ? &st->kf[i] : NULL; }

const fgs_keyframe *fgs_kf_newest(const fgs_kf_store *st) { return st->count ? &st->kf[st->count - 1] : NULL; }

uint32_t fgs_kf_find(const fgs_kf_store *st, uint32_t id)
{
    uint32_t lo = 0, hi = st->count;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (st->kf[mid].id < id) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    return lo < st->count && st->kf[lo].id == id ? lo : FGS_KF_NONE;
}

fgs_keyframe *fgs_kf_push(fgs_kf_store *st)
{
    if (st->count == st->capacity) {
        return NULL;
    }
    return &st->kf[st->count++];
}

static int32_t cell_of(fgs_real v)
{
    /* coordinates beyond +-2^20 cells share the edge cells: still correct,
     * only slower for such a (meaningless) map */
    fgs_real c = fgs_floor(FGS_DIV(v, FGS_KF_CELL_M));
    int32_t i = FGS_TO_INT(c);
    return i < -(1 << 20) ? -(1 << 20) : i > (1 << 20) ? (1 << 20) : i;
}

static uint32_t hash(const fgs_kf_store *st, int32_t cx, int32_t cy)
{
    uint32_t h = (uint32_t)cx * 73856093u ^ (uint32_t)cy * 19349663u;
    return (h ^ (h >> 15)) & (st->buckets - 1u);
}

static void link(fgs_kf_store *st, uint32_t i)
{
    uint32_t h = hash(st, cell_of(st->kf[i].pose.x), cell_of(st->kf[i].pose.y));
    st->next[i] = st->bucket[h];
    st->bucket[h] = i;
}

void fgs_kf_index_add(fgs_kf_store *st)
{
    if (st->count > 0) {
        link(st, st->count - 1);
    }
}

void fgs_kf_reindex(fgs_kf_store *st)
{
    uint32_t i;
    for (i = 0; i < st->buckets; i++) {
        st->bucket[i] = FGS_KF_NONE;
    }
    for (i = 0; i < st->count; i++) {
        link(st, i);
    }
}

void fgs_kf_query_start(const fgs_kf_store *st, const fgs_pose *at, fgs_real radius_m, fgs_kf_query *q)
{
    q->at = *at;
    q->radius_m = radius_m;
    q->cx0 = cell_of(at->x - radius_m);
    q->cx1 = cell_of(at->x + radius_m);
    q->cy0 = cell_of(at->y - radius_m);
    q->cy1 = cell_of(at->y + radius_m);
    q->cx = q->cx0;
    q->cy = q->cy0;
    q->link = st->bucket[hash(st, q->cx, q->cy)];
}

bool fgs_kf_query_next(const fgs_kf_store *st, fgs_kf_query *q, uint32_t *index)
{
    for (;;) {
        while (q->link != FGS_KF_NONE) {
            uint32_t i = q->link;
            const fgs_keyframe *k = &st->kf[i];
            q->link = st->next[i];
            /* a bucket holds other cells too (hash collisions): the cell
             * test keeps each keyframe to one visit */
            if (cell_of(k->pose.x) == q->cx && cell_of(k->pose.y) == q->cy &&
                fgs_hypot(k->pose.x - q->at.x, k->pose.y - q->at.y) <= q->radius_m) {
                *index = i;
                return true;
            }
        }
        if (q->cx < q->cx1) {
            q->cx++;
        } else if (q->cy < q->cy1) {
            q->cx = q->cx0;
            q->cy++;
        } else {
            return false;
        }
        q->link = st->bucket[hash(st, q->cx, q->cy)];
    }
}

enum { KEEP = 0, DROP = 1, PIN = 2 }; /* fgs_keyframe.thin during a pass */

/* Keyframe i is covered by `need` others, not dropped, within radius and
 * FGS_KF_THIN_ANGLE_RAD of it: then those are pinned (kept this pass, so
 * that what covers a dropped keyframe stays) and true. */
static bool covered(fgs_kf_store *st, uint32_t i, fgs_real radius, uint32_t need)
{
    fgs_kf_query q;
    uint32_t j, n = 0, by[FGS_KF_THIN_COVER];
    const fgs_keyframe *k = &st->kf[i];
    fgs_kf_query_start(st, &k->pose, radius, &q);
    while (n < need && fgs_kf_query_next(st, &q, &j)) {
        if (j != i && st->kf[j].thin != DROP &&
            fgs_abs(fgs_angle_wrap(st->kf[j].pose.theta - k->pose.theta)) <= FGS_KF_THIN_ANGLE_RAD) {
            by[n++] = j;
        }
    }
    if (n < need) return false;
    for (j = 0; j < n; j++) st->kf[by[j]].thin = PIN;
    return true;
}

uint32_t fgs_kf_thin(fgs_kf_store *st, uint32_t want, uint32_t keep_newest, fgs_graph *g)
{
    /* passes, mildest first: a place seen by FGS_KF_THIN_COVER others
     * within FGS_KF_THIN_RADIUS_M; then a path at twice, four times the
     * spacing (one neighbour kept within 2 or 4 x that radius: the laser
     * reaches metres, so the map the dropped one drew is drawn again) */
    static const uint8_t scale[3] = {1, 2, 4};
    static const uint8_t need[3] = {FGS_KF_THIN_COVER, 1, 1};
    uint32_t i, w = 0, done = 0, pass;
    fgs_pose carry = {0, 0, 0};
    bool carrying = false;
    if (st->count < keep_newest + 2) {
        return 0;
    }
    for (pass = 0; pass < 3 && done == 0; pass++) {
        for (i = 0; i < st->count; i++) {
            st->kf[i].thin = KEEP;
        }
        /* spread over the run: every stride-th candidate first, so that no
         * one place loses most of its keyframes, then the rest in order
         * (never the first keyframe: it anchors the map frame) */
        uint32_t stride = (st->count - keep_newest) / (want + 1), sweep;
        for (sweep = 0; sweep < 2; sweep++) {
            uint32_t by = sweep == 0 && stride > 1 ? stride : 1;
            for (i = by; done < want && i + keep_newest < st->count; i += by) {
                if (st->kf[i].thin == KEEP &&
                    covered(st, i, FGS_MUL(FGS_I(scale[pass]), FGS_KF_THIN_RADIUS_M), need[pass])) {
                    st->kf[i].thin = DROP;
                    done++;
                }
            }
        }
    }
    /* compact in one pass, swapping whole structs so that each keeps its
     * range storage; a successor takes over the chain edges dropped before it */
    for (i = 0; i < st->count; i++) {
        fgs_keyframe *k = &st->kf[i];
        if (k->thin == DROP) {
            uint32_t s = i + 1;
            while (st->kf[s].thin == DROP) s++; /* the newest is never dropped */
            if (g != NULL) {
                fgs_pose rel;
                fgs_pose_between(&k->pose, &st->kf[s].pose, &rel);
                fgs_graph_reanchor(g, k->id, st->kf[s].id, &rel);
            }
            if (carrying) {
                fgs_pose_compose(&carry, &k->rel_prev, &carry);
            } else {
                carry = k->rel_prev;
                carrying = true;
            }
            continue;
        }
        if (carrying) {
            fgs_pose_compose(&carry, &k->rel_prev, &k->rel_prev);
            carrying = false;
        }
        if (w != i) {
            fgs_keyframe t = st->kf[w];
            st->kf[w] = *k;
            *k = t;
        }
        w++;
    }
    st->count = w;
    if (done > 0) fgs_kf_reindex(st);
    st->thinned += done;
    return done;
}

void fgs_kf_scan(const fgs_keyframe *k, fgs_scan *out)
{
    uint16_t i;
    out->count = k->count;
    out->angle_min_rad = k->angle_min_rad;
    out->angle_step_rad = k->angle_step_rad;
    out->range_max_m = k->range_max_m;
    out->mount = k->mount;
    out->stamp_us = k->stamp_us;
    for (i = 0; i < k->count; i++) {
        out->range_mm[i] = k->range_mm[i];
    }
}

void fgs_kf_set_scan(fgs_keyframe *k, const fgs_scan *scan)
{
    uint16_t i;
    k->count = scan->count;
    k->angle_min_rad = scan->angle_min_rad;
    k->angle_step_rad = scan->angle_step_rad;
    k->range_max_m = scan->range_max_m;
    k->mount = scan->mount;
    k->stamp_us = scan->stamp_us;
    for (i = 0; i < scan->count; i++) {
        k->range_mm[i] = scan->range_mm[i];
    }
}

void fgs_kf_render_hits(const fgs_kf_store *st, uint32_t from, uint32_t to, const fgs_pose *center,
                        fgs_real radius_m, fgs_grid *g, fgs_scan *scratch)
{
    uint32_t i;
    if (to > st->count) to = st->count;
    for (i = from; i < to; i++) {
        const fgs_keyframe *k = &st->kf[i];
        if (radius_m > 0 && fgs_hypot(k->pose.x - center->x, k->pose.y - center->y) > radius_m) continue;
        fgs_kf_scan(k, scratch);
        fgs_grid_add_hits(g, &k->pose, scratch);
    }
}

void fgs_kf_local_map(const fgs_kf_store *st, uint32_t from, uint32_t to, const fgs_pose *center,
                      fgs_real radius_m, fgs_grid *g, fgs_scan *scratch)
{
    g->origin_x = center->x - FGS_MUL(FGS_I(g->width / 2), g->resolution_m);
    g->origin_y = center->y - FGS_MUL(FGS_I(g->height / 2), g->resolution_m);
    fgs_grid_clear(g);
    fgs_kf_render_hits(st, from, to, center, radius_m, g, scratch);
}

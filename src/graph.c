/* Pose graph: loop error distribution and Gauss-Seidel relaxation. */
#include "fgslam/graph.h"

void fgs_graph_init(fgs_graph *g) { g->count = 0; }

fgs_result fgs_graph_add(fgs_graph *g, uint32_t a, uint32_t b, const fgs_pose *z, fgs_real weight)
{
    fgs_result rc = FGS_OK;
    uint16_t i;
    if (g == NULL || z == NULL || a >= b || weight <= 0) {
        return FGS_ERR_ARG;
    }
    if (g->count == FGS_GRAPH_MAX_EDGES) {
        for (i = 1; i < g->count; i++) {
            g->edge[i - 1] = g->edge[i];
        }
        g->count--;
        rc = FGS_ERR_FULL;
    }
    g->edge[g->count].a = a;
    g->edge[g->count].b = b;
    g->edge[g->count].z = *z;
    g->edge[g->count].weight = weight;
    g->count++;
    return rc;
}

static void invert(const fgs_pose *z, fgs_pose *out);

void fgs_graph_reanchor(fgs_graph *g, uint32_t removed, uint32_t successor, const fgs_pose *rel)
{
    uint16_t i, w = 0;
    for (i = 0; i < g->count; i++) {
        fgs_graph_edge e = g->edge[i];
        if (e.a == removed) {
            /* b in successor's frame: rel^-1 (+) z */
            fgs_pose inv;
            invert(rel, &inv);
            fgs_pose_compose(&inv, &e.z, &e.z);
            e.a = successor;
        } else if (e.b == removed) {
            fgs_pose_compose(&e.z, rel, &e.z);
            e.b = successor;
        }
        if (e.a == e.b) continue;
        if (e.a > e.b) {
            uint32_t t = e.a;
            fgs_pose z;
            invert(&e.z, &z);
            e.a = e.b;
            e.b = t;
            e.z = z;
        }
        g->edge[w++] = e;
    }
    g->count = w;
}

#define ALIGN 8u
static size_t align_up(size_t n) { return (n + (ALIGN - 1u)) & ~(size_t)(ALIGN - 1u); }

size_t fgs_graph_nodes_bytes(uint32_t capacity)
{
    if (capacity == 0 || capacity > (1u << 28)) return 0;
    return ALIGN + 2 * align_up((size_t)capacity * sizeof(fgs_pose)) + align_up((size_t)capacity * sizeof(fgs_real)) +
           align_up((size_t)capacity * sizeof(uint32_t)) + align_up(((size_t)capacity + 1) * sizeof(uint32_t));
}

fgs_result fgs_graph_nodes_init(fgs_graph_nodes *n, void *buf, size_t bytes, uint32_t capacity)
{
    size_t need = fgs_graph_nodes_bytes(capacity);
    uint8_t *p = (uint8_t *)buf;
    if (n == NULL || buf == NULL || need == 0) return FGS_ERR_ARG;
    if (bytes < need) return FGS_ERR_SIZE;
    p += (ALIGN - ((uintptr_t)p & (ALIGN - 1u))) & (ALIGN - 1u);
    n->pose = (fgs_pose *)(void *)p;
    p += align_up((size_t)capacity * sizeof(fgs_pose));
    n->chain = (fgs_pose *)(void *)p;
    p += align_up((size_t)capacity * sizeof(fgs_pose));
    n->path_m = (fgs_real *)(void *)p;
    p += align_up((size_t)capacity * sizeof(fgs_real));
    n->id = (uint32_t *)(void *)p;
    p += align_up((size_t)capacity * sizeof(uint32_t));
    n->adj_start = (uint32_t *)(void *)p;
    n->capacity = capacity;
    n->count = 0;
    n->adj_start[0] = 0;
    return FGS_OK;
}

uint32_t fgs_graph_node(const fgs_graph_nodes *n, uint32_t id)
{
    uint32_t lo = 0, hi = n->count;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (n->id[mid] < id) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    return lo < n->count && n->id[lo] == id ? lo : FGS_GRAPH_NONE;
}

void fgs_graph_resolve(fgs_graph_nodes *n, fgs_graph *g)
{
    uint32_t i;
    uint16_t e;
    for (i = 0; i <= n->count; i++) n->adj_start[i] = 0;
    for (e = 0; e < g->count; e++) {
        fgs_graph_edge *ed = &g->edge[e];
        ed->ia = fgs_graph_node(n, ed->a);
        ed->ib = fgs_graph_node(n, ed->b);
        if (ed->ia == FGS_GRAPH_NONE || ed->ib == FGS_GRAPH_NONE) {
            ed->ia = ed->ib = FGS_GRAPH_NONE;
            continue;
        }
        n->adj_start[ed->ia + 1]++;
        n->adj_start[ed->ib + 1]++;
    }
    for (i = 0; i < n->count; i++) n->adj_start[i + 1] += n->adj_start[i];
    /* fill: adj_start[i] walks up while filling, then is shifted back */
    for (e = 0; e < g->count; e++) {
        const fgs_graph_edge *ed = &g->edge[e];
        if (ed->ia == FGS_GRAPH_NONE) continue;
        g->adj[n->adj_start[ed->ia]++] = e;
        g->adj[n->adj_start[ed->ib]++] = e;
    }
    for (i = n->count; i > 0; i--) n->adj_start[i] = n->adj_start[i - 1];
    n->adj_start[0] = 0;
}

void fgs_graph_distribute(fgs_graph_nodes *n, uint32_t ia, uint32_t ib, const fgs_pose *target)
{
    fgs_pose prev_old, cur, rel, end;
    fgs_real total, dth, dx, dy;
    uint32_t i;
    if (ib <= ia || ib >= n->count) {
        return;
    }
    total = n->path_m[ib] - n->path_m[ia];
    if (total <= FGS_R(0.001)) {
        total = FGS_R(0.001);
    }
    /* rotation: each step turns by its share of the heading error */
    dth = fgs_angle_wrap(target->theta - n->pose[ib].theta);
    prev_old = n->pose[ia];
    cur = n->pose[ia];
    for (i = ia + 1; i <= ib; i++) {
        fgs_real share = FGS_DIV(n->path_m[i] - n->path_m[i - 1], total);
        fgs_pose_between(&prev_old, &n->pose[i], &rel);
        prev_old = n->pose[i];
        rel.theta += FGS_MUL(share, dth);
        fgs_pose_compose(&cur, &rel, &cur);
        n->pose[i] = cur;
    }
    /* translation: what is left, in proportion to the path */
    end = n->pose[ib];
    dx = target->x - end.x;
    dy = target->y - end.y;
    for (i = ia + 1; i <= ib; i++) {
        fgs_real f = FGS_DIV(n->path_m[i] - n->path_m[ia], total);
        n->pose[i].x += FGS_MUL(f, dx);
        n->pose[i].y += FGS_MUL(f, dy);
    }
    n->pose[ib].theta = fgs_angle_wrap(target->theta);
}

/* The inverse of a relative pose: a in b's frame when z is b in a's. */
static void invert(const fgs_pose *z, fgs_pose *out)
{
    fgs_pose zero = {0, 0, 0};
    fgs_pose_between(z, &zero, out);
}

typedef struct acc {
    fgs_real w, th, x, y;
} acc;

static void add_angle(acc *a, fgs_real w, fgs_real cur, fgs_real pred)
{
    a->w += w;
    a->th += FGS_MUL(w, fgs_angle_wrap(pred - cur));
}

/* What edge ed predicts for node i's pose (i is one of its ends). */
static void edge_predict(const fgs_graph_nodes *n, const fgs_graph_edge *ed, uint32_t i, fgs_pose *p)
{
    if (ed->ib == i) {
        fgs_pose_compose(&n->pose[ed->ia], &ed->z, p);
    } else {
        fgs_pose inv;
        invert(&ed->z, &inv);
        fgs_pose_compose(&n->pose[ed->ib], &inv, p);
    }
}

fgs_real fgs_graph_sweep(fgs_graph_nodes *n, const fgs_graph *g)
{
    fgs_real worst = 0;
    uint32_t i, k;
    for (i = 1; i < n->count; i++) {
        acc a = {0, 0, 0, 0};
        fgs_pose p, inv;
        fgs_real th = n->pose[i].theta;
        /* angles */
        fgs_pose_compose(&n->pose[i - 1], &n->chain[i], &p);
        add_angle(&a, FGS_ONE, th, p.theta);
        if (i + 1 < n->count) {
            invert(&n->chain[i + 1], &inv);
            fgs_pose_compose(&n->pose[i + 1], &inv, &p);
            add_angle(&a, FGS_ONE, th, p.theta);
        }
        for (k = n->adj_start[i]; k < n->adj_start[i + 1]; k++) {
            const fgs_graph_edge *ed = &g->edge[g->adj[k]];
            edge_predict(n, ed, i, &p);
            add_angle(&a, ed->weight, th, p.theta);
        }
        n->pose[i].theta = fgs_angle_wrap(th + FGS_DIV(a.th, a.w));
        /* positions, with the new angle */
        a.w = 0;
        fgs_pose_compose(&n->pose[i - 1], &n->chain[i], &p);
        a.w += FGS_ONE;
        a.x = p.x;
        a.y = p.y;
        if (i + 1 < n->count) {
            invert(&n->chain[i + 1], &inv);
            fgs_pose_compose(&n->pose[i + 1], &inv, &p);
            a.w += FGS_ONE;
            a.x += p.x;
            a.y += p.y;
        }
        for (k = n->adj_start[i]; k < n->adj_start[i + 1]; k++) {
            const fgs_graph_edge *ed = &g->edge[g->adj[k]];
            edge_predict(n, ed, i, &p);
            a.w += ed->weight;
            a.x += FGS_MUL(ed->weight, p.x);
            a.y += FGS_MUL(ed->weight, p.y);
        }
        {
            fgs_real nx = FGS_DIV(a.x, a.w), ny = FGS_DIV(a.y, a.w);
            fgs_real d = fgs_abs(nx - n->pose[i].x) + fgs_abs(ny - n->pose[i].y);
            if (d > worst) worst = d;
            n->pose[i].x = nx;
            n->pose[i].y = ny;
        }
    }
    return worst;
}

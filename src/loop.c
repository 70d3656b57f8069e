/* Loop closure: detection, verification, correction, rebuild (see loop.h). */
#include "slam_loop.h"

#define LOOP_BASINS 8

void fgs_loop_config_default(fgs_loop_config *cfg)
{
    cfg->enabled = true;
    cfg->detector = FGS_LOOP_DETECT_GEOMETRIC;
    cfg->correction = FGS_LOOP_CORRECT_GRAPH;
    cfg->min_gap = 30;
    cfg->min_path_m = FGS_R(8.0);
    cfg->reach_m = FGS_R(0.5);
    cfg->reach_per_m = FGS_R(0.03);
    cfg->reach_max_m = FGS_R(5.0);
    cfg->search_rad = FGS_DEG(10.0);
    cfg->verify_every = 2;
    cfg->verify_after_ok = 20;
    cfg->render_keyframes = 12;
    cfg->render_radius_m = FGS_R(6.0);
    cfg->min_match = FGS_R(0.7);
    cfg->confirm_slack = FGS_R(0.1);
    cfg->ambiguity = FGS_R(0.97);
    cfg->agree_m = FGS_R(0.10);
    cfg->agree_rad = FGS_DEG(2.0);
    cfg->min_correction_m = FGS_R(0.08);
    cfg->min_correction_rad = FGS_DEG(0.8);
    cfg->weight = FGS_I(2);
    cfg->joint_keyframes = 6;
    cfg->min_self_constraint = FGS_R(0.2);
    cfg->joint_gain = FGS_R(0.0);
    cfg->sweeps = 20;
    cfg->sweeps_per_step = 4;
    cfg->rebuild_per_step = 40;
    cfg->rebuild_near_m = FGS_R(15.0);
    cfg->snap_m = FGS_R(0.2);
    cfg->snap_max_rad = FGS_DEG(10.0);
    cfg->snap_push_margin = FGS_R(0.0);
    cfg->snap_min_match = FGS_R(0.5);
    cfg->snap_gain = FGS_R(0.2);
}

void fgs_slam_keyframe_scan(const fgs_keyframe *k, fgs_scan *out)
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

void fgs_slam_loop_init(fgs_slam *s)
{
    fgs_slam_loop *L = &s->loop;
    fgs_pose o = {0, 0, 0};
    fgs_graph_init(&L->graph);
    L->phase = FGS_LOOP_IDLE;
    L->pending = false;
    L->last_verify = 0;
    L->stats.candidates = L->stats.accepted = L->stats.rejected_weak = 0;
    L->stats.rejected_ambiguous = L->stats.rejected_disagree = L->stats.corrections = 0;
    fgs_grid_init(&L->local, L->local_mem, sizeof L->local_mem, FGS_LOOP_MAP_CELLS, FGS_LOOP_MAP_CELLS,
                  s->cfg.resolution_m, &o);
}

static fgs_keyframe *kf_by_index(fgs_slam *s, uint16_t i) { return (fgs_keyframe *)fgs_slam_keyframe(s, i); }

static fgs_keyframe *kf_by_id(fgs_slam *s, uint32_t id)
{
    const fgs_keyframe *oldest = fgs_slam_keyframe(s, 0);
    if (oldest == NULL || id < oldest->id || id - oldest->id >= s->kf_count) {
        return NULL;
    }
    return kf_by_index(s, (uint16_t)(id - oldest->id));
}

static fgs_real dist(const fgs_pose *a, const fgs_pose *b) { return fgs_hypot(a->x - b->x, a->y - b->y); }

static fgs_real reach(const fgs_loop_config *c, fgs_real travel)
{
    fgs_real r = c->reach_m + FGS_MUL(c->reach_per_m, travel);
    return r > c->reach_max_m ? c->reach_max_m : r;
}

/* Geometric candidate: the nearest old keyframe within reach. */
static int32_t geometric_candidate(fgs_slam *s, const fgs_keyframe *now)
{
    const fgs_loop_config *c = &s->cfg.loop;
    int32_t best = -1;
    fgs_real best_d = 0;
    uint16_t i;
    for (i = 0; i + c->min_gap + 1 < s->kf_count; i++) {
        const fgs_keyframe *k = fgs_slam_keyframe(s, i);
        fgs_real travel = now->path_m - k->path_m, d;
        if (travel < c->min_path_m) continue;
        d = dist(&k->pose, &now->pose);
        if (d < reach(c, travel) && (best < 0 || d < best_d)) {
            best = i;
            best_d = d;
        }
    }
    return best;
}

/* The thesis' detector: heading sum since node m in (250, 300] deg, then
 * the distance to m falling over the last three keyframes. */
static int32_t heading_candidate(fgs_slam *s, const fgs_keyframe *now)
{
    const fgs_loop_config *c = &s->cfg.loop;
    const fgs_real lo = FGS_DEG(250.0), hi = FGS_DEG(300.0);
    int32_t i;
    if (s->kf_count < 4) return -1;
    for (i = (int32_t)s->kf_count - 2; i >= 0; i--) {
        const fgs_keyframe *m = fgs_slam_keyframe(s, (uint16_t)i);
        fgs_real sum = fgs_abs(now->heading_sum_rad - m->heading_sum_rad);
        if (sum > lo && sum <= hi) {
            const fgs_keyframe *p1 = fgs_slam_keyframe(s, (uint16_t)(s->kf_count - 2));
            const fgs_keyframe *p2 = fgs_slam_keyframe(s, (uint16_t)(s->kf_count - 3));
            fgs_real d0 = dist(&now->pose, &m->pose), d1 = dist(&p1->pose, &m->pose), d2 = dist(&p2->pose, &m->pose);
            if (d0 < d1 && d1 < d2 && d0 < c->reach_max_m && now->path_m - m->path_m >= c->min_path_m) {
                return i;
            }
            return -1; /* the most recent possibly-closing node decides */
        }
    }
    return -1;
}

/* Empties the loop's local map and centres it at c. */
static void local_at(fgs_slam *s, const fgs_pose *c)
{
    fgs_real half = FGS_MUL(FGS_I(FGS_LOOP_MAP_CELLS / 2), s->cfg.resolution_m);
    s->loop.local.origin_x = c->x - half;
    s->loop.local.origin_y = c->y - half;
    fgs_grid_clear(&s->loop.local);
}

void fgs_slam_render_recent(fgs_slam *s, const fgs_pose *center, uint16_t skip, uint16_t count)
{
    fgs_slam_loop *L = &s->loop;
    uint16_t i;
    local_at(s, center);
    for (i = skip; i < skip + count && i < s->kf_count; i++) {
        const fgs_keyframe *k = fgs_slam_keyframe(s, (uint16_t)(s->kf_count - 1 - i));
        fgs_slam_keyframe_scan(k, &L->scan);
        fgs_grid_add_hits(&L->local, &k->pose, &L->scan);
    }
}

/* Local map of the old keyframes around index ci (never the recent ones). */
static void render_local(fgs_slam *s, uint16_t ci, uint16_t limit)
{
    fgs_slam_loop *L = &s->loop;
    const fgs_loop_config *c = &s->cfg.loop;
    const fgs_keyframe *j = fgs_slam_keyframe(s, ci);
    int32_t lo = (int32_t)ci - c->render_keyframes, hi = (int32_t)ci + c->render_keyframes, i;
    local_at(s, &j->pose);
    if (lo < 0) lo = 0;
    if (hi >= (int32_t)limit) hi = (int32_t)limit - 1;
    for (i = lo; i <= hi; i++) {
        const fgs_keyframe *k = fgs_slam_keyframe(s, (uint16_t)i);
        if (dist(&k->pose, &j->pose) > c->render_radius_m) continue;
        fgs_slam_keyframe_scan(k, &L->scan);
        fgs_grid_add_hits(&L->local, &k->pose, &L->scan);
    }
}

/* Search the scan in the local map around `around`: coarse sweep, then GA.
 * Returns false when the sweep found nothing. */
static bool search_local(fgs_slam *s, const fgs_scan *scan, const fgs_pose *around, fgs_real radius,
                         fgs_real half_angle, fgs_pose *best, fgs_real *match, bool *ambiguous)
{
    fgs_slam_loop *L = &s->loop;
    fgs_fitness_sweep_config sw;
    fgs_pose basins[LOOP_BASINS];
    int32_t bf[LOOP_BASINS];
    size_t nb = 0, n = 0, i, k;
    fgs_ga_result res;
    fgs_fitness_prepare_coarse(&s->coarse, &L->local, scan, fgs_slam_stride(scan, s->cfg.recover_beams));
    sw.radius_m = radius;
    sw.step_m = FGS_MUL(s->cfg.resolution_m, FGS_I(FGS_GRID_COARSE));
    sw.half_angle_rad = half_angle;
    sw.angle_step_rad = FGS_DEG(3.0);
    if (fgs_fitness_sweep(&s->coarse, around, &sw, basins, bf, LOOP_BASINS, &nb) != FGS_OK || nb == 0 ||
        bf[0] <= 0) {
        return false;
    }
    *ambiguous = false;
    for (i = 0; i < nb; i++) {
        for (k = 0; k < FGS_GA_MAX_POP / 2 / LOOP_BASINS; k++) {
            fgs_pose p = basins[i];
            if (k > 0) {
                fgs_slam_jitter(s, &basins[i], sw.step_m / 2, sw.angle_step_rad / 2, &p);
            }
            s->samples[n++] = p;
        }
    }
    fgs_fitness_prepare(&s->fitness, &L->local, scan, fgs_slam_stride(scan, s->cfg.fitness_beams));
    if (fgs_ga_run(&s->cfg.ga, &s->ga, s->samples, n, fgs_slam_fitness_cb, &s->fitness, &s->rng, &res) != FGS_OK) {
        return false;
    }
    *best = res.best;
    *match = fgs_fitness_match(&s->fitness, &res.best);
    /* ambiguity on the full fitness: the best other basin, polished, must
     * score clearly below the winner */
    for (i = 0; i < nb; i++) {
        fgs_real dth = fgs_abs(fgs_angle_wrap(basins[i].theta - res.best.theta));
        if (dist(&basins[i], &res.best) > FGS_R(0.4) || dth > FGS_DEG(8.0)) {
            fgs_ga_config one = s->cfg.ga;
            fgs_ga_result alt;
            one.islands = 1;
            one.island_generations = 0;
            one.max_generations = 2;
            if (fgs_ga_run(&one, &s->ga, &basins[i], 1, fgs_slam_fitness_cb, &s->fitness, &s->rng, &alt) ==
                    FGS_OK &&
                (int64_t)alt.best_fitness * 100 >=
                    (int64_t)res.best_fitness * FGS_TO_INT(FGS_MUL(s->cfg.loop.ambiguity, FGS_I(100)))) {
                *ambiguous = true;
            }
            break; /* basins come best first: the first far one is the rival */
        }
    }
    return true;
}

/* Copies the keyframe poses into the relaxation nodes (oldest first). */
static void load_nodes(fgs_slam *s)
{
    fgs_graph_nodes *n = &s->loop.nodes;
    uint16_t first = s->kf_count > FGS_GRAPH_MAX_NODES ? (uint16_t)(s->kf_count - FGS_GRAPH_MAX_NODES) : 0, i;
    n->count = (uint16_t)(s->kf_count - first);
    for (i = 0; i < n->count; i++) {
        const fgs_keyframe *k = fgs_slam_keyframe(s, (uint16_t)(first + i));
        if (i == 0) n->first_id = k->id;
        n->pose[i] = k->pose;
        n->chain[i] = k->rel_prev;
        n->path_m[i] = k->path_m;
    }
}

/* Writes the relaxed nodes back; keyframes registered since the nodes were
 * loaded move with the newest node. */
static void store_nodes(fgs_slam *s)
{
    fgs_graph_nodes *n = &s->loop.nodes;
    uint32_t last_id = n->first_id + n->count - 1;
    fgs_keyframe *last = kf_by_id(s, last_id);
    fgs_pose old_last, rel;
    uint16_t i;
    if (last == NULL) return;
    old_last = last->pose;
    for (i = 0; i < n->count; i++) {
        fgs_keyframe *k = kf_by_id(s, n->first_id + i);
        if (k != NULL) k->pose = n->pose[i];
    }
    for (i = 0; i < s->kf_count; i++) {
        fgs_keyframe *k = kf_by_index(s, i);
        if (k->id > last_id) {
            fgs_pose_between(&old_last, &k->pose, &rel);
            fgs_pose_compose(&n->pose[n->count - 1], &rel, &k->pose);
        }
    }
    fgs_pose_between(&old_last, &s->pose, &rel);
    fgs_pose_compose(&n->pose[n->count - 1], &rel, &s->pose);
}

/* Re-adds up to `budget` keyframes: first those near the robot (where the
 * next scans are matched), then the rest, newest first in each pass.
 * Returns true when done. */
static bool rebuild_slice(fgs_slam *s, uint32_t budget)
{
    fgs_slam_loop *L = &s->loop;
    const fgs_keyframe *oldest = fgs_slam_keyframe(s, 0);
    const fgs_real near2 = FGS_MUL(s->cfg.loop.rebuild_near_m, s->cfg.loop.rebuild_near_m);
    uint32_t added = 0, looked = 0;
    while (added < budget && looked < 16u * budget) {
        fgs_keyframe *k;
        if (L->rebuild_last_id < oldest->id || L->rebuild_last_id == UINT32_MAX) {
            if (L->rebuild_pass == 1) {
                L->phase = FGS_LOOP_IDLE;
                return true;
            }
            L->rebuild_pass = 1;
            L->rebuild_last_id = L->rebuild_top_id;
            continue;
        }
        k = kf_by_id(s, L->rebuild_last_id);
        looked++;
        if (k != NULL) {
            fgs_real dx = k->pose.x - L->rebuild_center.x, dy = k->pose.y - L->rebuild_center.y;
            bool near = FGS_MUL(dx, dx) + FGS_MUL(dy, dy) <= near2;
            if (near == (L->rebuild_pass == 0)) {
                fgs_slam_keyframe_scan(k, &L->scan);
                fgs_grid_add_scan(&s->grid, &k->pose, &L->scan, NULL);
                added++;
            }
        }
        L->rebuild_last_id = L->rebuild_last_id == 0 ? UINT32_MAX : L->rebuild_last_id - 1;
    }
    return false;
}

/* Clears the grid and re-adds the first slice at once: the next scan is
 * matched against the keyframes around the robot, never an empty map. */
static void start_rebuild(fgs_slam *s)
{
    fgs_slam_loop *L = &s->loop;
    const fgs_keyframe *newest = fgs_slam_keyframe(s, (uint16_t)(s->kf_count - 1));
    fgs_grid_clear(&s->grid);
    L->rebuild_top_id = newest->id;
    L->rebuild_last_id = newest->id;
    L->rebuild_pass = 0;
    L->rebuild_center = s->pose;
    L->phase = FGS_LOOP_REBUILD;
    rebuild_slice(s, s->cfg.loop.rebuild_per_step);
}

/* The thesis' backward correction of one loop node: a GA from the node's
 * remembered terminating generation (moved with the node by the spread),
 * against a local map of its loop neighbours. */
static void backward_one(fgs_slam *s, uint16_t c)
{
    fgs_slam_loop *L = &s->loop;
    fgs_graph_nodes *n = &L->nodes;
    fgs_keyframe *k = kf_by_id(s, n->first_id + c);
    fgs_ga_result res;
    size_t m = 0, e;
    int32_t i;
    if (k == NULL || k->elite_count == 0) return;
    local_at(s, &n->pose[c]);
    for (i = (int32_t)c - 4; i <= (int32_t)c + 4; i++) {
        fgs_keyframe *o;
        if (i < 0 || i >= (int32_t)n->count || i == (int32_t)c) continue;
        o = kf_by_id(s, n->first_id + (uint32_t)i);
        if (o == NULL) continue;
        fgs_slam_keyframe_scan(o, &L->scan);
        fgs_grid_add_hits(&L->local, &n->pose[i], &L->scan);
    }
    /* the remembered generation, carried along by the node's correction */
    for (e = 0; e < k->elite_count && m < FGS_GA_MAX_POP; e++) {
        fgs_pose rel;
        fgs_pose_between(&k->pose, &k->elite[e].pose, &rel);
        fgs_pose_compose(&n->pose[c], &rel, &s->samples[m++]);
    }
    while (m < 48) {
        fgs_slam_jitter(s, &n->pose[c], FGS_R(0.05), FGS_DEG(1.0), &s->samples[m++]);
    }
    fgs_slam_keyframe_scan(k, &L->scan);
    fgs_fitness_prepare(&s->fitness, &L->local, &L->scan, fgs_slam_stride(&L->scan, s->cfg.fitness_beams));
    if (fgs_ga_run(&s->cfg.ga, &s->ga, s->samples, m, fgs_slam_fitness_cb, &s->fitness, &s->rng, &res) == FGS_OK &&
        fgs_fitness_match(&s->fitness, &res.best) >= s->cfg.loop.min_match) {
        n->pose[c] = res.best;
    }
}

/* One bounded slice of the phase under way. */
static void advance_once(fgs_slam *s, bool finish)
{
    fgs_slam_loop *L = &s->loop;
    const fgs_loop_config *c = &s->cfg.loop;
    uint16_t i;
    switch (L->phase) {
    case FGS_LOOP_RELAX:
        for (i = 0; (finish || i < c->sweeps_per_step) && L->sweeps_left > 0; i++) {
            fgs_real moved = fgs_graph_sweep(&L->nodes, &L->graph);
            L->sweeps_left--;
            if (moved < FGS_R(0.0005)) L->sweeps_left = 0;
        }
        if (L->sweeps_left == 0) {
            store_nodes(s);
            start_rebuild(s);
        }
        break;
    case FGS_LOOP_BACKWARD:
        if (L->cursor <= L->loop_from) {
            store_nodes(s);
            start_rebuild(s);
        } else {
            backward_one(s, L->cursor);
            L->cursor--;
        }
        break;
    case FGS_LOOP_REBUILD:
        rebuild_slice(s, finish ? UINT32_MAX : c->rebuild_per_step);
        break;
    case FGS_LOOP_IDLE:
        break;
    }
}

/* Bounded work per scan; with finish, every phase to its end (a loop, not
 * recursion: the stack bound stays static). */
static void advance(fgs_slam *s, bool finish)
{
    do {
        advance_once(s, finish);
    } while (finish && s->loop.phase != FGS_LOOP_IDLE);
}

static void accept(fgs_slam *s, const fgs_keyframe *old, const fgs_keyframe *now, const fgs_pose *corrected,
                   const fgs_pose *correction)
{
    fgs_slam_loop *L = &s->loop;
    const fgs_loop_config *c = &s->cfg.loop;
    fgs_pose z;
    fgs_pose_between(&old->pose, corrected, &z);
    fgs_graph_add(&L->graph, old->id, now->id, &z, c->weight);
    L->stats.accepted++;
    if (fgs_hypot(correction->x, correction->y) < c->min_correction_m &&
        fgs_abs(correction->theta) < c->min_correction_rad) {
        /* consistent already: the edge constrains later corrections, and
         * the map is known good here for a while */
        L->last_verify = now->id + c->verify_after_ok;
        return;
    }
    L->stats.corrections++;
    load_nodes(s);
    if (old->id < L->nodes.first_id) return;
    L->loop_from = (uint16_t)(old->id - L->nodes.first_id);
    L->loop_to = (uint16_t)(L->nodes.count - 1);
    /* nested loops: the path up to the newest node an earlier loop holds is
     * consistent already; spread this loop's error over the rest */
    {
        uint16_t e;
        for (e = 0; e + 1 < L->graph.count; e++) {
            const fgs_graph_edge *ed = &L->graph.edge[e];
            if (ed->b > old->id && ed->b < now->id && ed->b - L->nodes.first_id > L->loop_from &&
                ed->b >= L->nodes.first_id) {
                L->loop_from = (uint16_t)(ed->b - L->nodes.first_id);
            }
        }
    }
    fgs_graph_distribute(&L->nodes, L->loop_from, L->loop_to, corrected);
    if (c->correction == FGS_LOOP_CORRECT_BACKWARD) {
        L->phase = FGS_LOOP_BACKWARD;
        L->cursor = (uint16_t)(L->loop_to - 1); /* the newest node is the loop's anchor */
    } else {
        L->phase = FGS_LOOP_RELAX;
        L->sweeps_left = c->sweeps;
    }
}

/* Joint check of a world-frame correction D on the last keyframes (from the
 * first-th newest on, each on `beams` beams at most): their
 * mean match against the old keyframes' local map at D (+) pose, and at the
 * pose as it is. A true loop makes all of them fit better; a corridor or a
 * repeated room that fooled one scan rarely fools the others the same way. */
static void joint_match(fgs_slam *s, const fgs_pose *world, uint16_t first, uint16_t beams, fgs_real *with,
                        fgs_real *without)
{
    fgs_slam_loop *L = &s->loop;
    uint16_t n = 0, i;
    fgs_real a = 0, b = 0;
    for (i = first; i < first + s->cfg.loop.joint_keyframes && i < s->kf_count; i++) {
        const fgs_keyframe *k = fgs_slam_keyframe(s, (uint16_t)(s->kf_count - 1 - i));
        fgs_pose moved;
        fgs_slam_keyframe_scan(k, &L->scan);
        fgs_fitness_prepare(&s->fitness, &L->local, &L->scan, fgs_slam_stride(&L->scan, beams));
        fgs_pose_compose(world, &k->pose, &moved);
        a += fgs_fitness_match(&s->fitness, &moved);
        b += fgs_fitness_match(&s->fitness, &k->pose);
        n++;
    }
    *with = n ? FGS_DIV(a, FGS_I(n)) : 0;
    *without = n ? FGS_DIV(b, FGS_I(n)) : 0;
}

static bool agree(const fgs_loop_config *c, const fgs_pose *a, const fgs_pose *b)
{
    return fgs_hypot(a->x - b->x, a->y - b->y) <= c->agree_m &&
           fgs_abs(fgs_angle_wrap(a->theta - b->theta)) <= c->agree_rad;
}

/* How much the scan's fit to itself falls when it is shifted 0.3 m in the
 * worst of eight directions: near 0 in a featureless corridor (the scan
 * slides along its walls), whatever map it is matched against; such a scan
 * cannot place a loop, however well it seems to match. */
static fgs_real self_constraint(fgs_slam *s, const fgs_scan *scan, const fgs_pose *pose)
{
    fgs_slam_loop *L = &s->loop;
    static const int8_t dir[8][2] = {{2, 0}, {1, 1}, {0, 2}, {-1, 1}, {-2, 0}, {-1, -1}, {0, -2}, {1, -1}};
    fgs_real worst = FGS_ONE;
    int32_t f0;
    int k;
    local_at(s, pose);
    fgs_grid_add_hits(&L->local, pose, scan);
    fgs_fitness_prepare(&s->fitness, &L->local, scan, fgs_slam_stride(scan, s->cfg.fitness_beams));
    f0 = fgs_fitness_eval(&s->fitness, pose);
    if (f0 <= 0) return 0;
    for (k = 0; k < 8; k++) {
        fgs_pose p = *pose;
        fgs_real drop;
        /* 0.15 per unit: 0.3 m along the axes, 0.21 m on the diagonals */
        p.x += FGS_MUL(FGS_I(dir[k][0]), FGS_R(0.15));
        p.y += FGS_MUL(FGS_I(dir[k][1]), FGS_R(0.15));
        drop = fgs_ratio(f0 - fgs_fitness_eval(&s->fitness, &p), f0); /* scores pass 32767 */
        if (drop < worst) worst = drop;
    }
    return worst;
}

static void detect(fgs_slam *s, const fgs_scan *scan, fgs_slam_step_info *info)
{
    fgs_slam_loop *L = &s->loop;
    const fgs_loop_config *c = &s->cfg.loop;
    const fgs_keyframe *now = fgs_slam_keyframe(s, (uint16_t)(s->kf_count - 1));
    const fgs_keyframe *old;
    int32_t ci = -1;
    bool heading = false, ambiguous = false, next, confirming;
    fgs_pose corrected, correction, world;
    fgs_real match = 0;
    fgs_loop_event *ev = &info->loop;
    if (s->kf_count < c->min_gap + 2) return;
    if (!L->pending && (now->id < L->last_verify || now->id - L->last_verify < c->verify_every)) return;
    if (c->detector & FGS_LOOP_DETECT_GEOMETRIC) ci = geometric_candidate(s, now);
    if (ci < 0 && (c->detector & FGS_LOOP_DETECT_HEADING)) {
        ci = heading_candidate(s, now);
        heading = ci >= 0;
    }
    if (ci < 0) {
        L->pending = false;
        return;
    }
    old = fgs_slam_keyframe(s, (uint16_t)ci);
    L->stats.candidates++;
    L->last_verify = now->id;
    if (self_constraint(s, scan, &now->pose) < c->min_self_constraint) {
        ev->verdict = FGS_LOOP_REJECT_AMBIGUOUS;
        ev->scan_id = now->id;
        ev->matched_id = old->id;
        L->stats.rejected_ambiguous++;
        L->pending = false;
        return;
    }
    render_local(s, (uint16_t)ci, (uint16_t)(s->kf_count - c->min_gap));
    if (!search_local(s, scan, &now->pose, reach(c, now->path_m - old->path_m), c->search_rad, &corrected, &match,
                      &ambiguous)) {
        L->pending = false;
        return;
    }
    fgs_pose_between(&now->pose, &corrected, &correction);
    {
        /* agreement between consecutive scans is judged on the world-frame
         * transform corrected (+) now^-1: a drift moves both scans alike */
        fgs_pose inv, zero = {0, 0, 0};
        fgs_pose_between(&now->pose, &zero, &inv);
        fgs_pose_compose(&corrected, &inv, &world);
    }
    ev->scan_id = now->id;
    ev->matched_id = old->id;
    ev->correction = correction;
    ev->match = match;
    ev->heading_detector = heading;
    next = L->pending && L->pending_scan + 1 == now->id; /* the scan after a pending one */
    confirming = next && agree(c, &world, &L->pending_correction);
    /* the scan confirming a pending correction may match a little less: the
     * same correction found twice is evidence of its own */
    if (match < c->min_match - (confirming ? c->confirm_slack : 0)) {
        ev->verdict = FGS_LOOP_REJECT_WEAK;
        L->stats.rejected_weak++;
        L->pending = false;
    } else if (ambiguous) {
        ev->verdict = FGS_LOOP_REJECT_AMBIGUOUS;
        L->stats.rejected_ambiguous++;
        L->pending = false;
    } else if (!next) {
        ev->verdict = FGS_LOOP_PENDING;
        L->pending = true;
        L->pending_scan = now->id;
        L->pending_match = old->id;
        L->pending_correction = world;
    } else if (!confirming) {
        ev->verdict = FGS_LOOP_REJECT_DISAGREE;
        L->stats.rejected_disagree++;
        L->pending_scan = now->id; /* this one may be confirmed by the next */
        L->pending_correction = world;
    } else {
        fgs_real with, without;
        joint_match(s, &world, 0, s->cfg.fitness_beams, &with, &without);
        L->pending = false;
        if (with < c->min_match || with < without + c->joint_gain) {
            ev->verdict = FGS_LOOP_REJECT_WEAK;
            ev->match = with;
            L->stats.rejected_weak++;
        } else {
            ev->verdict = FGS_LOOP_ACCEPTED;
            ev->match = with;
            accept(s, old, now, &corrected, &correction);
        }
    }
}

/* The regular search jumped far from the odometry's prediction onto a
 * place keyframes at least min_gap back have mapped: the drift of the path
 * since then was corrected in one step. Keep the jump out of the chain (the
 * keyframe's chain edge is the odometry's motion), add the registered pose
 * as a loop edge to the nearest old keyframe, and correct as for a verified
 * loop. A push (motion the odometry missed, not drift) is left alone. */
static bool snapped(fgs_slam *s, const fgs_scan *scan, fgs_slam_step_info *info)
{
    const fgs_loop_config *c = &s->cfg.loop;
    fgs_slam_loop *L = &s->loop;
    fgs_keyframe *now, *prev;
    const fgs_keyframe *old = NULL;
    fgs_pose jump, registered;
    fgs_real best_d = 0, m_old;
    uint16_t i;
    if (c->snap_m <= 0 || s->kf_count < c->min_gap + 2) return false;
    now = kf_by_index(s, (uint16_t)(s->kf_count - 1));
    prev = kf_by_index(s, (uint16_t)(s->kf_count - 2));
    if (prev->id + 1 != now->id) return false;
    fgs_pose_between(&info->predicted, &now->pose, &jump);
    if (fgs_hypot(jump.x, jump.y) <= c->snap_m || fgs_abs(jump.theta) > c->snap_max_rad) return false;
    for (i = 0; i + c->min_gap + 1 < s->kf_count; i++) {
        const fgs_keyframe *k = fgs_slam_keyframe(s, i);
        fgs_real d = dist(&k->pose, &now->pose);
        if (now->path_m - k->path_m < c->min_path_m) continue;
        if (d < c->render_radius_m && (old == NULL || d < best_d)) {
            old = k;
            best_d = d;
        }
    }
    if (old == NULL) return false;
    /* drift, not a push: the scan still fits the recent keyframes where the
     * odometry put it (a push moved the robot away from them) */
    fgs_slam_render_recent(s, &now->pose, 1, c->render_keyframes);
    fgs_fitness_prepare(&s->fitness, &L->local, scan, fgs_slam_stride(scan, s->cfg.search_beams));
    if (fgs_fitness_match(&s->fitness, &info->predicted) + c->snap_push_margin <
        fgs_fitness_match(&s->fitness, &now->pose)) {
        return false;
    }
    /* and the old keyframes' own map explains the jump, for this scan and
     * (drift, not this step's odometry) for the keyframes before it too */
    render_local(s, (uint16_t)(old->id - fgs_slam_keyframe(s, 0)->id), (uint16_t)(s->kf_count - c->min_gap));
    fgs_fitness_prepare(&s->fitness, &L->local, scan, fgs_slam_stride(scan, s->cfg.search_beams));
    m_old = fgs_fitness_match(&s->fitness, &now->pose);
    if (m_old < c->snap_min_match || m_old < fgs_fitness_match(&s->fitness, &info->predicted) + c->snap_gain) {
        return false;
    }
    {
        /* the keyframes before this one, moved by the jump (a world-frame
         * transform), must fit the old map 0.1 better on average */
        fgs_pose inv, world, zero = {0, 0, 0};
        fgs_real with, without;
        fgs_pose_between(&info->predicted, &zero, &inv);
        fgs_pose_compose(&now->pose, &inv, &world); /* registered (+) predicted^-1 */
        joint_match(s, &world, 1, s->cfg.search_beams, &with, &without);
        if (with <= without + c->snap_gain / 2) {
            return false;
        }
    }
    registered = now->pose;
    /* the chain as the odometry saw it; the registered pose becomes the
     * loop's target (accept copies the keyframes into the nodes) */
    now->pose = info->predicted;
    fgs_pose_between(&prev->pose, &now->pose, &now->rel_prev);
    info->loop.verdict = FGS_LOOP_SNAPPED;
    info->loop.scan_id = now->id;
    info->loop.matched_id = old->id;
    info->loop.correction = jump;
    info->loop.match = info->match;
    info->loop.heading_detector = false;
    accept(s, old, now, &registered, &jump);
    now->pose = registered;
    return true;
}

void fgs_slam_loop_step(fgs_slam *s, const fgs_scan *scan, fgs_slam_step_info *info)
{
    if (!s->cfg.loop.enabled || s->cfg.odometry_only) return;
    if (s->loop.phase == FGS_LOOP_IDLE && !snapped(s, scan, info)) {
        detect(s, scan, info);
    }
    advance(s, false);
}

void fgs_slam_loop_finish(fgs_slam *s) { advance(s, true); }

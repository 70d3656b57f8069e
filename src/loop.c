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
    cfg->min_correction_m = FGS_R(0.04);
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

fgs_result fgs_slam_loop_init(fgs_slam *s, void *nodes, size_t bytes)
{
    fgs_slam_loop *L = &s->loop;
    fgs_graph_init(&L->graph);
    L->phase = FGS_LOOP_IDLE;
    L->pending = false;
    L->last_verify = 0;
    L->keyframes_seen = 0;
    L->stats.candidates = L->stats.accepted = L->stats.rejected_weak = 0;
    L->stats.rejected_ambiguous = L->stats.rejected_disagree = L->stats.corrections = 0;
    return fgs_graph_nodes_init(&L->nodes, nodes, bytes, s->cfg.keyframes);
}

static uint32_t kf_count(const fgs_slam *s) { return fgs_kf_count(&s->kf); }
static fgs_keyframe *kf_at(const fgs_slam *s, uint32_t i) { return fgs_kf_at(&s->kf, i); }

static fgs_real dist(const fgs_pose *a, const fgs_pose *b) { return fgs_hypot(a->x - b->x, a->y - b->y); }

static fgs_real reach(const fgs_loop_config *c, fgs_real travel)
{
    fgs_real r = c->reach_m + FGS_MUL(c->reach_per_m, travel);
    return r > c->reach_max_m ? c->reach_max_m : r;
}

/* Geometric candidate: the nearest old keyframe within reach, from every
 * keyframe of the run (the store's spatial index). */
static int32_t geometric_candidate(fgs_slam *s, const fgs_keyframe *now)
{
    const fgs_loop_config *c = &s->cfg.loop;
    int32_t best = -1;
    fgs_real best_d = 0;
    fgs_kf_query q;
    uint32_t i, n = kf_count(s);
    fgs_kf_query_start(&s->kf, &now->pose, c->reach_max_m, &q);
    while (fgs_kf_query_next(&s->kf, &q, &i)) {
        const fgs_keyframe *k = kf_at(s, i);
        fgs_real travel = now->path_m - k->path_m, d;
        if (i + c->min_gap + 1 >= n || travel < c->min_path_m) continue;
        d = dist(&k->pose, &now->pose);
        if (d < reach(c, travel) && (best < 0 || d < best_d || (d == best_d && (int32_t)i < best))) {
            best = (int32_t)i;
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
    int32_t i, n = (int32_t)kf_count(s);
    if (n < 4) return -1;
    for (i = n - 2; i >= 0; i--) {
        const fgs_keyframe *m = kf_at(s, (uint32_t)i);
        fgs_real sum = fgs_abs(now->heading_sum_rad - m->heading_sum_rad);
        if (sum > lo && sum <= hi) {
            const fgs_keyframe *p1 = kf_at(s, (uint32_t)(n - 2));
            const fgs_keyframe *p2 = kf_at(s, (uint32_t)(n - 3));
            fgs_real d0 = dist(&now->pose, &m->pose), d1 = dist(&p1->pose, &m->pose), d2 = dist(&p2->pose, &m->pose);
            if (d0 < d1 && d1 < d2 && d0 < c->reach_max_m && now->path_m - m->path_m >= c->min_path_m) {
                return i;
            }
            return -1; /* the most recent possibly-closing node decides */
        }
    }
    return -1;
}

/* Local map of the old keyframes around index ci (never those from limit on). */
static void render_local(fgs_slam *s, uint32_t ci, uint32_t limit)
{
    const fgs_loop_config *c = &s->cfg.loop;
    const fgs_keyframe *j = kf_at(s, ci);
    uint32_t lo = ci > c->render_keyframes ? ci - c->render_keyframes : 0, hi = ci + c->render_keyframes + 1u;
    if (hi > limit) hi = limit;
    fgs_kf_local_map(&s->kf, lo, hi, &j->pose, c->render_radius_m, &s->local, &s->scan);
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
    fgs_fitness_prepare_coarse(&L->coarse, &s->local, scan, fgs_fitness_stride(scan, s->cfg.recover_beams));
    sw.radius_m = radius;
    sw.step_m = FGS_MUL(s->cfg.resolution_m, FGS_I(FGS_GRID_COARSE));
    sw.half_angle_rad = half_angle;
    sw.angle_step_rad = FGS_DEG(3.0);
    if (fgs_fitness_sweep(&L->coarse, around, &sw, basins, bf, LOOP_BASINS, &nb) != FGS_OK || nb == 0 ||
        bf[0] <= 0) {
        return false;
    }
    *ambiguous = false;
    for (i = 0; i < nb; i++) {
        for (k = 0; k < FGS_GA_MAX_POP / 2 / LOOP_BASINS; k++) {
            fgs_pose p = basins[i];
            if (k > 0) {
                fgs_pose_jitter(&s->rng, &basins[i], sw.step_m / 2, sw.angle_step_rad / 2, &p);
            }
            L->samples[n++] = p;
        }
    }
    fgs_fitness_prepare(&L->fitness, &s->local, scan, fgs_fitness_stride(scan, s->cfg.fitness_beams));
    if (fgs_ga_run(&s->cfg.ga, &s->ga, L->samples, n, fgs_fitness_ga_cb, &L->fitness, &s->rng, &res) != FGS_OK) {
        return false;
    }
    *best = res.best;
    *match = fgs_fitness_match(&L->fitness, &res.best);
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
            if (fgs_ga_run(&one, &s->ga, &basins[i], 1, fgs_fitness_ga_cb, &L->fitness, &s->rng, &alt) ==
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

/* Copies every keyframe pose into the relaxation nodes (oldest first) and
 * resolves the edges onto them. */
static void load_nodes(fgs_slam *s)
{
    fgs_graph_nodes *n = &s->loop.nodes;
    uint32_t i;
    n->count = kf_count(s);
    for (i = 0; i < n->count; i++) {
        const fgs_keyframe *k = kf_at(s, i);
        n->id[i] = k->id;
        n->pose[i] = k->pose;
        n->chain[i] = k->rel_prev;
        n->path_m[i] = k->path_m;
    }
    fgs_graph_resolve(n, &s->loop.graph);
}

/* Writes the relaxed nodes back; keyframes registered since the nodes were
 * loaded move with the newest node, and so does the robot. (The store is
 * not thinned while a correction is under way: indices still match.) */
static void store_nodes(fgs_slam *s)
{
    fgs_graph_nodes *n = &s->loop.nodes;
    fgs_pose old_last, rel;
    uint32_t i;
    if (n->count == 0) return;
    old_last = kf_at(s, n->count - 1)->pose;
    for (i = 0; i < n->count; i++) {
        kf_at(s, i)->pose = n->pose[i];
    }
    for (i = n->count; i < kf_count(s); i++) {
        fgs_keyframe *k = kf_at(s, i);
        fgs_pose_between(&old_last, &k->pose, &rel);
        fgs_pose_compose(&n->pose[n->count - 1], &rel, &k->pose);
    }
    fgs_pose_between(&old_last, &s->pose, &rel);
    fgs_pose_compose(&n->pose[n->count - 1], &rel, &s->pose);
    fgs_kf_reindex(&s->kf);
}

static void rebuild_add(fgs_slam *s, fgs_keyframe *k)
{
    fgs_kf_scan(k, &s->scan);
    fgs_grid_add_scan(&s->grid, &k->pose, &s->scan, NULL);
    k->in_map = true;
}

/* Re-adds up to `budget` keyframes: first those still missing within
 * rebuild_near_m of where the robot is now (the next scans are matched
 * there, and the robot moves on while the rebuild runs), then the rest,
 * newest first. Returns true when every keyframe is back. */
static bool rebuild_slice(fgs_slam *s, uint32_t budget)
{
    fgs_slam_loop *L = &s->loop;
    uint32_t added = 0, looked = 0, i;
    fgs_kf_query q;
    fgs_kf_query_start(&s->kf, &s->pose, s->cfg.loop.rebuild_near_m, &q);
    while (added < budget && fgs_kf_query_next(&s->kf, &q, &i)) {
        fgs_keyframe *k = kf_at(s, i);
        if (!k->in_map) {
            rebuild_add(s, k);
            added++;
        }
    }
    while (added < budget && looked < 16u * budget) {
        fgs_keyframe *k;
        if (L->rebuild_next == FGS_KF_NONE) {
            L->phase = FGS_LOOP_IDLE;
            return true;
        }
        k = kf_at(s, L->rebuild_next);
        looked++;
        if (k != NULL && !k->in_map) {
            rebuild_add(s, k);
            added++;
        }
        L->rebuild_next = L->rebuild_next == 0 ? FGS_KF_NONE : L->rebuild_next - 1;
    }
    return false;
}

/* Clears the grid and re-adds the first slice at once: the next scan is
 * matched against the keyframes around the robot, never an empty map. */
static void start_rebuild(fgs_slam *s)
{
    fgs_slam_loop *L = &s->loop;
    uint32_t i;
    fgs_grid_clear(&s->grid);
    for (i = 0; i < kf_count(s); i++) {
        kf_at(s, i)->in_map = false;
    }
    L->rebuild_next = kf_count(s) - 1;
    L->phase = FGS_LOOP_REBUILD;
    rebuild_slice(s, s->cfg.loop.rebuild_per_step);
}

/* The thesis' backward correction of one loop node: a GA from the node's
 * remembered terminating generation (moved with the node by the spread),
 * against a local map of its loop neighbours. */
static void backward_one(fgs_slam *s, uint32_t c)
{
    fgs_slam_loop *L = &s->loop;
    fgs_graph_nodes *n = &L->nodes;
    fgs_keyframe *k = kf_at(s, c);
    fgs_ga_result res;
    size_t m = 0, e;
    int32_t i;
    if (k == NULL || k->elite_count == 0) return;
    s->local.origin_x = n->pose[c].x - FGS_MUL(FGS_I(s->local.width / 2), s->local.resolution_m);
    s->local.origin_y = n->pose[c].y - FGS_MUL(FGS_I(s->local.height / 2), s->local.resolution_m);
    fgs_grid_clear(&s->local);
    for (i = (int32_t)c - 4; i <= (int32_t)c + 4; i++) {
        fgs_keyframe *o;
        if (i < 0 || i >= (int32_t)n->count || i == (int32_t)c) continue;
        o = kf_at(s, (uint32_t)i);
        fgs_kf_scan(o, &s->scan);
        fgs_grid_add_hits(&s->local, &n->pose[i], &s->scan);
    }
    /* the remembered generation, carried along by the node's correction */
    for (e = 0; e < k->elite_count && m < FGS_GA_MAX_POP; e++) {
        fgs_pose rel;
        fgs_pose_between(&k->pose, &k->elite[e].pose, &rel);
        fgs_pose_compose(&n->pose[c], &rel, &L->samples[m++]);
    }
    while (m < 48) {
        fgs_pose_jitter(&s->rng, &n->pose[c], FGS_R(0.05), FGS_DEG(1.0), &L->samples[m++]);
    }
    fgs_kf_scan(k, &s->scan);
    fgs_fitness_prepare(&L->fitness, &s->local, &s->scan, fgs_fitness_stride(&s->scan, s->cfg.fitness_beams));
    if (fgs_ga_run(&s->cfg.ga, &s->ga, L->samples, m, fgs_fitness_ga_cb, &L->fitness, &s->rng, &res) == FGS_OK &&
        fgs_fitness_match(&L->fitness, &res.best) >= s->cfg.loop.min_match) {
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
        L->last_verify = L->keyframes_seen + c->verify_after_ok;
        return;
    }
    L->stats.corrections++;
    load_nodes(s);
    L->loop_from = fgs_graph_node(&L->nodes, old->id);
    L->loop_to = L->nodes.count - 1;
    if (L->loop_from == FGS_GRAPH_NONE || L->nodes.id[L->loop_to] != now->id) return;
    /* nested loops: the path up to the newest node an earlier loop holds is
     * consistent already; spread this loop's error over the rest */
    {
        uint16_t e;
        for (e = 0; e + 1 < L->graph.count; e++) {
            const fgs_graph_edge *ed = &L->graph.edge[e];
            if (ed->ib != FGS_GRAPH_NONE && ed->b < now->id && ed->ib > L->loop_from) {
                L->loop_from = ed->ib;
            }
        }
    }
    fgs_graph_distribute(&L->nodes, L->loop_from, L->loop_to, corrected);
    if (c->correction == FGS_LOOP_CORRECT_BACKWARD) {
        L->phase = FGS_LOOP_BACKWARD;
        L->cursor = L->loop_to - 1; /* the newest node is the loop's anchor */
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
    uint32_t n = 0, i, count = kf_count(s);
    fgs_real a = 0, b = 0;
    for (i = first; i < (uint32_t)first + s->cfg.loop.joint_keyframes && i < count; i++) {
        const fgs_keyframe *k = kf_at(s, count - 1 - i);
        fgs_pose moved;
        fgs_kf_scan(k, &s->scan);
        fgs_fitness_prepare(&L->fitness, &s->local, &s->scan, fgs_fitness_stride(&s->scan, beams));
        fgs_pose_compose(world, &k->pose, &moved);
        a += fgs_fitness_match(&L->fitness, &moved);
        b += fgs_fitness_match(&L->fitness, &k->pose);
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
    fgs_kf_local_map(&s->kf, 0, 0, pose, 0, &s->local, &s->scan);
    fgs_grid_add_hits(&s->local, pose, scan);
    fgs_fitness_prepare(&L->fitness, &s->local, scan, fgs_fitness_stride(scan, s->cfg.fitness_beams));
    f0 = fgs_fitness_eval(&L->fitness, pose);
    if (f0 <= 0) return 0;
    for (k = 0; k < 8; k++) {
        fgs_pose p = *pose;
        fgs_real drop;
        /* 0.15 per unit: 0.3 m along the axes, 0.21 m on the diagonals */
        p.x += FGS_MUL(FGS_I(dir[k][0]), FGS_R(0.15));
        p.y += FGS_MUL(FGS_I(dir[k][1]), FGS_R(0.15));
        drop = fgs_ratio(f0 - fgs_fitness_eval(&L->fitness, &p), f0); /* scores pass 32767 */
        if (drop < worst) worst = drop;
    }
    return worst;
}

static void detect(fgs_slam *s, const fgs_scan *scan, fgs_slam_step_info *info)
{
    fgs_slam_loop *L = &s->loop;
    const fgs_loop_config *c = &s->cfg.loop;
    const fgs_keyframe *now = fgs_kf_newest(&s->kf);
    const fgs_keyframe *old;
    uint32_t count = kf_count(s);
    int32_t ci = -1;
    bool heading = false, ambiguous = false, next, confirming;
    fgs_pose corrected, correction, world;
    fgs_real match = 0;
    fgs_loop_event *ev = &info->loop;
    if (count < (uint32_t)c->min_gap + 2) return;
    if (!L->pending && (L->keyframes_seen < L->last_verify || L->keyframes_seen - L->last_verify < c->verify_every)) {
        return;
    }
    if (c->detector & FGS_LOOP_DETECT_GEOMETRIC) ci = geometric_candidate(s, now);
    if (ci < 0 && (c->detector & FGS_LOOP_DETECT_HEADING)) {
        ci = heading_candidate(s, now);
        heading = ci >= 0;
    }
    if (ci < 0) {
        L->pending = false;
        return;
    }
    old = kf_at(s, (uint32_t)ci);
    L->stats.candidates++;
    L->last_verify = L->keyframes_seen;
    if (self_constraint(s, scan, &now->pose) < c->min_self_constraint) {
        ev->verdict = FGS_LOOP_REJECT_AMBIGUOUS;
        ev->scan_id = now->id;
        ev->matched_id = old->id;
        L->stats.rejected_ambiguous++;
        L->pending = false;
        return;
    }
    render_local(s, (uint32_t)ci, count - c->min_gap);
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
    next = L->pending && kf_at(s, count - 2)->id == L->pending_scan; /* the keyframe after a pending one */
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
    uint32_t i, count = kf_count(s), old_i = 0;
    fgs_kf_query q;
    if (c->snap_m <= 0 || !info->keyframe || count < (uint32_t)c->min_gap + 2) return false;
    now = kf_at(s, count - 1);
    prev = kf_at(s, count - 2);
    fgs_pose_between(&info->predicted, &now->pose, &jump);
    if (fgs_hypot(jump.x, jump.y) <= c->snap_m || fgs_abs(jump.theta) > c->snap_max_rad) return false;
    fgs_kf_query_start(&s->kf, &now->pose, c->render_radius_m, &q);
    while (fgs_kf_query_next(&s->kf, &q, &i)) {
        const fgs_keyframe *k = kf_at(s, i);
        fgs_real d = dist(&k->pose, &now->pose);
        if (i + c->min_gap + 1 >= count || now->path_m - k->path_m < c->min_path_m) continue;
        if (d < c->render_radius_m && (old == NULL || d < best_d || (d == best_d && i < old_i))) {
            old = k;
            old_i = i;
            best_d = d;
        }
    }
    if (old == NULL) return false;
    /* drift, not a push: the scan still fits the recent keyframes where the
     * odometry put it (a push moved the robot away from them) */
    fgs_kf_local_map(&s->kf, count - 1 > c->render_keyframes ? count - 1 - c->render_keyframes : 0, count - 1,
                     &now->pose, 0, &s->local, &s->scan);
    fgs_fitness_prepare(&L->fitness, &s->local, scan, fgs_fitness_stride(scan, s->cfg.search_beams));
    if (fgs_fitness_match(&L->fitness, &info->predicted) + c->snap_push_margin <
        fgs_fitness_match(&L->fitness, &now->pose)) {
        return false;
    }
    /* and the old keyframes' own map explains the jump, for this scan and
     * (drift, not this step's odometry) for the keyframes before it too */
    render_local(s, old_i, count - c->min_gap);
    fgs_fitness_prepare(&L->fitness, &s->local, scan, fgs_fitness_stride(scan, s->cfg.search_beams));
    m_old = fgs_fitness_match(&L->fitness, &now->pose);
    if (m_old < c->snap_min_match || m_old < fgs_fitness_match(&L->fitness, &info->predicted) + c->snap_gain) {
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
    if (info->keyframe) {
        s->loop.keyframes_seen++;
        if (s->loop.phase == FGS_LOOP_IDLE && !snapped(s, scan, info)) {
            detect(s, scan, info);
        }
    }
    advance(s, false);
}

void fgs_slam_loop_finish(fgs_slam *s) { advance(s, true); }

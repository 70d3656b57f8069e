/* The registration step: predictor -> GA -> map, and the keyframe store. */
#include "slam_loop.h"

#define ALIGN 8u
#define FGS_RECOVER_BASINS 16

void fgs_slam_config_default(fgs_slam_config *cfg)
{
    cfg->map_width = 16384; /* 819 m at 5 cm */
    cfg->map_height = 16384;
    cfg->map_tiles = 1024;  /* 6.5 MiB: 10,000 m^2 of explored map */
    cfg->resolution_m = FGS_R(0.05);
    cfg->keyframes = 2048;
    cfg->keyframe_m = FGS_R(0.5);
    cfg->keyframe_rad = FGS_DEG(15.0);
    cfg->seed = 1;
    cfg->odometry_only = false;
    cfg->zeroed_buffer = false;
    cfg->max_step_m = FGS_R(10.0);
    cfg->min_match = FGS_R(0.5);
    cfg->fitness_beams = 361;
    cfg->search_beams = 181;
    cfg->prior_weight = 100000;
    cfg->prior_sigma_m = FGS_R(0.25);
    cfg->prior_sigma_rad = FGS_R(0.35);
    cfg->recover_match = FGS_R(0.5);
    cfg->recover_contradiction = FGS_R(0.15);
    cfg->turn_check_match = FGS_R(0.75);
    cfg->write_min_match = FGS_R(0.4);
    cfg->recover_r_s_m = FGS_R(1.2);
    cfg->recover_r_theta_rad = FGS_PI;
    cfg->recover_beams = 60;
    cfg->shift_match = FGS_R(0.8);
    cfg->shift_gain = FGS_R(0.08);
    cfg->shift_turn_rad = FGS_DEG(45.0);
    cfg->recover_near_slack = FGS_R(0.05);
    cfg->shift_recent = 8;
    cfg->shift_recent_margin = FGS_R(0.05);
    fgs_predictor_config_default(&cfg->predictor);
    fgs_ga_config_default(&cfg->ga);
    fgs_loop_config_default(&cfg->loop);
}

static size_t align_up(size_t n) { return (n + (ALIGN - 1u)) & ~(size_t)(ALIGN - 1u); }

size_t fgs_slam_bytes_needed(const fgs_slam_config *cfg)
{
    size_t g, k, n;
    if (cfg == NULL) {
        return 0;
    }
    g = cfg->map_tiles == 0 ? fgs_grid_bytes_needed(cfg->map_width, cfg->map_height)
                            : fgs_grid_tiled_bytes_needed(cfg->map_width, cfg->map_height, cfg->map_tiles);
    k = fgs_kf_bytes_needed(cfg->keyframes);
    n = fgs_graph_nodes_bytes(cfg->keyframes);
    if (g == 0 || k == 0 || n == 0) {
        return 0;
    }
    return align_up(k) + align_up(n) + ALIGN + g; /* ALIGN: slack for an unaligned grid */
}

fgs_result fgs_slam_init(fgs_slam *s, const fgs_slam_config *cfg, void *buf, size_t bytes)
{
    size_t need = fgs_slam_bytes_needed(cfg), pad;
    uint8_t *p;
    fgs_pose origin;
    fgs_result rc;
    if (s == NULL || cfg == NULL || buf == NULL || need == 0 || cfg->fitness_beams == 0 || cfg->search_beams == 0 ||
        cfg->recover_beams == 0 || fgs_is_bad(cfg->keyframe_m) || fgs_is_bad(cfg->keyframe_rad) ||
        fgs_is_bad(cfg->resolution_m) || fgs_is_bad(cfg->max_step_m) || cfg->max_step_m <= 0) {
        return FGS_ERR_ARG;
    }
    if (bytes < need) {
        return FGS_ERR_SIZE;
    }
    s->cfg = *cfg;
    p = (uint8_t *)buf;
    rc = fgs_kf_init(&s->kf, p, fgs_kf_bytes_needed(cfg->keyframes), cfg->keyframes);
    if (rc != FGS_OK) {
        return rc;
    }
    p += align_up(fgs_kf_bytes_needed(cfg->keyframes));
    rc = fgs_slam_loop_init(s, p, fgs_graph_nodes_bytes(cfg->keyframes));
    if (rc != FGS_OK) {
        return rc;
    }
    p += align_up(fgs_graph_nodes_bytes(cfg->keyframes));
    pad = (ALIGN - ((uintptr_t)p & (ALIGN - 1u))) & (ALIGN - 1u);
    p += pad;
    s->kf_refused = 0;
    s->last_kf_id = 0;
    /* the robot starts at the centre of the map */
    origin.x = -FGS_MUL(FGS_I(cfg->map_width / 2), cfg->resolution_m);
    origin.y = -FGS_MUL(FGS_I(cfg->map_height / 2), cfg->resolution_m);
    origin.theta = 0;
    rc = (cfg->zeroed_buffer ? fgs_grid_init_tiled_zeroed : fgs_grid_init_tiled)(
        &s->grid, p, bytes - (size_t)(p - (uint8_t *)buf), cfg->map_width, cfg->map_height,
        cfg->map_tiles == 0 ? FGS_GRID_MAX_TILES : cfg->map_tiles, cfg->resolution_m, &origin);
    if (rc != FGS_OK) {
        return rc;
    }
    rc = fgs_predictor_init(&s->predictor, &cfg->predictor);
    if (rc != FGS_OK) {
        return rc;
    }
    fgs_rng_seed(&s->rng, cfg->seed);
    {
        fgs_pose o = {0, 0, 0};
        fgs_grid_init(&s->local, s->local_mem, sizeof s->local_mem, FGS_LOOP_MAP_CELLS, FGS_LOOP_MAP_CELLS,
                      cfg->resolution_m, &o);
    }
    s->scans = 0;
    s->pose.x = s->pose.y = s->pose.theta = 0;
    s->last_odom = s->pose;
    s->last_stamp_us = 0;
    s->jump_pending = false;
    s->rejected = 0;
    {
        fgs_slam_step_info z = {0};
        s->last = z;
    }
    return FGS_OK;
}

static bool pose_bad(const fgs_pose *p)
{
    return fgs_is_bad(p->x) || fgs_is_bad(p->y) || fgs_is_bad(p->theta);
}

/* Share of the store that one thinning pass frees when it is full: a pass
 * costs O(keyframes), so it runs seldom. */
#define THIN_SHARE 8
/* The newest keyframes (a quarter of the store, at most this many) are
 * never thinned: the registration's and loop closure's recent map. */
#define THIN_KEEP_NEWEST 64

/* Stores the scan as the newest keyframe at s->pose. False when the store
 * is full and nothing in it could be thinned (counted in kf_refused). */
static bool store_keyframe(fgs_slam *s, const fgs_pose *odom, const fgs_scan *scan, const fgs_ga_result *ga)
{
    fgs_keyframe *k;
    const fgs_keyframe *prev = fgs_kf_newest(&s->kf);
    uint16_t i;
    if (prev != NULL && fgs_kf_count(&s->kf) == s->kf.capacity) {
        if (s->loop.phase != FGS_LOOP_IDLE ||
            fgs_kf_thin(&s->kf, s->kf.capacity / THIN_SHARE + 1,
                        s->kf.capacity / 4 < THIN_KEEP_NEWEST ? s->kf.capacity / 4 : THIN_KEEP_NEWEST,
                        &s->loop.graph) == 0) {
            s->kf_refused++; /* a rebuild or relaxation holds keyframe indices: no thinning under way */
            return false;
        }
        prev = fgs_kf_newest(&s->kf);
    }
    k = fgs_kf_push(&s->kf);
    if (k == NULL) {
        s->kf_refused++;
        return false;
    }
    if (prev != NULL) {
        fgs_pose_between(&prev->pose, &s->pose, &k->rel_prev);
        k->path_m = prev->path_m + fgs_hypot(k->rel_prev.x, k->rel_prev.y);
        k->heading_sum_rad = prev->heading_sum_rad + k->rel_prev.theta;
    } else {
        k->rel_prev.x = k->rel_prev.y = k->rel_prev.theta = 0;
        k->path_m = 0;
        k->heading_sum_rad = 0;
    }
    k->id = s->scans;
    k->pose = s->pose;
    k->odom = *odom;
    fgs_kf_set_scan(k, scan);
    k->thin = 0;
    k->in_map = true; /* the caller writes it into the map next */
    if (ga != NULL) {
        k->generations = ga->generations;
        k->fitness = ga->best_fitness;
        k->elite_count = ga->elite_count;
        for (i = 0; i < ga->elite_count; i++) {
            k->elite[i] = ga->elite[i];
        }
    } else {
        k->generations = 0;
        k->fitness = 0;
        k->elite_count = 0;
    }
    fgs_kf_index_add(&s->kf);
    s->last_kf_id = k->id;
    return true;
}

/* A new keyframe: the first scan; the robot moved or turned enough since
 * the last keyframe; or the registration moved the scan far off the
 * odometry's prediction (the map said something the odometry did not: such
 * a scan is worth keeping, and loop closure's snap needs it as a node). */
static bool keyframe_due(const fgs_slam *s, const fgs_pose *pose, const fgs_pose *predicted)
{
    const fgs_keyframe *k = fgs_kf_newest(&s->kf);
    fgs_real snap = s->cfg.loop.snap_m;
    if (k == NULL) {
        return true;
    }
    return fgs_hypot(pose->x - k->pose.x, pose->y - k->pose.y) >= s->cfg.keyframe_m ||
           fgs_abs(fgs_angle_wrap(pose->theta - k->pose.theta)) >= s->cfg.keyframe_rad ||
           (snap > 0 && fgs_hypot(pose->x - predicted->x, pose->y - predicted->y) > snap);
}

/* Prepares s->fitness on every stride-th beam with the motion prior at center. */
static void prepare_at(fgs_slam *s, const fgs_scan *scan, uint16_t stride, const fgs_pose *center)
{
    fgs_fitness_prepare(&s->fitness, &s->grid, scan, stride);
    fgs_fitness_set_prior(&s->fitness, center, s->cfg.prior_sigma_m, s->cfg.prior_sigma_rad, s->cfg.prior_weight);
}

/* The regular search: the predictor's cloud around center, the GA's
 * generations on search_beams, the polish on fitness_beams (the generations
 * find the basin; sub-cell accuracy needs every beam). Leaves s->fitness
 * prepared on fitness_beams. */
static fgs_result search(fgs_slam *s, const fgs_scan *scan, const fgs_pose *center, const fgs_prediction *pred,
                         fgs_ga_result *ga, size_t *samples)
{
    uint16_t fine = fgs_fitness_stride(scan, s->cfg.fitness_beams);
    uint16_t coarse = fgs_fitness_stride(scan, s->cfg.search_beams);
    fgs_ga_config gc = s->cfg.ga;
    fgs_ga_chromosome b;
    fgs_result rc;
    prepare_at(s, scan, coarse > fine ? coarse : fine, center);
    rc = fgs_predictor_sample(pred, center, &s->rng, s->samples, FGS_GA_MAX_POP, samples);
    if (rc != FGS_OK) {
        return rc;
    }
    if (coarse > fine) gc.polish_steps = 0; /* polished on every beam below */
    rc = fgs_ga_run(&gc, &s->ga, s->samples, *samples, fgs_fitness_ga_cb, &s->fitness, &s->rng, ga);
    if (rc != FGS_OK || coarse <= fine) {
        return rc;
    }
    prepare_at(s, scan, fine, center);
    b.pose = ga->best;
    b.fitness = fgs_fitness_eval(&s->fitness, &b.pose);
    ga->evaluations++;
    fgs_ga_polish(&s->cfg.ga, fgs_fitness_ga_cb, &s->fitness, &b, &ga->evaluations);
    ga->best = b.pose;
    ga->best_fitness = b.fitness;
    ga->elite[0] = b;
    return FGS_OK;
}

/* Does `to` fit the last scans' end points at least as well as `from`? A
 * push moves the robot off the map the scans before it drew, so the right
 * pose fits them better; an old part of the map that drifted away from the
 * recent scans also pulls the scan off the pose they agree with, and that
 * is the loop closure's to correct, not the registration's. The loop's
 * local map is the scratch (it is re-rendered before each loop use). */
static bool fits_recent(fgs_slam *s, const fgs_scan *scan, const fgs_pose *from, const fgs_pose *to,
                        fgs_real margin)
{
    uint32_t n = fgs_kf_count(&s->kf);
    fgs_kf_local_map(&s->kf, n > s->cfg.shift_recent ? n - s->cfg.shift_recent : 0, n, from, 0, &s->local,
                     &s->scan);
    fgs_fitness_prepare(&s->coarse, &s->local, scan, fgs_fitness_stride(scan, s->cfg.fitness_beams));
    return fgs_fitness_match(&s->coarse, to) >= fgs_fitness_match(&s->coarse, from) + margin;
}

/* How far `p` turns from the last registered heading, radians (0..pi). */
static fgs_real turn_abs(const fgs_slam *s, const fgs_pose *p)
{
    return fgs_abs(fgs_angle_wrap(p->theta - s->pose.theta));
}

/* Within 90 deg of the last registered heading. */
static bool near_last(const fgs_slam *s, const fgs_pose *p) { return turn_abs(s, p) <= FGS_PI / 2; }

/* A search that ran on top of another: its work counts too. */
static void add_work(fgs_ga_result *to, const fgs_ga_result *from)
{
    to->evaluations += from->evaluations;
    to->repeats += from->repeats;
    to->generations = (uint16_t)(to->generations + from->generations);
}

/* The GA from the sweep's basins, a few chromosomes around each (only
 * those within 90 deg of the last registered heading when near_only). */
static bool refine_basins(fgs_slam *s, const fgs_pose *basins, size_t nb, const fgs_fitness_sweep_config *sw,
                          bool near_only, fgs_ga_result *out)
{
    size_t i, k, n = 0, use = 0, per;
    for (i = 0; i < nb; i++) {
        use += !near_only || near_last(s, &basins[i]);
    }
    if (use == 0) {
        return false;
    }
    per = FGS_GA_MAX_POP / FGS_RECOVER_BASINS;
    if (near_only) {
        /* fewer basins: more chromosomes each, up to four times as many */
        per = FGS_GA_MAX_POP / use;
        if (per > 4 * (FGS_GA_MAX_POP / FGS_RECOVER_BASINS)) per = 4 * (FGS_GA_MAX_POP / FGS_RECOVER_BASINS);
    }
    for (i = 0; i < nb; i++) {
        if (near_only && !near_last(s, &basins[i])) continue;
        for (k = 0; k < per && n < FGS_GA_MAX_POP; k++) {
            fgs_pose p = basins[i];
            if (k > 0) {
                fgs_pose_jitter(&s->rng, &basins[i], sw->step_m / 2, sw->angle_step_rad / 2, &p);
            }
            s->samples[n++] = p;
        }
    }
    return fgs_ga_run(&s->cfg.ga, &s->ga, s->samples, n, fgs_fitness_ga_cb, &s->fitness, &s->rng, out) == FGS_OK;
}

/* How far `p` turns from the last registered heading, 0..1 (1: 180 deg).
 * A push turns the robot 40 deg at most, but the odometry's heading
 * anywhere (its direction of travel changes), so a candidate's turn is
 * judged from the registered heading, not the odometry's. */
static fgs_real turn_from_last(const fgs_slam *s, const fgs_pose *p) { return FGS_DIV(turn_abs(s, p), FGS_PI); }

/* A second opinion that moves the registered pose at least SHIFT_MOVE_M
 * and turns it less than SHIFT_MOVE_RAD is a jump, not a refinement or a
 * heading fix: cfg.shift_recent_margin applies. (On the shared logs the
 * jumps along a corridor onto drifted map moved 0.35-1.45 m and turned
 * 0-1.5 deg, the heading fixes turned 13-20 deg.) */
#define SHIFT_MOVE_M FGS_R(0.25)
#define SHIFT_MOVE_RAD FGS_DEG(5.0)

/* A push moved the robot where the prediction does not reach (thesis test
 * 1): sweep the coarse field all round the odometry pose, then let the GA,
 * seeded with the best distinct basins (one island each, by position),
 * refine them on the full fitness. Returns true and updates *ga / *match
 * when that pose matches the scan clearly better. shift: the second
 * opinion on a mediocre match (cfg.shift_match) rather than a recovery
 * from a contradicted one. */
static bool recover(fgs_slam *s, const fgs_scan *scan, const fgs_pose *center, fgs_ga_result *ga,
                    fgs_real *match, bool shift)
{
    fgs_fitness_sweep_config sw;
    fgs_ga_result fine;
    fgs_real contradicted = fgs_fitness_contradiction(&s->fitness, &ga->best);
    fgs_pose basins[FGS_RECOVER_BASINS];
    int32_t basin_fit[FGS_RECOVER_BASINS];
    size_t nb = 0;
    fgs_real m, c, turn, turn_held, recent_margin = 0;
    bool ok;
    fgs_fitness_prepare_coarse(&s->coarse, &s->grid, scan, fgs_fitness_stride(scan, s->cfg.recover_beams));
    sw.radius_m = s->cfg.recover_r_s_m;
    sw.step_m = FGS_MUL(s->grid.resolution_m, FGS_I(FGS_GRID_COARSE));
    sw.half_angle_rad = s->cfg.recover_r_theta_rad;
    sw.angle_step_rad = FGS_DEG(3.0);
    if (fgs_fitness_sweep(&s->coarse, center, &sw, basins, basin_fit, FGS_RECOVER_BASINS, &nb) != FGS_OK ||
        nb == 0) {
        return false;
    }
    if (shift && fgs_fitness_same_basin(&sw, &basins[0], &ga->best)) {
        return false; /* the sweep's best basin is where the registration is: no second opinion to give */
    }
    /* no odometry prior: the odometry is what is wrong here */
    fgs_fitness_set_prior(&s->fitness, center, s->cfg.prior_sigma_m, s->cfg.prior_sigma_rad, 0);
    if (!refine_basins(s, basins, nb, &sw, false, &fine)) {
        return false;
    }
    m = fgs_fitness_match(&s->fitness, &fine.best);
    if (turn_from_last(s, &fine.best) > FGS_ONE / 2) {
        /* turned round from the last registered heading, which a push
         * cannot do: most likely a corridor seen the wrong way round, and
         * the all-round sweep's best basins may all be turned round. Sweep
         * again, headings within 90 deg of the last one only; if the GA
         * finds a pose there that matches about as well, that one. */
        fgs_fitness_sweep_config nsw = sw;
        fgs_pose at = *center;
        fgs_ga_result near;
        size_t nn = 0;
        at.theta = s->pose.theta;
        nsw.half_angle_rad = FGS_PI / 2;
        if (fgs_fitness_sweep(&s->coarse, &at, &nsw, basins, basin_fit, FGS_RECOVER_BASINS, &nn) == FGS_OK &&
            nn > 0 && refine_basins(s, basins, nn, &sw, true, &near)) {
            fgs_real mn = fgs_fitness_match(&s->fitness, &near.best);
            if (mn + s->cfg.recover_near_slack >= m) {
                add_work(&near, &fine);
                fine = near;
                m = mn;
            }
        }
    }
    c = fgs_fitness_contradiction(&s->fitness, &fine.best);
    turn = turn_from_last(s, &fine.best);
    turn_held = fgs_abs(fgs_angle_wrap(fine.best.theta - ga->best.theta));
    if (shift && turn_held < s->cfg.shift_turn_rad) {
        /* near the registered heading: a clear gain, no new contradiction;
         * a move with (almost) no turn must gain on the recent scans too,
         * or what it fits better is an old part of the map that drifted (a
         * loop), not a push */
        ok = m >= *match + s->cfg.shift_gain && c <= contradicted;
        if (turn_held < SHIFT_MOVE_RAD &&
            fgs_hypot(fine.best.x - ga->best.x, fine.best.y - ga->best.y) >= SHIFT_MOVE_M) {
            recent_margin = s->cfg.shift_recent_margin;
        }
    } else {
        /* the further it turns, the more evidence it takes: a corridor seen
         * the wrong way round matches well too. The match it must reach is
         * judged on the end points in known map (at least half of them):
         * a pose looking into unexplored space is not held against it. */
        fgs_real known, mk = fgs_fitness_known_match(&s->fitness, &fine.best, &known);
        fgs_real judged = known >= FGS_ONE / 2 ? mk : 0;
        fgs_real c_max = FGS_DIV(contradicted, FGS_I(2));
        if (c_max < FGS_R(0.02)) {
            c_max = FGS_R(0.02);
        }
        ok = m >= *match + FGS_R(0.2) + FGS_MUL(turn, FGS_R(0.3)) &&
             judged >= FGS_R(0.6) + FGS_MUL(turn, FGS_R(0.35)) && c <= c_max;
        if (!ok) {
            /* the pose held contradicts the map; the one found contradicts
             * (almost) nothing and explains what the map knows: then a turn
             * up to 108 deg from the last heading is fine */
            ok = contradicted >= s->cfg.recover_contradiction && c <= FGS_R(0.03) && known >= FGS_ONE / 2 &&
                 mk >= FGS_R(0.9) && m >= *match + FGS_R(0.2) && turn <= FGS_R(0.6);
        }
    }
    /* a push turns the robot 40 deg at most, a step some 80 more */
    ok = ok && turn <= FGS_R(0.75);
    if (ok && s->cfg.shift_recent > 0) {
        ok = fits_recent(s, scan, &ga->best, &fine.best, recent_margin);
    }
    if (!ok) {
        return false;
    }
    add_work(&fine, ga);
    *ga = fine;
    *match = m;
    return true;
}

/* Turning on the spot is where wheel odometry errs most (a skid-steer
 * robot's heading): when the match is mediocre, try the headings +-45 deg
 * around the best pose at its position, and let the GA refine a clearly
 * better one. About a hundred evaluations. */
static void turn_check(fgs_slam *s, fgs_ga_result *ga, fgs_real *match)
{
    fgs_ga_result res;
    fgs_pose best = ga->best;
    int32_t best_f = ga->best_fitness;
    int k;
    size_t n;
    for (k = -30; k <= 30; k++) {
        fgs_pose p = ga->best;
        int32_t f;
        if (k == 0) continue;
        p.theta = fgs_angle_wrap(p.theta + FGS_MUL(FGS_I(k), FGS_DEG(1.5)));
        f = fgs_fitness_eval(&s->fitness, &p);
        if (f > best_f) {
            best_f = f;
            best = p;
        }
    }
    /* a clearly better heading only: 10 % more fitness */
    if ((int64_t)best_f * 10 <= (int64_t)ga->best_fitness * 11 || best_f <= 0) {
        return;
    }
    for (n = 0; n < 48; n++) {
        s->samples[n] = best;
        if (n > 0) {
            fgs_pose_jitter(&s->rng, &best, FGS_R(0.1), FGS_DEG(2.0), &s->samples[n]);
        }
    }
    if (fgs_ga_run(&s->cfg.ga, &s->ga, s->samples, n, fgs_fitness_ga_cb, &s->fitness, &s->rng, &res) == FGS_OK &&
        res.best_fitness > ga->best_fitness) {
        add_work(&res, ga);
        res.evaluations += 60; /* the heading scan */
        *ga = res;
        *match = fgs_fitness_match(&s->fitness, &ga->best);
    }
}

static bool scan_bad(const fgs_scan *scan) { return fgs_scan_check(scan) != FGS_OK; }

fgs_result fgs_slam_update(fgs_slam *s, const fgs_pose *odom, const fgs_scan *scan, fgs_pose *pose_out)
{
    fgs_slam_step_info info = {0};
    fgs_pose motion, center;
    fgs_ga_result ga;
    bool have_ga = false;
    fgs_result rc;
    if (s == NULL || odom == NULL || scan == NULL) {
        return FGS_ERR_ARG;
    }
    if (pose_bad(odom) || scan_bad(scan)) {
        s->rejected++;
        return FGS_ERR_RANGE;
    }
    info.id = s->scans;
    if (s->scans == 0) {
        center = s->pose;
        info.predicted = center;
    } else {
        fgs_real dt;
        fgs_pose_between(&s->last_odom, odom, &motion);
        if (fgs_hypot(motion.x, motion.y) > s->cfg.max_step_m) {
            /* A spike passes (the next reading is near last_odom again); a
             * reset persists (the next reading is near the jumped one): then
             * re-anchor there, as if the robot had not moved. */
            fgs_pose from_jump;
            fgs_pose_between(&s->jump_odom, odom, &from_jump);
            if (!s->jump_pending || fgs_hypot(from_jump.x, from_jump.y) > s->cfg.max_step_m) {
                s->jump_odom = *odom;
                s->jump_pending = true;
                s->rejected++;
                return FGS_ERR_RANGE;
            }
            s->last_odom = s->jump_odom;
            motion = from_jump;
        }
        s->jump_pending = false;
        /* stamps that repeat or run backwards carry no speed: assume a slow step */
        dt = fgs_seconds_from_ms((scan->stamp_us - s->last_stamp_us) / 1000);
        if (scan->stamp_us <= s->last_stamp_us || dt < FGS_R(0.05)) {
            dt = FGS_ONE;
        }
        if (scan->stamp_us - s->last_stamp_us > (int64_t)3600 * 1000000) {
            dt = FGS_I(3600);
        }
        rc = fgs_predictor_step(&s->predictor, &motion, dt, &info.prediction);
        if (rc != FGS_OK) {
            return rc;
        }
        fgs_pose_compose(&s->pose, &motion, &center);
        info.predicted = center;
        if (!s->cfg.odometry_only) {
            size_t n = 0;
            rc = search(s, scan, &center, &info.prediction, &ga, &n);
            if (rc != FGS_OK) {
                return rc;
            }
            have_ga = true;
            info.samples = (uint16_t)n;
            info.match = fgs_fitness_match(&s->fitness, &ga.best);
            if (info.match < s->cfg.turn_check_match) {
                turn_check(s, &ga, &info.match);
            }
            /* a push, not new territory: the scan contradicts space seen free */
            if (info.match < s->cfg.recover_match && s->scans > 1 &&
                fgs_fitness_contradiction(&s->fitness, &ga.best) >= s->cfg.recover_contradiction) {
                info.recovery_tried = true;
                info.recovered = recover(s, scan, &center, &ga, &info.match, false);
            } else if (info.match < s->cfg.shift_match && s->scans > 1) {
                /* a second opinion that is not taken leaves the run as it
                 * was: the random stream goes back to where it stood */
                fgs_rng saved = s->rng;
                info.recovered = recover(s, scan, &center, &ga, &info.match, true);
                info.recovery_tried = info.recovered;
                if (!info.recovered) {
                    s->rng = saved;
                }
            }
            center = ga.best;
            info.generations = ga.generations;
            info.evaluations = ga.evaluations;
            info.best_fitness = ga.best_fitness;
            if (info.match >= s->cfg.min_match) {
                fgs_predictor_reset(&s->predictor);
            }
        }
    }
    /* a scan that still contradicts the map where it was put is not written
     * into it: one bad registration must not spoil the map the next ones
     * (and a recovery) are matched against */
    info.map_skipped = have_ga && info.match < s->cfg.write_min_match &&
                       fgs_fitness_contradiction(&s->fitness, &center) >= s->cfg.recover_contradiction;
    s->pose = center;
    s->last_odom = *odom;
    s->last_stamp_us = scan->stamp_us;
    /* only keyframes go into the map: a rebuild from the store then draws
     * the same map the registration saw */
    if (!info.map_skipped && keyframe_due(s, &center, &info.predicted) &&
        store_keyframe(s, odom, scan, have_ga ? &ga : NULL)) {
        fgs_grid_add_scan(&s->grid, &center, scan, &info.map);
        info.keyframe = true;
    }
    s->scans++;
    fgs_slam_loop_step(s, scan, &info);
    info.pose = s->pose; /* a correction may have moved it */
    info.anchor_id = s->last_kf_id;
    {
        const fgs_keyframe *k = fgs_kf_newest(&s->kf);
        if (k != NULL) {
            fgs_pose_between(&k->pose, &s->pose, &info.anchor_rel);
        }
    }
    s->last = info;
    if (pose_out != NULL) {
        *pose_out = s->pose;
    }
    return FGS_OK;
}

void fgs_slam_finish(fgs_slam *s)
{
    if (s != NULL) {
        fgs_slam_loop_finish(s);
    }
}

bool fgs_slam_busy(const fgs_slam *s) { return s != NULL && s->loop.phase != FGS_LOOP_IDLE; }

const fgs_grid *fgs_slam_map(const fgs_slam *s) { return &s->grid; }

const fgs_slam_step_info *fgs_slam_last_step(const fgs_slam *s) { return &s->last; }

uint32_t fgs_slam_keyframe_count(const fgs_slam *s) { return fgs_kf_count(&s->kf); }

const fgs_keyframe *fgs_slam_keyframe(const fgs_slam *s, uint32_t i) { return fgs_kf_at(&s->kf, i); }

fgs_result fgs_slam_scan_pose(const fgs_slam *s, uint32_t anchor_id, const fgs_pose *anchor_rel, fgs_pose *out)
{
    uint32_t i;
    if (s == NULL || anchor_rel == NULL || out == NULL) {
        return FGS_ERR_ARG;
    }
    i = fgs_kf_find(&s->kf, anchor_id);
    if (i == FGS_KF_NONE) {
        return FGS_ERR_STATE;
    }
    fgs_pose_compose(&fgs_kf_at(&s->kf, i)->pose, anchor_rel, out);
    return FGS_OK;
}

fgs_result fgs_slam_set_surface(fgs_slam *s, fgs_real surface)
{
    if (s == NULL) {
        return FGS_ERR_ARG;
    }
    return fgs_predictor_set_surface(&s->predictor, surface);
}

void fgs_slam_get_stats(const fgs_slam *s, fgs_slam_stats *out)
{
    out->scans = s->scans;
    out->rejected = s->rejected;
    out->keyframes = fgs_kf_count(&s->kf);
    out->keyframe_capacity = s->kf.capacity;
    out->keyframes_thinned = s->kf.thinned;
    out->keyframes_refused = s->kf_refused;
    out->map_tiles = s->grid.tiles;
    out->map_tiles_used = s->grid.tiles_used;
    out->map_writes_dropped = s->grid.tiles_full;
    out->loop = s->loop.stats;
}

fgs_predictor *fgs_slam_predictor(fgs_slam *s) { return &s->predictor; }

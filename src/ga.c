/* Island GA over robot poses (thesis 3.4-3.5.2). */
#include "fgslam/ga.h"

#if FGS_GA_MEMO < 0 || (FGS_GA_MEMO & (FGS_GA_MEMO - 1)) != 0
#error "FGS_GA_MEMO must be 0 or a power of two"
#endif

void fgs_ga_config_default(fgs_ga_config *cfg)
{
    cfg->islands = 6;               /* thesis 4.3.6 uses 6 */
    cfg->island_generations = 10;   /* thesis: n_g = 10 */
    cfg->max_generations = 24;
    cfg->stall_generations = 3;
    cfg->epsilon_m = FGS_R(0.05);   /* one cell */
    cfg->upsilon_rad = FGS_DEG(1.0);
    cfg->mutation_rate = FGS_R(0.5);
    cfg->eligible_fraction = FGS_R(0.3);
    cfg->incest_xy_m = FGS_R(0.01);
    cfg->incest_theta_rad = FGS_DEG(0.2);
    cfg->incest_min_distance = 1;
    cfg->polish_steps = 4;
    cfg->memo = true;
}

typedef struct ga_run {
    const fgs_ga_config *cfg;
    fgs_ga_fitness_fn fit;
    void *ctx;
    fgs_rng *rng;
    fgs_ga_workspace *ws; /* its memo; NULL: none (the polish alone) */
    uint32_t evals;
    uint32_t repeats;
} ga_run;

#if FGS_GA_MEMO > 0
/* A pose's bits (no string.h in the core: a union, as C99 allows). */
typedef union pose_bits {
    fgs_pose pose;
    uint32_t word[3];
} pose_bits;
typedef char pose_bits_cover_the_pose[sizeof(fgs_pose) == sizeof(uint32_t[3]) ? 1 : -1];

static uint32_t memo_slot(const pose_bits *b)
{
    uint32_t m = b->word[0] * 2654435761u ^ b->word[1] * 2246822519u ^ b->word[2] * 3266489917u;
    m ^= m >> 15;
    return m & (FGS_GA_MEMO - 1u);
}
#endif

/* The fitness of *p, from the memo when this run has scored the very same
 * pose (bit for bit) before. */
static int32_t eval(ga_run *r, fgs_pose *p)
{
    p->theta = fgs_angle_wrap(p->theta);
#if FGS_GA_MEMO > 0
    if (r->ws != NULL) {
        pose_bits b, seen;
        uint32_t k, bit;
        fgs_ga_chromosome *m;
        b.pose = *p;
        k = memo_slot(&b);
        bit = 1u << (k & 31u);
        m = &r->ws->memo[k];
        seen.pose = m->pose;
        if ((r->ws->memo_used[k >> 5] & bit) != 0 && seen.word[0] == b.word[0] && seen.word[1] == b.word[1] &&
            seen.word[2] == b.word[2]) {
            r->repeats++;
            return m->fitness;
        }
        r->evals++;
        m->pose = *p;
        m->fitness = r->fit(r->ctx, p);
        r->ws->memo_used[k >> 5] |= bit;
        return m->fitness;
    }
#endif
    r->evals++;
    return r->fit(r->ctx, p);
}

/* Shell sort, fitness descending (stable enough; no libc qsort on bare metal). */
static void sort_desc(fgs_ga_chromosome *a, size_t n)
{
    static const size_t gaps[] = {701, 301, 132, 57, 23, 10, 4, 1};
    size_t gi, i, j;
    for (gi = 0; gi < sizeof gaps / sizeof gaps[0]; gi++) {
        size_t gap = gaps[gi];
        for (i = gap; i < n; i++) {
            fgs_ga_chromosome t = a[i];
            for (j = i; j >= gap && a[j - gap].fitness < t.fitness; j -= gap) {
                a[j] = a[j - gap];
            }
            a[j] = t;
        }
    }
}

/* Roulette wheel on fitness shifted to be positive: eq. 3.18 needs F > 0,
 * and log-domain scores can be negative. */
static size_t roulette(ga_run *r, const fgs_ga_chromosome *a, size_t n, int32_t fmin, uint32_t total)
{
    uint32_t pick, acc = 0;
    size_t i;
    if (total == 0) {
        return fgs_rng_below(r->rng, (uint32_t)n);
    }
    pick = fgs_rng_below(r->rng, total);
    for (i = 0; i < n; i++) {
        acc += (uint32_t)(a[i].fitness - fmin) + 1u;
        if (pick < acc) {
            return i;
        }
    }
    return n - 1;
}

static bool differs(fgs_real a, fgs_real b, fgs_real quantum)
{
    fgs_real d = a - b;
    return d > quantum || d < -quantum;
}

/* Hamming distance of two real-coded chromosomes: genes further apart than
 * the incest quantum. */
static int hamming(const fgs_ga_config *cfg, const fgs_pose *a, const fgs_pose *b)
{
    return (differs(a->x, b->x, cfg->incest_xy_m) ? 1 : 0) + (differs(a->y, b->y, cfg->incest_xy_m) ? 1 : 0) +
           (differs(fgs_angle_wrap(a->theta - b->theta), 0, cfg->incest_theta_rad) ? 1 : 0);
}

static fgs_real *gene(fgs_pose *p, int i)
{
    return i == 0 ? &p->x : (i == 1 ? &p->y : &p->theta);
}

/* HUX: half of the differing genes, chosen without replacement, swap. */
static void hux(ga_run *r, const fgs_pose *a, const fgs_pose *b, fgs_pose *c1, fgs_pose *c2)
{
    int diff[3], nd = 0, i, swaps;
    *c1 = *a;
    *c2 = *b;
    for (i = 0; i < 3; i++) {
        if (*gene(c1, i) != *gene(c2, i)) {
            diff[nd++] = i;
        }
    }
    swaps = (nd + 1) / 2;
    if (nd > 1 && (nd & 1) && fgs_rng_below(r->rng, 2)) {
        swaps = nd / 2; /* odd count: round the half either way */
    }
    for (i = 0; i < swaps; i++) {
        int k = i + (int)fgs_rng_below(r->rng, (uint32_t)(nd - i));
        int g = diff[k];
        fgs_real t = *gene(c1, g);
        diff[k] = diff[i];
        *gene(c1, g) = *gene(c2, g);
        *gene(c2, g) = t;
    }
}

static fgs_real pm(ga_run *r, fgs_real step)
{
    return fgs_rng_below(r->rng, 2) ? step : -step;
}

/* Space mutation: [a, b, 0], a, b in {0, +-eps}, not both 0. Angle
 * mutation: [0, 0, +-ups]. */
static void mutate(ga_run *r, const fgs_pose *p, fgs_pose *out)
{
    const fgs_ga_config *cfg = r->cfg;
    *out = *p;
    if (fgs_rng_below(r->rng, 2)) {
        uint32_t which = fgs_rng_below(r->rng, 3); /* x only, y only, both */
        if (which != 1) out->x += pm(r, cfg->epsilon_m);
        if (which != 0) out->y += pm(r, cfg->epsilon_m);
    } else {
        out->theta += pm(r, cfg->upsilon_rad);
    }
}

/* Diversity: summed spread of the population around its best (cm + 0.1 deg
 * units, integer so that "falls" is exact). */
static int32_t diversity(const fgs_ga_chromosome *a, size_t n)
{
    int32_t d = 0;
    size_t i;
    for (i = 1; i < n; i++) {
        fgs_real dx = fgs_abs(a[i].pose.x - a[0].pose.x), dy = fgs_abs(a[i].pose.y - a[0].pose.y);
        fgs_real dt = fgs_abs(fgs_angle_wrap(a[i].pose.theta - a[0].pose.theta));
        d += FGS_TO_INT(FGS_MUL(dx + dy, FGS_I(100)) + FGS_MUL(dt, FGS_R(572.9578)));
    }
    return d;
}

/* One generation of one island: a[0..n) sorted descending on entry and exit.
 * pool must hold 3n chromosomes. */
static void generation(ga_run *r, fgs_ga_chromosome *a, size_t n, fgs_ga_chromosome *pool)
{
    const fgs_ga_config *cfg = r->cfg;
    size_t m = 0, i, pairs = n / 2, eligible;
    int32_t fmin = a[n - 1].fitness;
    uint32_t total = 0;
    for (i = 0; i < n; i++) {
        pool[m++] = a[i];
        total += (uint32_t)(a[i].fitness - fmin) + 1u;
    }
    /* mutation of the fitter share of the island */
    eligible = (size_t)FGS_TO_INT(FGS_MUL(FGS_I((int32_t)n), cfg->eligible_fraction));
    if (eligible < 1) eligible = 1;
    for (i = 0; i < eligible; i++) {
        if (fgs_rng_unit(r->rng) < cfg->mutation_rate) {
            mutate(r, &a[i].pose, &pool[m].pose);
            pool[m].fitness = eval(r, &pool[m].pose);
            m++;
        }
    }
    /* crossover between roulette-selected parents, incest refused */
    for (i = 0; i < pairs && n >= 2; i++) {
        size_t p = roulette(r, a, n, fmin, total), q = roulette(r, a, n, fmin, total);
        if (p == q || hamming(cfg, &a[p].pose, &a[q].pose) < cfg->incest_min_distance) {
            continue;
        }
        hux(r, &a[p].pose, &a[q].pose, &pool[m].pose, &pool[m + 1].pose);
        pool[m].fitness = eval(r, &pool[m].pose);
        pool[m + 1].fitness = eval(r, &pool[m + 1].pose);
        m += 2;
    }
    /* cross-generational elitist survival */
    sort_desc(pool, m);
    for (i = 0; i < n; i++) {
        a[i] = pool[i];
    }
}

/* Islands by spatial position: angular sectors around the cloud's first
 * sample (the odometry prediction), with the inner disc as one island. */
static size_t split_islands(const fgs_ga_config *cfg, fgs_ga_workspace *ws, size_t n, size_t start[],
                            size_t len[])
{
    size_t k = cfg->islands, i, j, isl;
    fgs_real cx = ws->pop[0].pose.x, cy = ws->pop[0].pose.y, rmax = 0;
    if (k > n / 2) k = n / 2;
    if (k < 1) k = 1;
    for (i = 0; i < n; i++) {
        fgs_real d = fgs_hypot(ws->pop[i].pose.x - cx, ws->pop[i].pose.y - cy);
        if (d > rmax) rmax = d;
    }
    for (i = 0; i < n; i++) {
        fgs_real dx = ws->pop[i].pose.x - cx, dy = ws->pop[i].pose.y - cy;
        if (k == 1 || fgs_hypot(dx, dy) <= FGS_MUL(rmax, FGS_R(0.35))) {
            ws->island_of[i] = 0;
        } else {
            fgs_real a = fgs_atan2(dy, dx) + FGS_PI; /* 0 .. 2 pi */
            size_t sec = (size_t)FGS_TO_INT(FGS_DIV(FGS_MUL(a, FGS_I((int32_t)(k - 1))), FGS_TWO_PI));
            if (sec >= k - 1) sec = k - 2;
            ws->island_of[i] = (uint16_t)(1 + sec);
        }
    }
    /* islands with fewer than 2 members join island 0 */
    for (isl = 1; isl < k; isl++) {
        size_t c = 0;
        for (i = 0; i < n; i++) c += ws->island_of[i] == isl;
        if (c < 2) {
            for (i = 0; i < n; i++) {
                if (ws->island_of[i] == isl) ws->island_of[i] = 0;
            }
        }
    }
    /* counting sort into contiguous slices via the pool */
    j = 0;
    {
        size_t out = 0;
        for (isl = 0; isl < k; isl++) {
            size_t c = 0;
            for (i = 0; i < n; i++) {
                if (ws->island_of[i] == isl) {
                    ws->pool[out + c] = ws->pop[i];
                    c++;
                }
            }
            if (c > 0) {
                start[j] = out;
                len[j] = c;
                j++;
                out += c;
            }
        }
        for (i = 0; i < n; i++) ws->pop[i] = ws->pool[i];
    }
    return j;
}

static void polish(ga_run *r, fgs_ga_chromosome *best)
{
    const fgs_ga_config *cfg = r->cfg;
    fgs_real sxy = cfg->epsilon_m / 2, sth = cfg->upsilon_rad / 2;
    uint16_t level;
    for (level = 0; level < cfg->polish_steps; level++) {
        int rounds;
        for (rounds = 0; rounds < 4; rounds++) {
            bool improved = false;
            int mv;
            for (mv = 0; mv < 6; mv++) {
                fgs_ga_chromosome c = *best;
                fgs_real d = (mv & 1) ? -FGS_ONE : FGS_ONE;
                if (mv < 2) c.pose.x += FGS_MUL(d, sxy);
                else if (mv < 4) c.pose.y += FGS_MUL(d, sxy);
                else c.pose.theta += FGS_MUL(d, sth);
                c.fitness = eval(r, &c.pose);
                if (c.fitness > best->fitness) {
                    *best = c;
                    improved = true;
                }
            }
            if (!improved) break;
        }
        sxy /= 2;
        sth /= 2;
    }
}

void fgs_ga_polish(const fgs_ga_config *cfg, fgs_ga_fitness_fn fitness, void *ctx, fgs_ga_chromosome *best,
                   uint32_t *evaluations)
{
    ga_run r;
    if (cfg == NULL || fitness == NULL || best == NULL) return;
    r.cfg = cfg;
    r.fit = fitness;
    r.ctx = ctx;
    r.rng = NULL;
    r.ws = NULL;
    r.evals = 0;
    r.repeats = 0;
    polish(&r, best);
    if (evaluations != NULL) *evaluations += r.evals;
}

fgs_result fgs_ga_run(const fgs_ga_config *cfg, fgs_ga_workspace *ws, const fgs_pose *initial, size_t count,
                      fgs_ga_fitness_fn fitness, void *ctx, fgs_rng *rng, fgs_ga_result *out)
{
    ga_run r;
    size_t start[FGS_GA_MAX_ISLANDS], len[FGS_GA_MAX_ISLANDS], k, i, j;
    uint16_t gen = 0, stall = 0;
    int32_t best_seen, div_prev;
    fgs_ga_chromosome best;
    if (cfg == NULL || ws == NULL || initial == NULL || fitness == NULL || rng == NULL || out == NULL ||
        count == 0 || count > FGS_GA_MAX_POP || cfg->islands == 0 || cfg->islands > FGS_GA_MAX_ISLANDS ||
        cfg->max_generations == 0) {
        return FGS_ERR_ARG;
    }
    r.cfg = cfg;
    r.fit = fitness;
    r.ctx = ctx;
    r.rng = rng;
    r.ws = (cfg->memo && FGS_GA_MEMO > 0) ? ws : NULL;
    r.evals = 0;
    r.repeats = 0;
#if FGS_GA_MEMO > 0
    for (i = 0; i < sizeof ws->memo_used / sizeof ws->memo_used[0]; i++) {
        ws->memo_used[i] = 0;
    }
#endif
    for (i = 0; i < count; i++) {
        ws->pop[i].pose = initial[i];
        ws->pop[i].fitness = eval(&r, &ws->pop[i].pose);
    }
    k = split_islands(cfg, ws, count, start, len);
    for (j = 0; j < k; j++) {
        sort_desc(ws->pop + start[j], len[j]);
    }
    /* islands evolve apart for n_g generations */
    while (gen < cfg->island_generations && gen < cfg->max_generations && k > 1) {
        for (j = 0; j < k; j++) {
            generation(&r, ws->pop + start[j], len[j], ws->pool);
        }
        gen++;
    }
    /* merged: until the best repeats and diversity stops growing */
    sort_desc(ws->pop, count);
    best_seen = ws->pop[0].fitness;
    div_prev = diversity(ws->pop, count);
    while (gen < cfg->max_generations) {
        int32_t div;
        generation(&r, ws->pop, count, ws->pool);
        gen++;
        div = diversity(ws->pop, count);
        if (ws->pop[0].fitness > best_seen) {
            best_seen = ws->pop[0].fitness;
            stall = 0;
        } else {
            stall++;
        }
        if (stall >= cfg->stall_generations && div <= div_prev) {
            break;
        }
        div_prev = div;
    }
    best = ws->pop[0];
    polish(&r, &best);
    out->best = best.pose;
    out->best_fitness = best.fitness;
    out->generations = gen;
    out->evaluations = r.evals;
    out->repeats = r.repeats;
    out->elite_count = 0;
    for (i = 0; i < count && out->elite_count < FGS_KEYFRAME_ELITE; i++) {
        out->elite[out->elite_count++] = ws->pop[i];
    }
    out->elite[0] = best;
    return FGS_OK;
}

/*
 * fgs_ga: the island genetic algorithm that searches the robot pose
 * (thesis 3.4-3.5.2).
 *
 * Chromosomes are real-coded poses (x, y, theta). The initial population is
 * the predictor's sample cloud, split into islands by spatial position. Each
 * island evolves n_g generations on its own: fitness-proportional parent
 * selection (eq. 3.18), HUX crossover (eq. 3.19-3.20) refused between parents
 * closer than the incest threshold, space mutation (+-epsilon on x and/or y)
 * and angle mutation (+-upsilon on theta) for the chromosomes whose fitness is
 * high in their island, and cross-generational elitist survival (parents and
 * offspring compete). Then the islands merge and evolve until the best
 * fitness has repeated `stall_generations` times with falling diversity, or
 * `max_generations` is reached. A greedy polish with shrinking steps ends the
 * search (sub-cell accuracy the constant-step mutations cannot reach).
 *
 * The fitness is a callback so the GA knows nothing of maps; slam.c plugs in
 * fgs_fitness_eval. It must depend on the pose alone during a run: crossover
 * recombines genes that already exist and mutation moves on a lattice, so
 * about half of the poses a run scores are repeats (ACES replay: 46 %), and
 * the run answers those from a memo of FGS_GA_MEMO slots (the last pose
 * scored per slot, found by the pose's bits: the result is the same as
 * calling the fitness again). Deterministic for a given rng state.
 *
 * Memory: fgs_ga_workspace is ~ 4 * FGS_GA_MAX_POP * 16 bytes plus
 * FGS_GA_MEMO * 16 bytes; no heap.
 */
#ifndef FGS_GA_H
#define FGS_GA_H

#include "common.h"

typedef int32_t (*fgs_ga_fitness_fn)(void *ctx, const fgs_pose *pose);

typedef struct fgs_ga_config {
    uint16_t islands;           /* m: islands, 1..FGS_GA_MAX_ISLANDS */
    uint16_t island_generations;/* n_g: generations before the merge (thesis: 10) */
    uint16_t max_generations;   /* bound on all generations, islands + merged */
    uint16_t stall_generations; /* merged phase ends after this many repeats of the best */
    fgs_real epsilon_m;         /* space mutation step */
    fgs_real upsilon_rad;       /* angle mutation step */
    fgs_real mutation_rate;     /* u_r: share of eligible chromosomes mutated per generation */
    fgs_real eligible_fraction; /* top share of an island (by fitness) eligible for mutation */
    fgs_real incest_xy_m;       /* genes closer than this count as equal (Hamming distance) */
    fgs_real incest_theta_rad;
    uint16_t incest_min_distance; /* crossover needs at least this many differing genes */
    uint16_t polish_steps;      /* halvings of the greedy polish; 0 = none */
    bool memo;                  /* answer repeated poses from the memo (default; the same result, fewer calls) */
} fgs_ga_config;

typedef struct fgs_ga_chromosome {
    fgs_pose pose;
    int32_t fitness;
} fgs_ga_chromosome;

typedef struct fgs_ga_result {
    fgs_pose best;
    int32_t best_fitness;
    uint16_t generations;     /* generations run, islands + merged */
    uint32_t evaluations;     /* fitness calls (the memo's answers not counted) */
    uint32_t repeats;         /* poses answered from the memo */
    uint16_t elite_count;     /* chromosomes in elite[] */
    fgs_ga_chromosome elite[FGS_KEYFRAME_ELITE]; /* best of the terminating generation */
} fgs_ga_result;

typedef struct fgs_ga_workspace {
    fgs_ga_chromosome pop[FGS_GA_MAX_POP];
    fgs_ga_chromosome pool[3 * FGS_GA_MAX_POP];
    uint16_t island_of[FGS_GA_MAX_POP];
#if FGS_GA_MEMO > 0
    fgs_ga_chromosome memo[FGS_GA_MEMO];       /* scored poses, by hash of the pose's bits */
    uint32_t memo_used[(FGS_GA_MEMO + 31) / 32]; /* which slots this run filled */
#endif
} fgs_ga_workspace;

FGS_API void fgs_ga_config_default(fgs_ga_config *cfg);

/* Runs the search from `count` initial poses (1..FGS_GA_MAX_POP).
 * FGS_ERR_ARG on NULL, count out of range or a bad config. */
FGS_API fgs_result fgs_ga_run(const fgs_ga_config *cfg, fgs_ga_workspace *ws, const fgs_pose *initial,
                              size_t count, fgs_ga_fitness_fn fitness, void *ctx, fgs_rng *rng,
                              fgs_ga_result *out);

/* The greedy polish alone (what fgs_ga_run ends with), from *best with its
 * fitness under `fitness`: cfg->polish_steps halvings of epsilon / 2 and
 * upsilon / 2. Adds the evaluations to *evaluations (may be NULL). */
FGS_API void fgs_ga_polish(const fgs_ga_config *cfg, fgs_ga_fitness_fn fitness, void *ctx, fgs_ga_chromosome *best,
                           uint32_t *evaluations);

#endif /* FGS_GA_H */

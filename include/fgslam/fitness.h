/*
 * fgs_fitness: the likelihood of a scan at a candidate pose in the map
 * (thesis 3.4.4), in scaled integers so nothing underflows.
 *
 * Two heuristics: objects are opaque (a beam that passes through a mapped
 * obstacle before its end is unlikely) and space seen free cannot be occupied
 * (an end point on cells the map knows free is unlikely). The end-point term
 * reads the grid's likelihood field with bilinear interpolation; the opacity
 * term probes a few points along a subset of beams.
 *
 * fgs_fitness_prepare turns a scan into end points in the robot frame once;
 * fgs_fitness_eval is then the GA's hot path: O(beams), no trig.
 */
#ifndef FGS_FITNESS_H
#define FGS_FITNESS_H

#include "common.h"
#include "grid.h"

#define FGS_FITNESS_PROBES 2 /* opacity probes per probed beam */
#define FGS_FITNESS_PRIOR_MAX 8388608 /* motion-prior penalty cap (2^23) */

typedef struct fgs_fitness {
    const fgs_grid *grid;
    int32_t field_width;             /* the plane read (fine or coarse field): its extent */
    int32_t field_height;
    fgs_real cell_m;                 /* that plane's cell size */
    bool coarse;                     /* coarse plane: end points only, no penalties */
    uint16_t count;                  /* beams prepared */
    fgs_real ex[FGS_MAX_BEAMS];      /* end points, robot frame, in cells */
    fgs_real ey[FGS_MAX_BEAMS];
    fgs_real rx[FGS_MAX_BEAMS];      /* sweep scratch: rotated end points */
    fgs_real ry[FGS_MAX_BEAMS];
    uint16_t probe_count;            /* beams with opacity probes */
    fgs_real px[FGS_MAX_BEAMS / 4 + 1][FGS_FITNESS_PROBES];
    fgs_real py[FGS_MAX_BEAMS / 4 + 1][FGS_FITNESS_PROBES];
    int32_t free_penalty;            /* per end point on known-free space */
    int32_t opaque_penalty;          /* per probe on an occupied cell */
    fgs_pose prior;                  /* odometry prediction (motion prior) */
    /* float: penalty per (m / r_s)^2 and per (rad / r_theta)^2, i.e.
     * weight / r^2; fixed: 1 / r_s and 1 / r_theta (weight / r^2 leaves
     * Q16.16: 1e5 / 0.25^2). 0 = no prior in both. */
    fgs_real prior_k_xy;
    fgs_real prior_k_theta;
    int32_t prior_weight;            /* penalty at one radius; 0 = no prior */
} fgs_fitness;

/* Prepares the scan (every stride-th returned beam). FGS_ERR_ARG on NULL or
 * stride 0; a scan with no returns prepares 0 beams (fitness then 0). */
FGS_API fgs_result fgs_fitness_prepare(fgs_fitness *f, const fgs_grid *grid, const fgs_scan *scan, uint16_t stride);
/* The same on the grid's coarse field (FGS_GRID_COARSE x the cell size):
 * end-point likelihood only, for wide searches. */
FGS_API fgs_result fgs_fitness_prepare_coarse(fgs_fitness *f, const fgs_grid *grid, const fgs_scan *scan,
                                              uint16_t stride);

typedef struct fgs_fitness_sweep_config {
    fgs_real radius_m;        /* positions on a square lattice inside this disc around the centre */
    fgs_real step_m;          /* lattice step */
    fgs_real half_angle_rad;  /* headings in centre +- this (pi: all round) */
    fgs_real angle_step_rad;
} fgs_fitness_sweep_config;

/* Exhaustive lattice search around center: writes the best `capacity`
 * basins, best first, and their number to *count; a pose in the same basin
 * as a kept one (fgs_fitness_same_basin) replaces the first such basin it
 * beats or is dropped (two neighbours can both stay). Cost: lattice points
 * x prepared beams, with no trig inside the loop. The GA then starts from
 * these basins. */
FGS_API fgs_result fgs_fitness_sweep(fgs_fitness *f, const fgs_pose *center,
                                     const fgs_fitness_sweep_config *cfg, fgs_pose *best, int32_t *best_fitness,
                                     size_t capacity, size_t *count);
/* Within one lattice step (in x and in y) and one angle step of each other. */
FGS_API bool fgs_fitness_same_basin(const fgs_fitness_sweep_config *cfg, const fgs_pose *a, const fgs_pose *b);

/* Motion prior p(x | u): a quadratic penalty weight * ((d / r_s)^2 +
 * (dtheta / r_theta)^2) around the odometry prediction, so that where the map
 * cannot tell poses apart (a corridor's length) the odometry decides.
 * An integer (truncated in float, rounded in Q16.16), capped at
 * FGS_FITNESS_PRIOR_MAX. weight 0
 * disables it (the default after prepare). */
FGS_API void fgs_fitness_set_prior(fgs_fitness *f, const fgs_pose *center, fgs_real r_s_m, fgs_real r_theta_rad,
                                   int32_t weight);
/* Score of the prepared scan at robot pose `pose`: higher is better. */
FGS_API int32_t fgs_fitness_eval(const fgs_fitness *f, const fgs_pose *pose);
/* Share (0..1) of prepared end points that land within the field's reach of
 * an occupied cell: how well the scan overlaps the map. */
FGS_API fgs_real fgs_fitness_match(const fgs_fitness *f, const fgs_pose *pose);
/* The match share among the end points that land in known map (seen cells
 * or structure): a pose looking half into unexplored space is judged on
 * the half the map can speak for. *known_share: that half's share of all
 * end points. */
FGS_API fgs_real fgs_fitness_known_match(const fgs_fitness *f, const fgs_pose *pose, fgs_real *known_share);
/* Share (0..1) of prepared end points that land on cells the map knows to
 * be free, away from any structure: what a wrong pose shows, where a pose in
 * new territory shows end points in unknown space instead. */
FGS_API fgs_real fgs_fitness_contradiction(const fgs_fitness *f, const fgs_pose *pose);

/* Beam stride so that at most `beams` returned beams are used. */
FGS_API uint16_t fgs_fitness_stride(const fgs_scan *scan, uint16_t beams);
/* fgs_fitness_eval as the GA's fitness callback (ctx: the fgs_fitness). */
FGS_API int32_t fgs_fitness_ga_cb(void *ctx, const fgs_pose *pose);

#endif /* FGS_FITNESS_H */

/* Synthetic worlds for tests: line-segment maps and a ray-cast laser. */
#ifndef FGS_TEST_SYNTH_H
#define FGS_TEST_SYNTH_H

#include "fgslam/grid.h"

#define SYNTH_MAX_SEGS 256

typedef struct synth_world {
    int count;
    double x0[SYNTH_MAX_SEGS], y0[SYNTH_MAX_SEGS], x1[SYNTH_MAX_SEGS], y1[SYNTH_MAX_SEGS];
} synth_world;

void synth_clear(synth_world *w);
void synth_segment(synth_world *w, double x0, double y0, double x1, double y1);
/* Axis-aligned rectangle outline. */
void synth_box(synth_world *w, double x0, double y0, double x1, double y1);
/* An office-like room of size sx x sy with a few pillars and notches, so
 * that a scan constrains all three pose components. */
void synth_room(synth_world *w, double sx, double sy);
/* Ray-casts a scan of n beams over 180 deg from a robot pose (laser at the
 * robot's origin); max_range in metres; noise_m: uniform range noise from
 * the given seed (0 for none). */
void synth_scan(const synth_world *w, double x, double y, double theta, int n, double max_range,
                double noise_m, uint32_t seed, fgs_scan *out);

/* An 8 x 6 m synth_room mapped into a cells x cells grid at 5 cm (origin
 * -10 m, -10 m) from two scans at the origin, facing 0 and pi, as a robot
 * would have built it. Returns the grid's storage (malloc: free it), or NULL. */
uint8_t *synth_mapped_room(synth_world *w, fgs_grid *g, int32_t cells, fgs_scan *scratch);

/* Brute force: the field (coarse: the coarse field) a grid should hold at
 * (x, y): the best kernel over occupied cells within the radius. */
uint8_t synth_field_reference(const fgs_grid *g, int32_t x, int32_t y, bool coarse);

#endif

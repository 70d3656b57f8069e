#include "synth.h"

#include <math.h>
#include <stdlib.h>

void synth_clear(synth_world *w) { w->count = 0; }

void synth_segment(synth_world *w, double x0, double y0, double x1, double y1)
{
    if (w->count < SYNTH_MAX_SEGS) {
        w->x0[w->count] = x0;
        w->y0[w->count] = y0;
        w->x1[w->count] = x1;
        w->y1[w->count] = y1;
        w->count++;
    }
}

void synth_box(synth_world *w, double x0, double y0, double x1, double y1)
{
    synth_segment(w, x0, y0, x1, y0);
    synth_segment(w, x1, y0, x1, y1);
    synth_segment(w, x1, y1, x0, y1);
    synth_segment(w, x0, y1, x0, y0);
}

void synth_room(synth_world *w, double sx, double sy)
{
    double hx = sx / 2, hy = sy / 2;
    synth_box(w, -hx, -hy, hx, hy);
    synth_box(w, -hx + 1.0, -hy + 1.0, -hx + 1.4, -hy + 1.3);  /* pillars */
    synth_box(w, hx - 1.8, hy - 1.5, hx - 1.2, hy - 1.1);
    synth_box(w, 0.3 * hx, -0.4 * hy, 0.3 * hx + 0.3, -0.4 * hy + 0.5);
    synth_segment(w, -0.2 * hx, hy, -0.2 * hx, hy - 0.8);       /* a notch */
    synth_segment(w, hx, -0.3 * hy, hx - 0.6, -0.3 * hy);
}

static double cast(const synth_world *w, double ox, double oy, double dx, double dy, double max_range)
{
    double best = max_range;
    int i;
    for (i = 0; i < w->count; i++) {
        double ex = w->x1[i] - w->x0[i], ey = w->y1[i] - w->y0[i];
        double den = dx * ey - dy * ex;
        double t, u;
        if (fabs(den) < 1e-12) {
            continue;
        }
        t = ((w->x0[i] - ox) * ey - (w->y0[i] - oy) * ex) / den;
        u = ((w->x0[i] - ox) * dy - (w->y0[i] - oy) * dx) / den;
        if (t > 1e-6 && u >= 0.0 && u <= 1.0 && t < best) {
            best = t;
        }
    }
    return best;
}

void synth_scan(const synth_world *w, double x, double y, double theta, int n, double max_range,
                double noise_m, uint32_t seed, fgs_scan *out)
{
    double step = 3.14159265358979323846 / (n - 1);
    fgs_rng rng;
    int i;
    fgs_rng_seed(&rng, seed);
    fgs_scan_init(out, (uint16_t)n, FGS_FROM_DOUBLE(-3.14159265358979323846 / 2), FGS_FROM_DOUBLE(step),
                  FGS_FROM_DOUBLE(max_range));
    for (i = 0; i < n; i++) {
        double a = theta - 3.14159265358979323846 / 2 + i * step;
        double r = cast(w, x, y, cos(a), sin(a), max_range);
        if (noise_m > 0) {
            r += noise_m * FGS_TO_DOUBLE(fgs_rng_sym(&rng));
        }
        if (r < max_range) {
            fgs_scan_set_range_mm(out, (uint16_t)i, (int32_t)(r * 1000.0 + 0.5), NULL);
        }
    }
}

uint8_t *synth_mapped_room(synth_world *w, fgs_grid *g, int32_t cells, fgs_scan *scratch)
{
    fgs_pose origin = {FGS_R(-10), FGS_R(-10), 0};
    fgs_pose p = {0, 0, 0};
    size_t n = fgs_grid_bytes_needed(cells, cells);
    uint8_t *mem = malloc(n);
    if (mem == NULL || fgs_grid_init(g, mem, n, cells, cells, FGS_R(0.05), &origin) != FGS_OK) {
        free(mem);
        return NULL;
    }
    synth_clear(w);
    synth_room(w, 8.0, 6.0);
    synth_scan(w, 0, 0, 0, 181, 30, 0, 1, scratch);
    fgs_grid_add_scan(g, &p, scratch, NULL);
    p.theta = FGS_R(3.1415926);
    synth_scan(w, 0, 0, 3.1415926, 181, 30, 0, 1, scratch);
    fgs_grid_add_scan(g, &p, scratch, NULL);
    return mem;
}

uint8_t synth_field_reference(const fgs_grid *g, int32_t x, int32_t y, bool coarse)
{
    int32_t w = coarse ? g->coarse_width : g->width, h = coarse ? g->coarse_height : g->height, dx, dy;
    uint8_t best = 0;
    for (dy = -FGS_GRID_FIELD_RADIUS; dy <= FGS_GRID_FIELD_RADIUS; dy++) {
        for (dx = -FGS_GRID_FIELD_RADIUS; dx <= FGS_GRID_FIELD_RADIUS; dx++) {
            int32_t ox = x + dx, oy = y + dy, d2 = 64 * (dx * dx + dy * dy);
            bool occ;
            if (ox < 0 || oy < 0 || ox >= w || oy >= h) continue;
            occ = coarse ? fgs_grid_coarse_count(g, ox, oy) != 0 : fgs_grid_get(g, ox, oy) >= FGS_GRID_OCC_MIN;
            if (occ && d2 < FGS_GRID_KERNEL_TABLE && g->kernel[d2] > best) best = g->kernel[d2];
        }
    }
    return best;
}

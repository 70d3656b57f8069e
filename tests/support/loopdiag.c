#include "loopdiag.h"

#include <stdio.h>
#include <stdlib.h>

uint32_t loopdiag_first_seed(void)
{
    const char *e = getenv("FGS_TEST_SEED");
    return e != NULL ? (uint32_t)strtoul(e, NULL, 10) : 1u;
}

const fgs_loop_event *loopdiag_event(const fgs_slam *s)
{
    const fgs_loop_event *e = &fgs_slam_last_step(s)->loop;
    if (e->verdict == FGS_LOOP_NONE) return NULL;
    if (getenv("FGS_TEST_VERBOSE") != NULL) {
        printf("  scan %u ~ %u verdict %d correction %.3f %.3f %.2f deg match %.2f\n", (unsigned)e->scan_id,
               (unsigned)e->matched_id, (int)e->verdict, FGS_TO_DOUBLE(e->correction.x), FGS_TO_DOUBLE(e->correction.y),
               FGS_TO_DOUBLE(e->correction.theta) * 57.29578, FGS_TO_DOUBLE(e->match));
    }
    return e;
}

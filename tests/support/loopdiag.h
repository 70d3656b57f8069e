/* Helpers the loop-closure suites share. */
#ifndef FGS_TEST_LOOPDIAG_H
#define FGS_TEST_LOOPDIAG_H

#include "fgslam/slam.h"

/* The first GA seed of a test's window: $FGS_TEST_SEED, else 1. */
uint32_t loopdiag_first_seed(void);
/* With $FGS_TEST_VERBOSE set, prints the last step's loop event (if any);
 * returns it, or NULL when the step had none. */
const fgs_loop_event *loopdiag_event(const fgs_slam *s);

#endif

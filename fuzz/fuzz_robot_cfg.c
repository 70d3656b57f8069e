/* libFuzzer harness: fgslam-robot's configuration file reader (KEY=VALUE
 * lines, '#' comments), tools/lib/robot_cfg.c, linked as it is in the robot.
 * The input is written to a scratch file in $TMPDIR and read with
 * fgs_rcfg_file().
 *
 * Checked: every text field stays NUL-terminated inside its array, the
 * error message too, and an accepted file leaves each value in the domain
 * the reader promises. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fgslam/lms200.h"
#include "fuzz.h"
#include "robot_cfg.h"

static char path[256];

static bool terminated(const char *s, size_t cap) { return memchr(s, '\0', cap) != NULL; }

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fgs_rcfg c;
    FILE *f;
    fgs_result r;
    uint8_t mode;
    char err[FGS_RCFG_ERROR_CHARS];
    if (path[0] == '\0') {
        const char *tmp = getenv("TMPDIR");
        snprintf(path, sizeof path, "%s/fgs_fuzz_robot_%ld.cfg", tmp != NULL ? tmp : "/tmp", (long)getpid());
    }
    f = fopen(path, "wb");
    if (f == NULL || fwrite(data, 1, size, f) != size || fclose(f) != 0) {
        abort();
    }
    fgs_rcfg_default(&c);
    memset(err, 'x', sizeof err);
    r = fgs_rcfg_file(&c, path, err, sizeof err);
    FUZZ_CHECK(r == FGS_OK || r == FGS_ERR_ARG);
    FUZZ_CHECK(r == FGS_OK || terminated(err, sizeof err));
    FUZZ_CHECK(terminated(c.lms_port, sizeof c.lms_port));
    FUZZ_CHECK(terminated(c.pioneer_port, sizeof c.pioneer_port));
    FUZZ_CHECK(terminated(c.out, sizeof c.out));
    FUZZ_CHECK(terminated(c.fis, sizeof c.fis));
    /* accepted or not, every field is in its domain: a refused value is never stored */
    FUZZ_CHECK(fgs_lms_baud_mode(c.lms_baud, &mode) == FGS_OK);
    FUZZ_CHECK(c.lms_angle == 100 || c.lms_angle == 180);
    FUZZ_CHECK(c.lms_res_cdeg == 25 || c.lms_res_cdeg == 50 || c.lms_res_cdeg == 100);
    FUZZ_CHECK(c.lms_units == FGS_LMS_UNITS_CM || c.lms_units == FGS_LMS_UNITS_MM);
    FUZZ_CHECK(c.map_cells >= 16 && c.map_cells <= 32768);
    FUZZ_CHECK(c.resolution >= 0.001 && c.resolution <= 10);
    FUZZ_CHECK(c.save_every >= 1);
    FUZZ_CHECK(c.pulse >= 0.05 && c.pulse <= 1.9);
    FUZZ_CHECK(c.keyframes >= 0 && c.keyframes <= 65535);
    FUZZ_CHECK(c.lms_config_timeout >= 0.05 && c.lms_config_timeout <= 120);
    FUZZ_CHECK(c.lms_baud_settle >= 0 && c.lms_baud_settle <= 5);
    unlink(path);
    return 0;
}

/*
 * fgslam-map: loads a map snapshot (snapshot.h) and shows or exports it.
 *
 *   fgslam-map info SNAPSHOT
 *   fgslam-map check SNAPSHOT
 *   fgslam-map export SNAPSHOT -o DIR [--base NAME] [--margin CELLS]
 *
 * info prints the header and what the map holds; check prints nothing and
 * only answers with its exit code; export writes DIR/NAME.pgm + .yaml
 * (ROS map_server, one cell a pixel) and DIR/NAME.png (NAME defaults to
 * "map"; at most FGS_EXPORT_PNG_MAX_PIXELS pixels, export.h). A damaged or
 * truncated snapshot is refused with a message naming the problem. Exit
 * codes: 0 ok, 1 usage, 2 snapshot refused or unreadable, 3 output error.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "export.h"
#include "snapshot_io.h"

#define EXIT_USAGE 1
#define EXIT_INPUT 2
#define EXIT_OUTPUT 3

static void usage(FILE *f)
{
    fprintf(f, "usage: fgslam-map info SNAPSHOT\n"
               "       fgslam-map check SNAPSHOT\n"
               "       fgslam-map export SNAPSHOT -o DIR [--base NAME] [--margin CELLS]\n"
               "export writes NAME.pgm + NAME.yaml (ROS map_server, one cell a pixel) and NAME.png\n"
               "(a map of more than %lu cells shrunk to fit that many pixels)\n",
               (unsigned long)FGS_EXPORT_PNG_MAX_PIXELS);
}

static void print_info(const char *path, const fgs_snapshot_info *in, const fgs_grid *g)
{
    uint32_t occ = 0, free_cells = 0;
    int32_t x, y;
    for (y = g->seen_min_y; y <= g->seen_max_y; y++) { /* nothing is seen outside */
        for (x = g->seen_min_x; x <= g->seen_max_x; x++) {
            fgs_cell_state s = fgs_grid_state(g, x, y);
            occ += s == FGS_CELL_OCCUPIED;
            free_cells += s == FGS_CELL_FREE;
        }
    }
    printf("file %s\n", path);
    printf("version %u\n", (unsigned)in->version);
    printf("size %ld x %ld cells\n", (long)in->width, (long)in->height);
    printf("window %ld %ld, %ld x %ld cells\n", (long)in->win_x, (long)in->win_y, (long)in->win_w, (long)in->win_h);
    printf("tiles %lu used of %lu\n", (unsigned long)g->tiles_used, (unsigned long)g->tiles);
    printf("resolution %.6f m\n", (double)in->resolution_um * 1e-6);
    printf("origin %.6f %.6f m\n", (double)in->origin_x_um * 1e-6, (double)in->origin_y_um * 1e-6);
    printf("field %s\n", (in->flags & FGS_SNAPSHOT_FIELD) ? "stored" : "recomputed");
    printf("seq %lu\n", (unsigned long)in->seq);
    printf("stamp_us %lld\n", (long long)in->stamp_us);
    printf("bytes %lu\n", (unsigned long)in->total_bytes);
    printf("occupied %lu\n", (unsigned long)occ);
    printf("free %lu\n", (unsigned long)free_cells);
    if (g->seen_max_x >= 0) {
        printf("seen %ld %ld .. %ld %ld\n", (long)g->seen_min_x, (long)g->seen_min_y, (long)g->seen_max_x,
               (long)g->seen_max_y);
    } else {
        printf("seen none\n");
    }
}

static bool make_dir(const char *dir)
{
    struct stat st;
    if (mkdir(dir, 0777) != 0 && errno != EEXIST) {
        return false;
    }
    return stat(dir, &st) == 0 && S_ISDIR(st.st_mode);
}

int main(int argc, char **argv)
{
    const char *cmd, *snap, *dir = NULL, *base = "map";
    long margin = -1;
    fgs_grid g;
    fgs_snapshot_info info;
    void *mem = NULL;
    char err[512];
    int i, code = 0;
    if (argc >= 2 && (strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "--help") == 0)) {
        usage(stdout);
        return 0;
    }
    if (argc < 3) {
        usage(stderr);
        return EXIT_USAGE;
    }
    cmd = argv[1];
    snap = argv[2];
    if (strcmp(cmd, "info") != 0 && strcmp(cmd, "check") != 0 && strcmp(cmd, "export") != 0) {
        fprintf(stderr, "fgslam-map: unknown command %s\n", cmd);
        usage(stderr);
        return EXIT_USAGE;
    }
    for (i = 3; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(cmd, "export") != 0 || i + 1 == argc) {
            fprintf(stderr, "fgslam-map: unexpected argument %s\n", a);
            return EXIT_USAGE;
        }
        if (strcmp(a, "-o") == 0) {
            dir = argv[++i];
        } else if (strcmp(a, "--base") == 0) {
            base = argv[++i];
            if (base[0] == '\0' || strchr(base, '/') != NULL) {
                fprintf(stderr, "fgslam-map: --base takes a file name without '/'\n");
                return EXIT_USAGE;
            }
        } else if (strcmp(a, "--margin") == 0) {
            char *end;
            margin = strtol(argv[++i], &end, 10);
            if (*end != '\0' || end == argv[i] || margin < 0 || margin > 100000) {
                fprintf(stderr, "fgslam-map: --margin takes 0..100000 cells\n");
                return EXIT_USAGE;
            }
        } else {
            fprintf(stderr, "fgslam-map: unknown option %s\n", a);
            return EXIT_USAGE;
        }
    }
    if (strcmp(cmd, "export") == 0 && dir == NULL) {
        fprintf(stderr, "fgslam-map: export needs -o DIR\n");
        return EXIT_USAGE;
    }
    if (fgs_snapio_load(snap, &g, &mem, &info, err, sizeof err) != FGS_OK) {
        fprintf(stderr, "fgslam-map: %s\n", err);
        return EXIT_INPUT;
    }
    if (strcmp(cmd, "info") == 0) {
        print_info(snap, &info, &g);
    } else if (strcmp(cmd, "export") == 0) {
        fgs_export_config cfg;
        fgs_export_config_default(&cfg);
        if (margin >= 0) {
            cfg.margin_cells = (int32_t)margin;
        }
        if (!make_dir(dir)) {
            fprintf(stderr, "fgslam-map: cannot create %s: %s\n", dir, strerror(errno));
            code = EXIT_OUTPUT;
        } else if (fgs_export_map(&g, &cfg, dir, base, NULL, 0, err, sizeof err) != FGS_OK) {
            fprintf(stderr, "fgslam-map: %s\n", err);
            code = EXIT_OUTPUT;
        }
    }
    free(mem);
    return code;
}

/*
 * fgslam-replay: maps a CARMEN log with fgs_slam and writes the results.
 *
 *   fgslam-replay LOG -o DIR [options]
 *
 * DIR gets trajectory.tum (one line per registered scan, t x y z qx qy qz qw,
 * poses from the keyframe store where it still holds the scan), map.pgm +
 * map.yaml (ROS map_server, one cell a pixel), map.png (map and trajectory,
 * shrunk to at most FGS_EXPORT_PNG_MAX_PIXELS pixels) and stats.csv (one
 * line per registered scan). Exit codes: 0 ok, 1 usage, 2 input error (log
 * unreadable or without scans; any malformed line with --strict), 3 output
 * error.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "carmen.h"
#include "export.h"
#include "snapshot_io.h"
#include "fgslam/slam.h"
#include "fll.h"

#define EXIT_USAGE 1
#define EXIT_INPUT 2
#define EXIT_OUTPUT 3
#define MAX_WARNINGS 20 /* malformed-line messages printed before going quiet */
#define PROGRESS_EVERY 100
/* keyframe store: 8192 at 0.5 m is 4 km of path (only the pages used
 * become resident: the buffer is calloc'd) */
#define DEFAULT_KEYFRAMES 8192
/* Map tiles of the default buffer: 3600 x 6656 bytes = 22.9 MiB, what
 * MIT Killian Court (232 x 198 m) takes with room to spare. */
#define DEFAULT_MAP_TILES 3600

typedef struct options {
    const char *log;
    const char *dir;
    bool odometry_only;
    bool strict;
    bool quiet;
    bool have_surface;
    double surface;
    long map_cells;
    long map_tiles;
    double resolution_m;
    unsigned long seed;
    bool have_seed;
    double max_range_m;
    long keyframes;
    double keyframe_m;   /* < 0: library default */
    double keyframe_deg;
    long min_samples;
    const char *fis;     /* Fuzzy Predictor model (FLL), NULL: built-in */
    bool no_loops;
    bool loops;
    bool snapshot;
    int loop_detector;   /* 0: library default */
    int loop_correction; /* -1: library default */
} options;

/* One registered scan, in doubles for the output. */
typedef struct scan_row {
    double t;
    fgs_carmen_pose pose; /* as registered */
    uint32_t anchor_id;   /* the keyframe the pose is kept relative to */
    fgs_pose anchor_rel;
} scan_row;

static void usage(FILE *f)
{
    fprintf(f,
            "usage: fgslam-replay LOG -o DIR [options]\n"
            "  LOG                 CARMEN log (FLASER / ROBOTLASER1 lines), plain or .gz\n"
            "  -o DIR              output directory (created if missing)\n"
            "  --odometry-only     map at the odometry poses, no search\n"
            "  --surface S         tile | carpet | a value in 0..1 (0 slippery .. 1 rough)\n"
            "  --map-size CELLS    square map extent in cells (default 16384: 819 m at 5 cm)\n"
            "  --map-tiles N       map tiles the buffer holds, of %d x %d cells and %u bytes each\n"
            "                      (default %d, 0: the whole extent); the map grows tile by tile\n"
            "  --resolution M      cell size in metres (default 0.05)\n"
            "  --seed N            GA random seed\n"
            "  --max-range M       laser maximum range, overriding the log\n"
            "  --keyframes N       keyframe store capacity (default %d)\n"
            "  --keyframe-dist M   a scan is a keyframe after this much travel (default: the library's)\n"
            "  --keyframe-angle D  ... or this much turn, degrees (0 and 0: every scan)\n"
            "  --min-samples N     fewest candidate poses per scan, 1..%d (default: the library's)\n"
            "  --fis FILE          Fuzzy Predictor model in FLL (default: the built-in one)\n"
            "  --loops             loop closure on (the default)\n"
            "  --snapshot          also write map.fgsmap (a checked snapshot: fgslam-map loads it)\n"
            "  --no-loops          no loop closure (for comparison)\n"
            "  --loop-detector D   geometric | heading (the thesis') | both\n"
            "  --loop-correction C graph | backward (the thesis')\n"
            "  --strict            stop at the first malformed line (exit 2)\n"
            "  --quiet             no progress or summary\n"
            "DIR gets trajectory.tum, stats.csv, loops.csv, map.pgm + map.yaml (ROS map_server, one\n"
            "cell a pixel) and map.png (map and trajectory; a map of more than %lu cells is shrunk\n"
            "to fit that many pixels, each the most occupied of its cells)\n",
            FGS_GRID_TILE, FGS_GRID_TILE, (unsigned)FGS_GRID_TILE_BYTES, DEFAULT_MAP_TILES, DEFAULT_KEYFRAMES, FGS_GA_MAX_POP,
            (unsigned long)FGS_EXPORT_PNG_MAX_PIXELS);
}

static bool parse_double(const char *s, double *out)
{
    char *end;
    double v;
    errno = 0;
    v = strtod(s, &end);
    if (end == s || *end != '\0' || errno != 0 || !isfinite(v)) {
        return false;
    }
    *out = v;
    return true;
}

static bool parse_long(const char *s, long *out)
{
    char *end;
    long v;
    errno = 0;
    v = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno != 0) {
        return false;
    }
    *out = v;
    return true;
}

/* Reads the value of option a; false (message printed) when it is bad. */
static bool option_value(options *o, const char *a, const char *v)
{
    long n;
    if (strcmp(a, "-o") == 0) {
        o->dir = v;
    } else if (strcmp(a, "--surface") == 0) {
        o->have_surface = true;
        if (strcmp(v, "tile") == 0) {
            o->surface = 0.0;
        } else if (strcmp(v, "carpet") == 0) {
            o->surface = 1.0;
        } else if (!parse_double(v, &o->surface) || o->surface < 0.0 || o->surface > 1.0) {
            fprintf(stderr, "fgslam-replay: --surface takes tile, carpet or 0..1, not %s\n", v);
            return false;
        }
    } else if (strcmp(a, "--map-size") == 0) {
        if (!parse_long(v, &o->map_cells) || o->map_cells < 16 || o->map_cells > 32768) {
            fprintf(stderr, "fgslam-replay: --map-size takes 16..32768 cells, not %s\n", v);
            return false;
        }
    } else if (strcmp(a, "--map-tiles") == 0) {
        if (!parse_long(v, &o->map_tiles) || o->map_tiles < 0 || o->map_tiles > (long)FGS_GRID_MAX_TILES) {
            fprintf(stderr, "fgslam-replay: --map-tiles takes 0..%u, not %s\n", FGS_GRID_MAX_TILES, v);
            return false;
        }
    } else if (strcmp(a, "--resolution") == 0) {
        if (!parse_double(v, &o->resolution_m) || o->resolution_m < 0.001 || o->resolution_m > 10.0) {
            fprintf(stderr, "fgslam-replay: --resolution takes 0.001..10 m, not %s\n", v);
            return false;
        }
    } else if (strcmp(a, "--seed") == 0) {
        if (!parse_long(v, &n) || n < 0 || (unsigned long)n > 0xffffffffUL) {
            fprintf(stderr, "fgslam-replay: --seed takes 0..4294967295, not %s\n", v);
            return false;
        }
        o->seed = (unsigned long)n;
        o->have_seed = true;
    } else if (strcmp(a, "--max-range") == 0) {
        /* uint16 millimetres end at 65.534 m */
        if (!parse_double(v, &o->max_range_m) || o->max_range_m <= 0.0 || o->max_range_m > 65.0) {
            fprintf(stderr, "fgslam-replay: --max-range takes (0, 65] m, not %s\n", v);
            return false;
        }
    } else if (strcmp(a, "--loop-detector") == 0) {
        o->loop_detector = strcmp(v, "geometric") == 0 ? FGS_LOOP_DETECT_GEOMETRIC
                           : strcmp(v, "heading") == 0 ? FGS_LOOP_DETECT_HEADING
                           : strcmp(v, "both") == 0    ? FGS_LOOP_DETECT_BOTH
                                                       : -1;
        if (o->loop_detector < 0) {
            fprintf(stderr, "fgslam-replay: --loop-detector takes geometric, heading or both, not %s\n", v);
            return false;
        }
    } else if (strcmp(a, "--loop-correction") == 0) {
        o->loop_correction = strcmp(v, "graph") == 0 ? FGS_LOOP_CORRECT_GRAPH
                             : strcmp(v, "backward") == 0 ? FGS_LOOP_CORRECT_BACKWARD
                                                          : -2;
        if (o->loop_correction < -1) {
            fprintf(stderr, "fgslam-replay: --loop-correction takes graph or backward, not %s\n", v);
            return false;
        }
    } else if (strcmp(a, "--fis") == 0) {
        o->fis = v;
    } else if (strcmp(a, "--min-samples") == 0) {
        if (!parse_long(v, &o->min_samples) || o->min_samples < 1 || o->min_samples > FGS_GA_MAX_POP) {
            fprintf(stderr, "fgslam-replay: --min-samples takes 1..%d, not %s\n", FGS_GA_MAX_POP, v);
            return false;
        }
    } else if (strcmp(a, "--keyframe-dist") == 0) {
        if (!parse_double(v, &o->keyframe_m) || o->keyframe_m < 0 || o->keyframe_m > 100) {
            fprintf(stderr, "fgslam-replay: --keyframe-dist takes 0..100 m, not %s\n", v);
            return false;
        }
    } else if (strcmp(a, "--keyframe-angle") == 0) {
        if (!parse_double(v, &o->keyframe_deg) || o->keyframe_deg < 0 || o->keyframe_deg > 180) {
            fprintf(stderr, "fgslam-replay: --keyframe-angle takes 0..180 deg, not %s\n", v);
            return false;
        }
    } else if (strcmp(a, "--keyframes") == 0) {
        if (!parse_long(v, &o->keyframes) || o->keyframes < 1 || o->keyframes > 1000000) {
            fprintf(stderr, "fgslam-replay: --keyframes takes 1..1000000, not %s\n", v);
            return false;
        }
    } else {
        fprintf(stderr, "fgslam-replay: unknown option %s\n", a);
        return false;
    }
    return true;
}

/* 0 on success, else the exit code. */
static int parse_args(int argc, char **argv, options *o)
{
    int i;
    memset(o, 0, sizeof *o);
    o->map_cells = 16384;
    o->map_tiles = DEFAULT_MAP_TILES;
    o->resolution_m = 0.05;
    o->keyframes = DEFAULT_KEYFRAMES;
    o->keyframe_m = -1;
    o->keyframe_deg = -1;
    o->min_samples = -1;
    o->loop_correction = -1;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage(stdout);
            exit(0);
        } else if (strcmp(a, "--odometry-only") == 0) {
            o->odometry_only = true;
        } else if (strcmp(a, "--snapshot") == 0) {
            o->snapshot = true;
        } else if (strcmp(a, "--no-loops") == 0) {
            o->no_loops = true;
            o->loops = false;
        } else if (strcmp(a, "--loops") == 0) {
            o->loops = true;
            o->no_loops = false;
        } else if (strcmp(a, "--strict") == 0) {
            o->strict = true;
        } else if (strcmp(a, "--quiet") == 0) {
            o->quiet = true;
        } else if (a[0] != '-') {
            if (o->log != NULL) {
                fprintf(stderr, "fgslam-replay: more than one log given (%s)\n", a);
                return EXIT_USAGE;
            }
            o->log = a;
        } else if (i + 1 == argc) {
            fprintf(stderr, "fgslam-replay: %s needs a value\n", a);
            return EXIT_USAGE;
        } else if (!option_value(o, a, argv[++i])) {
            return EXIT_USAGE;
        }
    }
    if (o->log == NULL || o->dir == NULL) {
        usage(stderr);
        return EXIT_USAGE;
    }
    return 0;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* mkdir -p */
static bool make_dir(const char *dir)
{
    char *p, *path = malloc(strlen(dir) + 1);
    bool ok = true;
    if (path == NULL) {
        return false;
    }
    strcpy(path, dir);
    for (p = path + 1; ok; p++) {
        if (*p == '/' || *p == '\0') {
            char c = *p;
            *p = '\0';
            if (mkdir(path, 0777) != 0 && errno != EEXIST) {
                ok = false;
            }
            *p = c;
            if (c == '\0') {
                break;
            }
        }
    }
    free(path);
    if (ok) {
        struct stat st;
        ok = stat(dir, &st) == 0 && S_ISDIR(st.st_mode);
    }
    return ok;
}

static char *join(const char *dir, const char *name)
{
    size_t n = strlen(dir) + strlen(name) + 2;
    char *s = malloc(n);
    if (s != NULL) {
        snprintf(s, n, "%s/%s", dir, name);
    }
    return s;
}

static fgs_carmen_pose from_core(const fgs_pose *p)
{
    fgs_carmen_pose d;
    d.x = FGS_TO_DOUBLE(p->x);
    d.y = FGS_TO_DOUBLE(p->y);
    d.theta = FGS_TO_DOUBLE(p->theta);
    return d;
}

/* Final poses: each scan's anchor keyframe's (corrected) pose composed with
 * the scan's pose relative to it; a scan whose anchor was thinned from the
 * store follows the nearest earlier scan that has one, as registered. */
static void final_poses(const fgs_slam *slam, const scan_row *rows, size_t n, fgs_carmen_pose *out)
{
    size_t i, last = n;
    for (i = 0; i < n; i++) {
        fgs_pose p;
        if (fgs_slam_scan_pose(slam, rows[i].anchor_id, &rows[i].anchor_rel, &p) == FGS_OK) {
            out[i] = from_core(&p);
            last = i;
        } else if (last < n) {
            fgs_carmen_pose rel;
            fgs_carmen_pose_between(&rows[last].pose, &rows[i].pose, &rel);
            fgs_carmen_pose_compose(&out[last], &rel, &out[i]);
        } else {
            out[i] = rows[i].pose;
        }
    }
}

static fgs_result write_tum(const char *path, const scan_row *rows, const fgs_carmen_pose *poses, size_t n,
                            char *err, size_t errlen)
{
    fgs_export_file f;
    size_t i;
    fgs_result e = fgs_export_file_open(&f, path, err, errlen);
    if (e != FGS_OK) {
        return e;
    }
    for (i = 0; i < n; i++) {
        fgs_export_tum_pose(f.f, rows[i].t, poses[i].x, poses[i].y, poses[i].theta);
    }
    return fgs_export_file_commit(&f, err, errlen);
}

static fgs_slam slam; /* ~ 100 KiB of work state */

int main(int argc, char **argv)
{
    options o;
    fgs_carmen_config ccfg;
    fgs_carmen_reader *reader = NULL;
    fgs_carmen_record *rec = NULL;
    fgs_slam_config scfg;
    fgs_slam_stats st;
    fgs_export_file stats, loops;
    bool loops_open = false;
    void *mem = NULL;
    scan_row *rows = NULL;
    size_t nrows = 0, cap = 0, bytes, i;
    fgs_carmen_pose *final = NULL, odom0 = {0.0, 0.0, 0.0};
    fgs_export_point *xy = NULL;
    double t_parse = 0.0, t_slam = 0.0, t_out, t0;
    unsigned long skipped = 0, malformed = 0, lasers = 0, stale_stamps = 0;
    double last_t = 0.0;
    char err[512];
    char *path = NULL;
    int code = parse_args(argc, argv, &o);
    fgs_result e;
    bool stats_open = false;
    if (code != 0) {
        return code;
    }

    fgs_carmen_config_default(&ccfg);
    ccfg.max_range_m = o.max_range_m;
    fgs_slam_config_default(&scfg);
    scfg.map_width = scfg.map_height = (int32_t)o.map_cells;
    scfg.map_tiles = (uint32_t)o.map_tiles;
    scfg.resolution_m = FGS_FROM_DOUBLE(o.resolution_m);
    scfg.odometry_only = o.odometry_only;
    if (o.have_seed) {
        scfg.seed = (uint32_t)o.seed;
    }
    if (o.min_samples > 0) {
        scfg.predictor.min_samples = (uint16_t)o.min_samples;
        if (scfg.predictor.max_samples < scfg.predictor.min_samples) {
            scfg.predictor.max_samples = scfg.predictor.min_samples;
        }
    }
    if (o.keyframes > 0) {
        scfg.keyframes = (uint32_t)o.keyframes;
    }
    if (o.keyframe_m >= 0) {
        scfg.keyframe_m = FGS_FROM_DOUBLE(o.keyframe_m);
    }
    if (o.keyframe_deg >= 0) {
        scfg.keyframe_rad = FGS_FROM_DOUBLE(o.keyframe_deg * 0.017453292519943295);
    }
    if (o.loops || o.no_loops) {
        scfg.loop.enabled = o.loops;
    }
    if (o.loop_detector > 0) {
        scfg.loop.detector = (fgs_loop_detector)o.loop_detector;
    }
    if (o.loop_correction >= 0) {
        scfg.loop.correction = (fgs_loop_correction)o.loop_correction;
    }
    scfg.zeroed_buffer = true; /* calloc: pages of map never seen stay off the resident set */
    bytes = fgs_slam_bytes_needed(&scfg);
    mem = bytes > 0 ? calloc(1, bytes) : NULL;
    if (mem == NULL || (e = fgs_slam_init(&slam, &scfg, mem, bytes)) != FGS_OK) {
        fprintf(stderr, "fgslam-replay: cannot set up a %ld x %ld map at %g m (%lu bytes)\n", o.map_cells,
                o.map_cells, o.resolution_m, (unsigned long)bytes);
        free(mem);
        return EXIT_USAGE;
    }
    if (o.have_surface && fgs_slam_set_surface(&slam, FGS_FROM_DOUBLE(o.surface)) != FGS_OK) {
        fprintf(stderr, "fgslam-replay: surface %g rejected\n", o.surface);
        free(mem);
        return EXIT_USAGE;
    }
    if (o.fis != NULL) {
        static fgs_fuzzy model; /* ~8 KiB */
        if (fgs_fll_read_file(o.fis, &model, NULL, err, sizeof err) != FGS_OK) {
            fprintf(stderr, "fgslam-replay: %s\n", err);
            free(mem);
            return EXIT_INPUT;
        }
        if (fgs_predictor_set_engine(fgs_slam_predictor(&slam), &model) != FGS_OK) {
            fprintf(stderr, "fgslam-replay: %s is no Fuzzy Predictor model (variable names: predictor.h)\n", o.fis);
            free(mem);
            return EXIT_INPUT;
        }
    }

    rec = malloc(sizeof *rec);
    if (rec == NULL || fgs_carmen_open(&reader, o.log, &ccfg, err, sizeof err) != FGS_OK) {
        fprintf(stderr, "fgslam-replay: %s\n", rec == NULL ? "out of memory" : err);
        free(rec);
        free(mem);
        return EXIT_INPUT;
    }
    if (!make_dir(o.dir)) {
        fprintf(stderr, "fgslam-replay: cannot create %s: %s\n", o.dir, strerror(errno));
        code = EXIT_OUTPUT;
        goto done;
    }
    path = join(o.dir, "stats.csv");
    if (path == NULL || fgs_export_file_open(&stats, path, err, sizeof err) != FGS_OK) {
        fprintf(stderr, "fgslam-replay: %s\n", path == NULL ? "out of memory" : err);
        code = EXIT_OUTPUT;
        goto done;
    }
    stats_open = true;
    fprintf(stats.f, "index,t,r_s,r_theta,samples,generations,evaluations,best_fitness,match,time_us,recovery,map_skipped\n");
    free(path);
    path = join(o.dir, "loops.csv");
    if (path == NULL || fgs_export_file_open(&loops, path, err, sizeof err) != FGS_OK) {
        fprintf(stderr, "fgslam-replay: %s\n", path == NULL ? "out of memory" : err);
        code = EXIT_OUTPUT;
        goto done;
    }
    loops_open = true;
    fprintf(loops.f, "scan,matched,verdict,detector,dx,dy,dtheta_deg,match\n");

    for (;;) {
        fgs_pose odom, pose;
        fgs_carmen_pose rel;
        double t1, t2;
        t0 = now_s();
        e = fgs_carmen_next(reader, rec);
        t_parse += now_s() - t0;
        if (e != FGS_OK) {
            malformed++;
            if (o.strict) {
                fprintf(stderr, "fgslam-replay: %s: %s\n", o.log, fgs_carmen_error(reader));
                code = EXIT_INPUT;
                goto done;
            }
            if (malformed <= MAX_WARNINGS) {
                fprintf(stderr, "fgslam-replay: %s: %s (skipped)\n", o.log, fgs_carmen_error(reader));
            }
            continue;
        }
        if (rec->type == FGS_CARMEN_END) {
            break;
        }
        if (rec->type != FGS_CARMEN_LASER) {
            continue;
        }
        lasers++;
        if (lasers > 1 && !(rec->timestamp > last_t)) {
            stale_stamps++; /* the predictor cannot take speeds from these */
        }
        last_t = rec->timestamp;
        /* odometry relative to the first scan's, in double: only deltas
         * matter to the SLAM and a float keeps 1 mm only below ~8 km */
        if (lasers == 1) {
            odom0 = rec->odom;
        }
        fgs_carmen_pose_between(&odom0, &rec->odom, &rel);
        odom.x = FGS_FROM_DOUBLE(rel.x);
        odom.y = FGS_FROM_DOUBLE(rel.y);
        odom.theta = FGS_FROM_DOUBLE(rel.theta);
        t1 = now_s();
        e = fgs_slam_update(&slam, &odom, &rec->scan, &pose);
        t2 = now_s();
        t_slam += t2 - t1;
        if (e != FGS_OK) {
            skipped++;
            fprintf(stderr, "%sfgslam-replay: scan %lu (line %lu) rejected: %s\n", o.quiet ? "" : "\n", lasers - 1,
                    (unsigned long)rec->line, fgs_strerror(e));
            continue;
        }
        if (nrows == cap) {
            size_t ncap = cap != 0 ? 2 * cap : 1024;
            scan_row *bigger = realloc(rows, ncap * sizeof *rows);
            if (bigger == NULL) {
                fprintf(stderr, "fgslam-replay: out of memory\n");
                code = EXIT_OUTPUT;
                goto done;
            }
            rows = bigger;
            cap = ncap;
        }
        rows[nrows].t = rec->timestamp;
        rows[nrows].pose = from_core(&pose);
        {
            const fgs_slam_step_info *s = fgs_slam_last_step(&slam);
            rows[nrows].anchor_id = s->anchor_id;
            rows[nrows].anchor_rel = s->anchor_rel;
            fprintf(stats.f, "%lu,%.6f,%.4f,%.5f,%u,%u,%lu,%ld,%.4f,%.0f,%d,%d\n", (unsigned long)s->id, rec->timestamp,
                    FGS_TO_DOUBLE(s->prediction.r_s_m), FGS_TO_DOUBLE(s->prediction.r_theta_rad),
                    (unsigned)s->samples, (unsigned)s->generations, (unsigned long)s->evaluations,
                    (long)s->best_fitness, FGS_TO_DOUBLE(s->match), 1e6 * (t2 - t1),
                    s->recovered ? 2 : (s->recovery_tried ? 1 : 0), s->map_skipped ? 1 : 0);
            if (s->loop.verdict != FGS_LOOP_NONE) {
                static const char *const verdict[] = {"none", "pending", "accepted", "weak", "ambiguous", "disagree", "snapped"};
                fprintf(loops.f, "%lu,%lu,%s,%s,%.4f,%.4f,%.3f,%.4f\n", (unsigned long)s->loop.scan_id,
                        (unsigned long)s->loop.matched_id, verdict[s->loop.verdict],
                        s->loop.heading_detector ? "heading" : "geometric", FGS_TO_DOUBLE(s->loop.correction.x),
                        FGS_TO_DOUBLE(s->loop.correction.y), FGS_TO_DOUBLE(s->loop.correction.theta) * 57.2957795,
                        FGS_TO_DOUBLE(s->loop.match));
            }
        }
        nrows++;
        if (!o.quiet && nrows % PROGRESS_EVERY == 0) {
            fprintf(stderr, "\rfgslam-replay: %lu scans, %.2f ms/scan", (unsigned long)nrows,
                    1e3 * t_slam / (double)(nrows + skipped));
        }
    }
    if (!o.quiet && nrows >= PROGRESS_EVERY) {
        fputc('\n', stderr);
    }
    fgs_slam_get_stats(&slam, &st);
    if (st.map_writes_dropped > 0) {
        fprintf(stderr, "fgslam-replay: warning: the map ran out of tiles (%lu of %lu taken), %lu writes dropped: "
                "part of what was seen is not in the map (--map-tiles)\n", (unsigned long)st.map_tiles_used,
                (unsigned long)st.map_tiles, (unsigned long)st.map_writes_dropped);
    } else if (!o.quiet) {
        fprintf(stderr, "fgslam-replay: map: %lu of %lu tiles taken (%.1f MiB)\n",
                (unsigned long)st.map_tiles_used, (unsigned long)st.map_tiles,
                st.map_tiles_used * (double)FGS_GRID_TILE_BYTES / 1048576.0);
    }
    if (stale_stamps > 0) {
        fprintf(stderr, "fgslam-replay: %lu scans have a timestamp not after the previous one\n", stale_stamps);
    }
    if (malformed > MAX_WARNINGS) {
        fprintf(stderr, "fgslam-replay: %lu malformed lines in all\n", malformed);
    }
    if (st.keyframes_thinned > 0 || st.keyframes_refused > 0) {
        fprintf(stderr,
                "fgslam-replay: keyframe store full (%lu): %lu covered keyframes thinned, %lu not stored "
                "(--keyframes N for more)\n",
                (unsigned long)st.keyframe_capacity, (unsigned long)st.keyframes_thinned,
                (unsigned long)st.keyframes_refused);
    }
    if (lasers == 0) {
        fprintf(stderr, "fgslam-replay: %s has no laser scans (FLASER / ROBOTLASER1)\n", o.log);
        code = EXIT_INPUT;
        goto done;
    }

    t0 = now_s();
    fgs_slam_finish(&slam); /* corrections still under way, and the map rebuild */
    t_slam += now_s() - t0;
    t0 = now_s();
    loops_open = false;
    if (fgs_export_file_commit(&loops, err, sizeof err) != FGS_OK) {
        fprintf(stderr, "fgslam-replay: %s\n", err);
        code = EXIT_OUTPUT;
        goto done;
    }
    stats_open = false;
    if (fgs_export_file_commit(&stats, err, sizeof err) != FGS_OK) {
        fprintf(stderr, "fgslam-replay: %s\n", err);
        code = EXIT_OUTPUT;
        goto done;
    }
    final = malloc((nrows > 0 ? nrows : 1) * sizeof *final);
    xy = malloc((nrows > 0 ? nrows : 1) * sizeof *xy);
    free(path);
    path = join(o.dir, "trajectory.tum");
    if (final == NULL || xy == NULL || path == NULL) {
        fprintf(stderr, "fgslam-replay: out of memory\n");
        code = EXIT_OUTPUT;
        goto done;
    }
    final_poses(&slam, rows, nrows, final);
    for (i = 0; i < nrows; i++) {
        xy[i].x = final[i].x;
        xy[i].y = final[i].y;
    }
    if (write_tum(path, rows, final, nrows, err, sizeof err) != FGS_OK ||
        fgs_export_map(fgs_slam_map(&slam), NULL, o.dir, "map", xy, nrows, err, sizeof err) != FGS_OK) {
        fprintf(stderr, "fgslam-replay: %s\n", err);
        code = EXIT_OUTPUT;
        goto done;
    }
    if (o.snapshot) {
        fgs_snapshot_meta meta;
        free(path);
        path = join(o.dir, "map.fgsmap");
        meta.stamp_us = nrows > 0 ? (int64_t)(rows[nrows - 1].t * 1e6) : 0;
        meta.seq = (uint32_t)nrows;
        meta.flags = 0;
        if (path == NULL || fgs_snapio_save(fgs_slam_map(&slam), &meta, path, err, sizeof err) != FGS_OK) {
            fprintf(stderr, "fgslam-replay: %s\n", path == NULL ? "out of memory" : err);
            code = EXIT_OUTPUT;
            goto done;
        }
    }
    t_out = now_s() - t0;
    if (!o.quiet) {
        printf("fgslam-replay: %lu scans, %lu registered, %lu skipped, %lu malformed lines; "
               "slam %.3f ms/scan; parse %.1f ms, output %.1f ms\n",
               lasers, (unsigned long)nrows, skipped, malformed, 1e3 * t_slam / (double)lasers, 1e3 * t_parse,
               1e3 * t_out);
    }

done:
    if (stats_open) {
        fgs_export_file_abort(&stats);
    }
    if (loops_open) {
        fgs_export_file_abort(&loops);
    }
    fgs_carmen_close(reader);
    free(path);
    free(rec);
    free(rows);
    free(final);
    free(xy);
    free(mem);
    return code;
}

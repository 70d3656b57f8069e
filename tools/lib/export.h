/*
 * fgs_export: occupancy grid -> map files (host tools only).
 *
 * Writes the ROS map_server pair (binary PGM P5 + YAML) and a PNG with the
 * trajectory drawn over the map. Pixels: occupied 0, free 254, unknown 205
 * (the values map_server's thresholds 0.65 / 0.196 read back as the same
 * three states). The image is cropped to the bounding box of seen cells plus
 * a margin, rows flipped so the top row is the largest y; the YAML origin is
 * the world position of the image's lower-left pixel corner.
 *
 * Usage:
 *   fgs_export_config cfg; fgs_export_config_default(&cfg);
 *   char err[256];
 *   if (fgs_export_map(fgs_slam_map(&slam), &cfg, "out", "map", traj, n, err, sizeof err) != FGS_OK)
 *       fprintf(stderr, "%s\n", err);
 *   -> out/map.pgm, out/map.yaml, out/map.png
 *
 * The PGM is full resolution, one cell a pixel, streamed row by row from
 * the grid. The PNG is a picture to look at: it holds at most
 * cfg->png_max_pixels pixels (FGS_EXPORT_PNG_MAX_PIXELS by default), so a
 * box larger than that is shrunk by the smallest whole factor f that fits,
 * one pixel per f x f cells (the last column and row may cover fewer);
 * a pixel is occupied if any of its cells is, else free if any is, else
 * unknown, so walls one cell thick stay in the picture. The trajectory is
 * drawn at the picture's scale.
 *
 * Every file is written to a temporary file in the same directory and then
 * renamed over the target, so a crash leaves the old file or the new one,
 * never half of one. fgs_export_file_* offers the same for other outputs.
 * Errors: FGS_ERR_ARG (NULL, bad box), FGS_ERR_IO (with the OS reason in
 * err), FGS_ERR_FULL (out of memory). Memory, freed before return: one row
 * of the box for the PGM; for the PNG, about 6 bytes per picture pixel (its
 * RGB plane and stb_image_write's filtered copy) plus the compressed file:
 * at most ~12 MB at the default bound, whatever the size of the map.
 */
#ifndef FGS_EXPORT_H
#define FGS_EXPORT_H

#include <stdio.h>

#include "fgslam/grid.h"

#define FGS_EXPORT_OCCUPIED 0
#define FGS_EXPORT_FREE 254
#define FGS_EXPORT_UNKNOWN 205
/* Default bound on the PNG's pixels (fgs_export_config.png_max_pixels):
 * 2 Mpx, e.g. 1414 x 1414 (70 m square at 5 cm in full resolution; MIT
 * Killian Court's 5001 x 4941 cells become 1251 x 1236 at 4 cells a pixel),
 * ~12 MB while encoding. */
#define FGS_EXPORT_PNG_MAX_PIXELS 2000000u
/* Largest bound accepted: stb_image_write takes the picture's bytes as int. */
#define FGS_EXPORT_PNG_LIMIT 0x10000000u

/* Inclusive cell range of the grid that becomes the image. */
typedef struct fgs_export_box {
    int32_t min_x, min_y, max_x, max_y;
} fgs_export_box;

typedef struct fgs_export_config {
    int32_t margin_cells;      /* unknown border around the seen cells (clipped at the map edge) */
    uint8_t path_rgb[3];       /* trajectory colour in the PNG */
    uint8_t start_rgb[3];      /* marker at the first pose */
    uint32_t png_max_pixels;   /* the PNG's pixel bound, 1..FGS_EXPORT_PNG_LIMIT (FGS_EXPORT_PNG_MAX_PIXELS) */
} fgs_export_config;

/* A trajectory point in the map frame, metres. */
typedef struct fgs_export_point {
    double x, y;
} fgs_export_point;

FGS_API void fgs_export_config_default(fgs_export_config *cfg);

/* Bounding box of seen cells grown by margin and clipped to the map; with
 * nothing seen, the margin around the map's centre cell. */
FGS_API fgs_result fgs_export_crop(const fgs_grid *g, int32_t margin, fgs_export_box *out);

/* The box as 8-bit grey rows, top row = max y. gray must hold
 * (max_x-min_x+1)*(max_y-min_y+1) bytes (FGS_ERR_SIZE otherwise). */
FGS_API fgs_result fgs_export_render(const fgs_grid *g, const fgs_export_box *box, uint8_t *gray, size_t bytes);
/* One of those rows: cell row iy (min_y..max_y) of the box, max_x-min_x+1
 * bytes into gray. FGS_ERR_ARG on a bad box or row. */
FGS_API fgs_result fgs_export_render_row(const fgs_grid *g, const fgs_export_box *box, int32_t iy, uint8_t *gray);

/* Cells per PNG pixel side for the box under a bound of max_pixels (>= 1):
 * the smallest f with ceil(w / f) * ceil(h / f) <= max_pixels; the picture's
 * size in *png_w, *png_h (either may be NULL). 0 on a bad box or bound. */
FGS_API int32_t fgs_export_png_scale(const fgs_export_box *box, uint32_t max_pixels, size_t *png_w, size_t *png_h);

FGS_API fgs_result fgs_export_pgm(const fgs_grid *g, const fgs_export_box *box, const char *path, char *err,
                                  size_t errlen);
/* image is written as given (map_server reads it relative to the YAML). */
FGS_API fgs_result fgs_export_yaml(const fgs_grid *g, const fgs_export_box *box, const char *image,
                                   const char *path, char *err, size_t errlen);
/* traj may be NULL when n is 0; points outside the image are clipped; cfg
 * may be NULL (defaults); the picture is bounded by cfg->png_max_pixels. */
FGS_API fgs_result fgs_export_png(const fgs_grid *g, const fgs_export_box *box, const fgs_export_config *cfg,
                                  const fgs_export_point *traj, size_t n, const char *path, char *err,
                                  size_t errlen);

/* All three: dir/base.pgm, dir/base.yaml, dir/base.png. cfg may be NULL. */
FGS_API fgs_result fgs_export_map(const fgs_grid *g, const fgs_export_config *cfg, const char *dir,
                                  const char *base, const fgs_export_point *traj, size_t n, char *err,
                                  size_t errlen);

/* One TUM trajectory line: "t x y 0 0 0 qz qw", t to the microsecond (the
 * log's stamps), the planar heading as a quaternion about z. */
FGS_API void fgs_export_tum_pose(FILE *f, double t, double x, double y, double theta_rad);

/* ---- write-then-rename files ------------------------------------------------ */
typedef struct fgs_export_file {
    FILE *f;     /* write here between open and commit */
    char *path;  /* final name */
    char *tmp;   /* temporary name in the same directory */
} fgs_export_file;

/* Creates a fresh temporary file beside path (mode 0666 minus umask). */
FGS_API fgs_result fgs_export_file_open(fgs_export_file *file, const char *path, char *err, size_t errlen);
/* Flushes, closes and renames onto path; on any failure the temporary file
 * is removed and FGS_ERR_IO returned. file is released either way. */
FGS_API fgs_result fgs_export_file_commit(fgs_export_file *file, char *err, size_t errlen);
/* Closes and removes the temporary file; path is untouched. */
FGS_API void fgs_export_file_abort(fgs_export_file *file);

#endif /* FGS_EXPORT_H */

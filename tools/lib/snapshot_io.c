/* Snapshot files: write, fsync, rename; whole-file checked loading. */
#include "snapshot_io.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

static fgs_result report(char *err, size_t errlen, fgs_result code, const char *fmt, ...)
{
    if (err != NULL && errlen > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return code;
}

/* Directory part of path ("." when there is none) into d (dn bytes). */
static bool dir_of(const char *path, char *d, size_t dn)
{
    const char *slash = strrchr(path, '/');
    size_t n = slash == NULL ? 1u : (slash == path ? 1u : (size_t)(slash - path));
    if (n + 1 > dn) {
        return false;
    }
    if (slash == NULL) {
        d[0] = '.';
    } else {
        memcpy(d, slash == path ? "/" : path, n);
    }
    d[n] = '\0';
    return true;
}

static bool write_all(int fd, const uint8_t *p, size_t n)
{
    while (n > 0) {
        ssize_t w = write(fd, p, n > ((size_t)1 << 30) ? ((size_t)1 << 30) : n);
        if (w < 0) {
            if (errno == EINTR) {
                continue;
            }
            return false;
        }
        p += w;
        n -= (size_t)w;
    }
    return true;
}

fgs_result fgs_snapio_save(const fgs_grid *g, const fgs_snapshot_meta *meta, const char *path, char *err,
                           size_t errlen)
{
    uint8_t hdr[FGS_SNAPSHOT_HEADER_BYTES], chunk[4096];
    char tmp[FGS_SNAPIO_PATH_CHARS + 32], dir[FGS_SNAPIO_PATH_CHARS];
    size_t at, total;
    int fd, dfd;
    fgs_result r = FGS_OK;
    if (g == NULL || meta == NULL || path == NULL || path[0] == '\0') {
        return report(err, errlen, FGS_ERR_ARG, "snapshot: no grid, metadata or path");
    }
    if (fgs_snapshot_header(g, meta, hdr) != FGS_OK) {
        return report(err, errlen, FGS_ERR_ARG, "%s: this grid's geometry cannot be stored", path);
    }
    /* no allocation: the robot saves from its main loop */
    if (strlen(path) >= FGS_SNAPIO_PATH_CHARS || !dir_of(path, dir, sizeof dir)) {
        return report(err, errlen, FGS_ERR_ARG, "%s: path too long", path);
    }
    /* one writer per process: its own name, truncated if a failed save left it */
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) {
        r = report(err, errlen, FGS_ERR_IO, "%s: %s", tmp, strerror(errno));
        goto out;
    }
    if (!write_all(fd, hdr, sizeof hdr)) {
        r = report(err, errlen, FGS_ERR_IO, "%s: write failed: %s", tmp, strerror(errno));
    }
    /* the payload is the grid's window, a chunk at a time */
    total = fgs_snapshot_bytes(g, meta->flags) - sizeof hdr;
    for (at = 0; r == FGS_OK && at < total; at += sizeof chunk) {
        size_t n = total - at < sizeof chunk ? total - at : sizeof chunk;
        if (fgs_snapshot_payload(g, meta->flags, at, chunk, n) != FGS_OK || !write_all(fd, chunk, n)) {
            r = report(err, errlen, FGS_ERR_IO, "%s: write failed: %s", tmp, strerror(errno));
        }
    }
    /* the data must be on the disk before the name points at it */
    if (r == FGS_OK && fsync(fd) != 0) {
        r = report(err, errlen, FGS_ERR_IO, "%s: fsync failed: %s", tmp, strerror(errno));
    }
    if (close(fd) != 0 && r == FGS_OK) {
        r = report(err, errlen, FGS_ERR_IO, "%s: close failed: %s", tmp, strerror(errno));
    }
    if (r == FGS_OK && rename(tmp, path) != 0) {
        r = report(err, errlen, FGS_ERR_IO, "%s: rename failed: %s", path, strerror(errno));
    }
    if (r != FGS_OK) {
        unlink(tmp);
        goto out;
    }
    /* and the rename must reach the disk too; some file systems cannot
     * fsync a directory (EINVAL): nothing more can be done there */
    dfd = open(dir, O_RDONLY | O_CLOEXEC);
    if (dfd >= 0) {
        if (fsync(dfd) != 0 && errno != EINVAL && errno != EROFS) {
            r = report(err, errlen, FGS_ERR_IO, "%s: directory fsync failed: %s", dir, strerror(errno));
        }
        close(dfd);
    }
out:
    return r;
}

fgs_result fgs_snapio_read_file(const char *path, uint8_t **bytes, size_t *n, char *err, size_t errlen)
{
    struct stat st;
    uint8_t *buf;
    size_t size, got = 0;
    int fd;
    if (path == NULL || bytes == NULL || n == NULL) {
        return report(err, errlen, FGS_ERR_ARG, "snapshot: no path");
    }
    fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        return report(err, errlen, FGS_ERR_IO, "%s: %s", path, strerror(errno));
    }
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        close(fd);
        return report(err, errlen, FGS_ERR_IO, "%s: not a regular file", path);
    }
    if ((uintmax_t)st.st_size > (uintmax_t)FGS_SNAPIO_MAX_FILE) {
        close(fd);
        return report(err, errlen, FGS_ERR_FULL, "%s: refused: %lld bytes, larger than any snapshot", path,
                      (long long)st.st_size);
    }
    size = (size_t)st.st_size;
    buf = malloc(size > 0 ? size : 1);
    if (buf == NULL) {
        close(fd);
        return report(err, errlen, FGS_ERR_FULL, "%s: out of memory (%lu bytes)", path, (unsigned long)size);
    }
    while (got < size) {
        ssize_t r = read(fd, buf + got, size - got);
        if (r < 0 && errno == EINTR) {
            continue;
        }
        if (r < 0) {
            fgs_result e = report(err, errlen, FGS_ERR_IO, "%s: read failed: %s", path, strerror(errno));
            free(buf);
            close(fd);
            return e;
        }
        if (r == 0) {
            break; /* shrank while reading: the checks see the short buffer */
        }
        got += (size_t)r;
    }
    close(fd);
    *bytes = buf;
    *n = got;
    return FGS_OK;
}

static fgs_result refuse(const char *path, const uint8_t *buf, size_t n, fgs_result code, char *err, size_t errlen)
{
    return report(err, errlen, code, "%s: refused: %s (%lu bytes)", path, fgs_snapshot_describe(buf, n),
                  (unsigned long)n);
}

fgs_result fgs_snapio_load(const char *path, fgs_grid *g, void **mem_out, fgs_snapshot_info *info, char *err,
                           size_t errlen)
{
    uint8_t *buf = NULL;
    size_t n = 0;
    fgs_snapshot_info in;
    void *mem;
    fgs_result r;
    if (g == NULL || mem_out == NULL) {
        return report(err, errlen, FGS_ERR_ARG, "snapshot: no grid");
    }
    if ((r = fgs_snapio_read_file(path, &buf, &n, err, errlen)) != FGS_OK) {
        return r;
    }
    if ((r = fgs_snapshot_peek(buf, n, &in)) != FGS_OK) {
        r = refuse(path, buf, n, r, err, errlen);
        free(buf);
        return r;
    }
    mem = malloc(in.grid_bytes);
    if (mem == NULL) {
        free(buf);
        return report(err, errlen, FGS_ERR_FULL, "%s: out of memory for a %ld x %ld map", path, (long)in.width,
                      (long)in.height);
    }
    if ((r = fgs_snapshot_parse(buf, n, g, mem, in.grid_bytes, &in)) != FGS_OK) {
        r = refuse(path, buf, n, r, err, errlen);
        free(mem);
        free(buf);
        return r;
    }
    free(buf);
    *mem_out = mem;
    if (info != NULL) {
        *info = in;
    }
    return FGS_OK;
}

fgs_result fgs_snapio_restore(const char *path, fgs_grid *g, fgs_snapshot_info *info, char *err, size_t errlen)
{
    uint8_t *buf = NULL;
    size_t n = 0;
    fgs_result r;
    if (g == NULL) {
        return report(err, errlen, FGS_ERR_ARG, "snapshot: no grid");
    }
    if ((r = fgs_snapio_read_file(path, &buf, &n, err, errlen)) != FGS_OK) {
        return r;
    }
    r = fgs_snapshot_restore(buf, n, g, info);
    if (r == FGS_ERR_STATE) {
        report(err, errlen, r, "%s: refused: the map's size, resolution or origin differs from this grid's", path);
    } else if (r != FGS_OK) {
        refuse(path, buf, n, r, err, errlen);
    }
    free(buf);
    return r;
}

fgs_result fgs_snapio_remove_stale(const char *path, unsigned *removed)
{
    char dir[FGS_SNAPIO_PATH_CHARS];
    const char *base = strrchr(path != NULL ? path : "", '/');
    DIR *d;
    struct dirent *e;
    size_t bl;
    unsigned count = 0;
    if (path == NULL || path[0] == '\0') {
        return FGS_ERR_ARG;
    }
    base = base == NULL ? path : base + 1;
    bl = strlen(base);
    if (!dir_of(path, dir, sizeof dir)) {
        return FGS_ERR_ARG;
    }
    d = opendir(dir); /* start-up only: opendir may allocate */
    if (d == NULL) {
        return FGS_ERR_IO;
    }
    while ((e = readdir(d)) != NULL) {
        const char *s = e->d_name;
        char *end;
        long pid;
        if (strncmp(s, base, bl) != 0 || strncmp(s + bl, ".tmp.", 5) != 0) {
            continue;
        }
        errno = 0;
        pid = strtol(s + bl + 5, &end, 10);
        if (*end != '\0' || end == s + bl + 5 || errno != 0 || pid <= 0) {
            continue; /* not a name this module writes */
        }
        if (kill((pid_t)pid, 0) == 0 || errno != ESRCH) {
            continue; /* its writer may still be at work */
        }
        {
            size_t n = strlen(dir) + strlen(s) + 2;
            char *full = malloc(n);
            if (full != NULL) {
                snprintf(full, n, "%s/%s", dir, s);
                if (unlink(full) == 0) {
                    count++;
                }
                free(full);
            }
        }
    }
    closedir(d);
    if (removed != NULL) {
        *removed = count;
    }
    return FGS_OK;
}

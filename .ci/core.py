#!/usr/bin/env python3
"""The core (src/ alone) on bare-metal and no-FPU targets: build, size, stack, link checks.

usage: python3 .ci/core.py check|size|stack [--targets a,b] [--opt -O2] [--bound 8192]

Each target compiles every src/*.c freestanding (-ffreestanding -nostdinc: only the
compiler's own freestanding headers) with -fstack-usage -fcallgraph-info=su into
build/core/TARGET/, then:
  check  every undefined symbol of the core objects must be a string.h function or an
         integer libgcc helper: no heap (malloc/calloc/realloc/free), no libc, no libm,
         and on the fixed / no-FPU targets no soft-float helper (__aeabi_f*, __aeabi_d*,
         __addsf3, ...) and no x87 instruction; the deepest stack of fgs_slam_update
         must stay under --bound; every libfgslam.a under build/ must not reference
         the heap either.
  size   .text (with .rodata) / .data / .bss of the core per target, sizeof of the
         big structs, and the RAM formula by capacity (fit over -D capacities).
  stack  the deepest call chain of fgs_slam_update per target, frame by frame.
Targets whose compiler is missing are skipped with a note (check fails if none ran).
"""
import argparse, glob, os, re, shutil, subprocess, sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WARN = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]

# name: (compiler, flags, float allowed, what it stands for)
TARGETS = {
    "m4f-float": ("arm-none-eabi-gcc", ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"],
                  True, "Cortex-M4F, float build (single-precision FPU)"),
    "m0-fixed": ("arm-none-eabi-gcc", ["-mcpu=cortex-m0", "-mthumb", "-mfloat-abi=soft", "-DFGS_FIXED=1"],
                 False, "Cortex-M0, fixed build (no FPU)"),
    "i686-float": ("i686-linux-gnu-gcc", ["-march=pentium3", "-fno-pic", "-fno-pie"],
                   True, "PC104 Pentium III, float build (x87)"),
    "i486-fixed-nofpu": ("i686-linux-gnu-gcc", ["-march=i486", "-msoft-float", "-mno-80387", "-fno-pic", "-fno-pie",
                                                "-DFGS_FIXED=1"],
                         False, "x86 without FPU, fixed build"),
}

STRING_H = {"memcpy", "memset", "memmove", "memcmp"}
INT_HELPERS = re.compile(r"^(__aeabi_(ldivmod|uldivmod|idiv|uidiv|idivmod|uidivmod|lmul|llsl|llsr|lasr|lcmp|ulcmp)"
                         r"|__gnu_thumb1_case_\w+|__clz[sd]i2|__ctz[sd]i2|__popcount[sd]i2"
                         r"|__(u?div|u?mod|u?divmod)di[34]|__(ash|lsh)[lr]di3|__muldi3)$")
HEAP = {"malloc", "calloc", "realloc", "free"}
SOFT_FLOAT = re.compile(r"^(__aeabi_[fd]\w*|__aeabi_[ilu]+2[fd]|__(add|sub|mul|div|neg)[sdtx]f3"
                        r"|__(eq|ne|lt|le|gt|ge|un|cmp)[sdtx]f2|__(fix|fixuns|float|floatun)\w+"
                        r"|__(extend|trunc)\w+f2|__pow\w+)$")
X87 = re.compile(r"\sf(ld|st|stp|ild|ist|istp|add|addp|sub|subp|subr|mul|mulp|div|divp|divr|chs|abs|sqrt"
                 r"|com|comp|ucom|ucomp|ucomi|comi|xch|init|ninit|ldcw|nstcw|wait|rndint|prem|sin|cos|patan)\s")
LIBCALL_STACK = 64     # charged per call into libgcc / string.h (not in the core's call graph)
INDIRECT_CALLERS = {"ga.c"}  # the only file that calls through a function pointer (the GA's fitness)
ROOT_FN = "fgs_slam_update"
# Self-recursion the code bounds but the call graph cannot show, and the
# bound (frames). None today; any recursion fails the check.
KNOWN_RECURSION = {}


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw).stdout


def tool(cc, name):
    return cc[: -len("gcc")] + name


def build(target, opt, defines=()):
    cc, flags, _, _ = TARGETS[target]
    tag = target + ("" if not defines else "-" + "-".join(d.replace("=", "") for d in defines))
    out = os.path.join(ROOT, "build", "core", tag)
    os.makedirs(out, exist_ok=True)
    inc = run([cc, "-print-file-name=include"]).strip()
    objs = []
    for src in sorted(glob.glob(os.path.join(ROOT, "src", "*.c"))):
        obj = os.path.join(out, os.path.basename(src)[:-2] + ".o")
        cmd = [cc] + WARN + flags + [opt, "-ffreestanding", "-nostdinc", "-isystem", inc,
                                     "-I" + os.path.join(ROOT, "include"), "-fstack-usage",
                                     "-fcallgraph-info=su", "-ffunction-sections", "-fdata-sections"]
        cmd += ["-D" + d for d in defines] + ["-c", src, "-o", obj]
        subprocess.run(cmd, check=True, cwd=out)
        objs.append(obj)
    return out, objs


def undefined(cc, objs):
    nm = tool(cc, "nm")
    defined, undef = set(), set()
    for o in objs:
        for line in run([nm, o]).splitlines():
            w = line.split()
            if len(w) == 2 and w[0] == "U":
                undef.add(w[1])
            elif len(w) == 3:
                defined.add(w[2])
    return undef - defined


def sizes(cc, objs):
    out = run([tool(cc, "size"), "-t"] + objs).splitlines()
    text, data, bss = (int(x) for x in out[-1].split()[:3])
    return text, data, bss


# ---- stack ----------------------------------------------------------------------------------
NODE = re.compile(r'^node: \{ title: "([^"]+)" label: "([^"]*)"')
EDGE = re.compile(r'^edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
BYTES = re.compile(r"\\n(\d+) bytes \(([a-z,]+)\)")


def callgraph(out):
    frames, qual, edges, files = {}, {}, {}, {}
    for ci in glob.glob(os.path.join(out, "*.ci")):
        for line in open(ci):
            m = NODE.match(line)
            if m:
                b = BYTES.search(m.group(2))
                if b:
                    frames[m.group(1)] = int(b.group(1))
                    qual[m.group(1)] = b.group(2)
                    files[m.group(1)] = os.path.basename(ci)[:-3] + ".c"
                continue
            m = EDGE.match(line)
            if m:
                edges.setdefault(m.group(1), set()).add(m.group(2))
    return frames, qual, edges, files


def indirect_targets():
    """Functions the GA calls back: the 5th argument of every fgs_ga_run( call in src/."""
    names = set()
    for src in glob.glob(os.path.join(ROOT, "src", "*.c")):
        text = open(src).read()
        for m in re.finditer(r"\bfgs_ga_run\(", text):
            depth, args, cur = 1, [], ""
            for ch in text[m.end():]:
                if ch == "(":
                    depth += 1
                elif ch == ")":
                    depth -= 1
                    if depth == 0:
                        break
                if ch == "," and depth == 1:
                    args.append(cur.strip())
                    cur = ""
                else:
                    cur += ch
            args.append(cur.strip())
            if len(args) == 8 and not args[0].startswith("const "):  # a call, not the definition
                names.add(args[4])
    return sorted(names)


def name_of(title):
    return title.rsplit(":", 1)[-1]


def deepest(out):
    """(bytes, chain) of the deepest path from ROOT_FN; raises on recursion or dynamic frames."""
    frames, qual, edges, files = callgraph(out)
    for t, q in qual.items():
        if q not in ("static", "dynamic,bounded"):  # bounded: the figure is the bound
            raise SystemExit("stack: %s has a %s frame (VLA or alloca): no static bound" % (name_of(t), q))
    wanted = indirect_targets()
    targets = [t for t in frames if name_of(t) in wanted]
    if not wanted or len(targets) != len(wanted):
        raise SystemExit("stack: GA fitness callbacks %s not all found in the call graph" % wanted)
    memo, onpath = {}, set()

    def walk(t):
        if t in memo:
            return memo[t]
        if t in onpath:
            raise SystemExit("stack: recursion through %s: no static bound" % name_of(t))
        if t not in frames:  # outside the core: libgcc or string.h
            return LIBCALL_STACK, [name_of(t) + " (libcall, %d assumed)" % LIBCALL_STACK]
        onpath.add(t)
        best = (0, [])
        times = KNOWN_RECURSION.get(name_of(t), 1)
        for d in edges.get(t, ()):
            if d == t and times > 1:
                continue  # accounted for as `times` frames below
            if d == "__indirect_call" and files.get(t) not in INDIRECT_CALLERS:
                raise SystemExit("stack: %s calls through a pointer: teach .ci/core.py its targets" % name_of(t))
            for dd in (targets if d == "__indirect_call" else [d]):
                r = walk(dd)
                if r[0] > best[0]:
                    best = r
        onpath.discard(t)
        label = "%s %d" % (name_of(t), frames[t]) if times == 1 else "%s %d x %d (bounded recursion)" % (
            name_of(t), frames[t], times)
        memo[t] = (frames[t] * times + best[0], [label] + best[1])
        return memo[t]

    roots = [t for t in frames if name_of(t) == ROOT_FN]
    if not roots:
        raise SystemExit("stack: %s not found" % ROOT_FN)
    return walk(roots[0])


# ---- RAM formula ------------------------------------------------------------------------------
PROBE = """#include "fgslam/slam.h"
char fgs_sizeof_slam[sizeof(fgs_slam)];
char fgs_sizeof_keyframe[sizeof(fgs_keyframe)];
char fgs_sizeof_grid[sizeof(fgs_grid)];
char fgs_sizeof_fitness[sizeof(fgs_fitness)];
char fgs_sizeof_ga_workspace[sizeof(fgs_ga_workspace)];
char fgs_sizeof_predictor[sizeof(fgs_predictor)];
"""


def struct_sizes(target, defines=()):
    cc, flags, _, _ = TARGETS[target]
    out = os.path.join(ROOT, "build", "core", "probe")
    os.makedirs(out, exist_ok=True)
    src = os.path.join(out, "probe.c")
    with open(src, "w") as f:
        f.write(PROBE)
    obj = os.path.join(out, target + ".o")
    inc = run([cc, "-print-file-name=include"]).strip()
    subprocess.run([cc] + WARN + flags + ["-ffreestanding", "-nostdinc", "-isystem", inc, "-fno-common",
                                          "-I" + os.path.join(ROOT, "include")] + ["-D" + d for d in defines] +
                   ["-c", src, "-o", obj], check=True)
    res = {}
    for line in run([tool(cc, "nm"), "-S", obj]).splitlines():
        w = line.split()
        if len(w) == 4 and w[3].startswith("fgs_sizeof_"):
            res[w[3][len("fgs_sizeof_"):]] = int(w[1], 16)
    return res


TILE = 64            # FGS_GRID_TILE at the default FGS_GRID_TILE_SHIFT
TILE_BYTES = 6656    # FGS_GRID_TILE_BYTES: 1.5 bytes a cell + 2 per 4 x 4 cells
DEFAULT_EXTENT, DEFAULT_TILES, DEFAULT_KEYFRAMES = 16384, 1024, 2048  # fgs_slam_config_default


def kf_bytes(sz, k, beams=721):
    """The keyframe store and the pose graph's nodes for k keyframes (keyframes.h, graph.h): each keyframe's
    struct, ranges (2 B), index link (4) and bucket (4, buckets a power of two >= k), 44 bytes of nodes."""
    buckets = 16
    while buckets < k:
        buckets *= 2
    return k * (sz["keyframe"] + 2 * beams + 4 + 44) + 4 * buckets


# A board with 256 KiB of RAM (docs/targets.md): these capacities, a 256 x 256-cell map in 16 tiles,
# 64 keyframes; fgs_slam + its buffer + the stack bound must fit.
SMALL_BOARD = ["FGS_MAX_BEAMS=181", "FGS_GA_MAX_POP=64", "FGS_GA_MEMO=256", "FGS_GRAPH_MAX_EDGES=64",
               "FGS_LOOP_MAP_CELLS=64"]
SMALL_RAM = 256 * 1024


def small_board_ram(target, stack):
    sz = struct_sizes(target, SMALL_BOARD)
    return sz["slam"] + kf_bytes(sz, 64, 181) + tiled_bytes(256, 256, 16) + stack


def default_ram(sz):
    """fgs_slam + fgs_slam_bytes_needed() for fgs_slam_config_default (16384^2 extent, 1024 tiles, 2048 keyframes)."""
    return sz["slam"] + kf_bytes(sz, DEFAULT_KEYFRAMES) + tiled_bytes(DEFAULT_EXTENT, DEFAULT_EXTENT, DEFAULT_TILES)


def tiled_bytes(w, h, tiles):
    """FGS_GRID_TILED_BYTES: directory (2 bytes a tile of the extent) + the zero tile + the pool."""
    across = lambda n: (n + TILE - 1) // TILE
    return 1 + 2 * across(w) * across(h) + (tiles + 1) * TILE_BYTES


def grid_bytes(w, h):
    """FGS_GRID_BYTES: a grid with a slot for every tile of its extent (the loop-verification map)."""
    across = lambda n: (n + TILE - 1) // TILE
    return tiled_bytes(w, h, across(w) * across(h))


def formula(target):
    """sizeof(fgs_slam) = c0 + cB B + cP P + cE E + cM M + grid_bytes(L, L), fitted by compiling
    with each capacity doubled; the loop map's share is checked, not fitted."""
    base = struct_sizes(target)
    d = {k: struct_sizes(target, [k + "=" + str(v)]) for k, v in
         (("FGS_MAX_BEAMS", 1442), ("FGS_GA_MAX_POP", 512), ("FGS_GRAPH_MAX_EDGES", 1024),
          ("FGS_LOOP_MAP_CELLS", 512), ("FGS_GA_MEMO", 2048))}
    c = {"B": (d["FGS_MAX_BEAMS"]["slam"] - base["slam"]) / 721.0,
         "P": (d["FGS_GA_MAX_POP"]["slam"] - base["slam"]) / 256.0,
         "E": (d["FGS_GRAPH_MAX_EDGES"]["slam"] - base["slam"]) / 512.0,
         "M": (d["FGS_GA_MEMO"]["slam"] - base["slam"]) / 1024.0}
    loop_share = d["FGS_LOOP_MAP_CELLS"]["slam"] - base["slam"]
    if abs(loop_share - (grid_bytes(512, 512) - grid_bytes(256, 256))) > 64:
        raise SystemExit("size: the loop map does not cost grid_bytes(L, L): fix the formula")
    c0 = (base["slam"] - c["B"] * 721 - c["P"] * 256 - c["E"] * 512 - c["M"] * 1024 -
          grid_bytes(256, 256))
    kb = (d["FGS_MAX_BEAMS"]["keyframe"] - base["keyframe"]) / 721.0
    k0 = base["keyframe"] - kb * 721
    return base, c0, c, k0, kb


def have(cc):
    return shutil.which(cc) is not None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["check", "size", "stack"])
    ap.add_argument("--targets", default=",".join(TARGETS))
    ap.add_argument("--opt", default="-O2")
    ap.add_argument("--bound", type=int, default=8192)
    a = ap.parse_args()
    ran, bad = 0, []
    formulas = []
    if a.mode == "size":
        print("core (src/) per target at the default capacities (FGS_MAX_BEAMS 721, FGS_GA_MAX_POP 256, FGS_GA_MEMO 1024), %s;"
              % a.opt)
        print("RAM: fgs_slam + fgs_slam_bytes_needed() of fgs_slam_config_default (16384 x 16384 cell extent, "
              "1024 tiles, 2048 keyframes) + stack")
        print("%-17s %7s %6s %6s %9s %12s %7s %9s" % ("target", "text", "data", "bss", "fgs_slam", "fgs_keyframe",
                                                   "stack", "RAM"))
    for t in a.targets.split(","):
        cc, _, float_ok, what = TARGETS[t]
        if not have(cc):
            print("%-17s skipped: %s not installed" % (t, cc))
            continue
        out, objs = build(t, a.opt)
        ran += 1
        if a.mode == "check":
            und = undefined(cc, objs)
            heap = sorted(und & HEAP)
            if heap:
                bad.append("%s: the core references the heap: %s" % (t, " ".join(heap)))
            floats = sorted(s for s in und if SOFT_FLOAT.match(s))
            if floats:
                bad.append("%s: soft-float / double helpers (%s): %s" % (
                    t, "no float in the fixed build" if not float_ok else "double or 64-bit float conversions",
                    " ".join(floats)))
            other = sorted(s for s in und - HEAP if s not in STRING_H and not INT_HELPERS.match(s)
                           and not SOFT_FLOAT.match(s))
            if other:
                bad.append("%s: the core needs symbols a freestanding target lacks: %s" % (t, " ".join(other)))
            if not float_ok and t.startswith("i"):
                dis = run([tool(cc, "objdump"), "-d", "--no-show-raw-insn"] + objs)
                x87 = sorted(set(m.group(0).strip() for m in X87.finditer(dis)))
                if x87:
                    bad.append("%s: x87 instructions: %s" % (t, " ".join(x87)))
            depth, chain = deepest(out)
            ok = depth <= a.bound
            if not ok:
                bad.append("%s: fgs_slam_update needs %d bytes of stack, bound %d" % (t, depth, a.bound))
            print("%-17s %s: %d undefined symbols (%s), stack %d <= %d: %s" % (
                t, what, len(und), " ".join(sorted(und)), depth, a.bound, "ok" if ok else "FAIL"))
            small = small_board_ram(t, depth)
            print("%-17s 256 KiB board (%s, 256 x 256 cells in 16 tiles, 64 keyframes): %.1f KiB: %s" % (
                t, " ".join(SMALL_BOARD), small / 1024.0, "ok" if small <= SMALL_RAM else "FAIL"))
            if small > SMALL_RAM:
                bad.append("%s: the 256 KiB board configuration needs %d bytes" % (t, small))
        elif a.mode == "stack":
            depth, chain = deepest(out)
            print("%s (%s, %s): fgs_slam_update deepest chain %d bytes (bound %d)" % (t, what, a.opt, depth, a.bound))
            for c in chain:
                print("    " + c)
        else:
            text, data, bss = sizes(cc, objs)
            base, c0, c, k0, kb = formula(t)
            depth, _ = deepest(out)
            print("%-17s %7d %6d %6d %9d %12d %7d %7.2f MiB" % (t, text, data, bss, base["slam"], base["keyframe"],
                                                              depth, (default_ram(base) + depth) / 1048576.0))
            formulas.append("%-17s %d + %.0f B + %.0f P + %.0f E + %.3f M + G(L, L)  |  T(W, H, N) + K (%.0f + %.0f B)"
                            " + 4 buckets  |  %d" % (t, c0, c["B"], c["P"], c["E"], c["M"], k0 + 48, kb + 2, depth))
    if formulas:
        print("RAM, bytes = sizeof(fgs_slam) | caller buffer (fgs_slam_bytes_needed) | stack of fgs_slam_update;")
        print("B FGS_MAX_BEAMS, P FGS_GA_MAX_POP, E FGS_GRAPH_MAX_EDGES, M FGS_GA_MEMO, L FGS_LOOP_MAP_CELLS;")
        print("W x H map extent in cells, N map tiles, K keyframes (buckets: the power of two >= K);")
        print("T(w, h, n) = 1 + 2 ceil(w/64) ceil(h/64) + (n + 1) 6656, G(w, h) = T(w, h, ceil(w/64) ceil(h/64)):")
        for f in formulas:
            print(f)
    if a.mode == "check":
        for lib in glob.glob(os.path.join(ROOT, "build", "**", "libfgslam.a"), recursive=True):
            nm = "i686-linux-gnu-nm" if "/i686" in lib and have("i686-linux-gnu-nm") else "nm"
            und = set(l.split()[1] for l in run([nm, lib]).splitlines() if l.split()[:1] == ["U"])
            heap = sorted(und & HEAP)
            if heap:
                bad.append("%s references the heap: %s" % (os.path.relpath(lib, ROOT), " ".join(heap)))
            else:
                print("%-17s no heap references" % os.path.relpath(lib, ROOT))
        if ran == 0:
            bad.append("no core target could be built (arm-none-eabi-gcc, i686-linux-gnu-gcc)")
        for b in bad:
            print("core check FAILED: " + b)
        sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()

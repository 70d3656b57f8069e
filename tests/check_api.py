#!/usr/bin/env python3
"""The libraries export their API and nothing else.

usage: python3 tests/check_api.py BUILD [--cc CC] [--cflags "FLAGS"]   (make check-api; run by make test)

The API of each library is the set of functions its public headers declare with FGS_API
(core: include/fgslam/*.h and include/fgslam/internal/*.h but the port's; port:
include/fgslam/lms200.h, p2os.h, serial.h). Checks, per library:
  static  every global symbol defined in BUILD/libfgslam.a (BUILD/libfgslam-port.a) is
          either hidden (-fvisibility=hidden, the Makefile's FGS_LIB_CFLAGS) or in that
          library's API: a default-visibility symbol outside it is an FGS_API on a
          function no public header declares, or a missing -fvisibility=hidden;
  shared  the core's sources compiled with -fPIC -fvisibility=hidden and linked with
          -shared export exactly its API in the dynamic symbol table (nothing more: a
          helper shared between files stays hidden; nothing less: every declared API
          function is defined);
  defined every API function of the library is defined in its archive (no stale
          declaration).
Prints the exported-symbol count of each library; exits 1 on any failure.
"""
import argparse, glob, os, re, subprocess, sys, tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PORT_HEADERS = ("lms200.h", "p2os.h", "serial.h")
LINKER_SYMBOLS = {"_init", "_fini", "_edata", "_end", "__bss_start"}  # what ld adds to any .so


def api_of(headers):
    """Names of the functions declared FGS_API in these headers (declarations may span lines)."""
    names = set()
    for h in headers:
        text = open(h).read()
        text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
        text = re.sub(r"//[^\n]*", " ", text)
        text = re.sub(r"^\s*#.*$", " ", text, flags=re.M)  # the macro's own definition
        for m in re.finditer(r"\bFGS_API\b([^(;{]*)\(", text):
            ident = re.findall(r"[A-Za-z_]\w*", m.group(1))
            if ident:
                names.add(ident[-1])
    return names


def symbols(readelf_args, path):
    """(name, binding, visibility) of each defined global or weak symbol."""
    out = subprocess.run(["readelf", "-W"] + readelf_args + [path], check=True, capture_output=True,
                         text=True).stdout
    res = []
    for line in out.splitlines():
        w = line.split()
        # Num: Value Size Type Bind Vis Ndx Name
        if len(w) >= 8 and w[0].endswith(":") and w[4] in ("GLOBAL", "WEAK") and w[6] != "UND":
            if w[3] in ("FUNC", "OBJECT", "NOTYPE", "TLS", "IFUNC"):
                res.append((w[7].split("@")[0], w[4], w[5]))
    return res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--cc", default=os.environ.get("CC", "cc"))
    ap.add_argument("--cflags", default="")
    a = ap.parse_args()
    inc = os.path.join(ROOT, "include", "fgslam")
    all_h = sorted(glob.glob(os.path.join(inc, "*.h")) + glob.glob(os.path.join(inc, "internal", "*.h")))
    port_h = [h for h in all_h if os.path.basename(h) in PORT_HEADERS]
    core_h = [h for h in all_h if h not in port_h]
    bad = []
    libs = (("libfgslam.a", api_of(core_h), "src"), ("libfgslam-port.a", api_of(port_h), "port"))
    for lib, api, src in libs:
        path = os.path.join(a.build, lib)
        if not os.path.exists(path):
            bad.append("%s: not built" % path)
            continue
        syms = symbols(["-s"], path)
        exported = set(n for n, _, vis in syms if vis == "DEFAULT")
        hidden = set(n for n, _, vis in syms if vis != "DEFAULT")
        extra = sorted(exported - api)
        if extra:
            bad.append("%s exports %d symbol(s) no public header declares FGS_API (built without -fvisibility=hidden, or FGS_API on a helper shared between "
                       "files: drop it, keep the declaration out of include/fgslam/): %s"
                       % (lib, len(extra), " ".join(extra)))
        missing = sorted(api - exported)
        if missing:
            bad.append("%s: FGS_API declared in its public headers but not exported by it: %s"
                       % (lib, " ".join(missing)))
        print("%-17s %3d exported (FGS_API), %3d hidden global symbols" % (lib, len(exported), len(hidden)))
        if src != "src":
            continue
        # the shared build: the same sources, position-independent, one .so
        with tempfile.TemporaryDirectory() as tmp:
            so = os.path.join(tmp, "libfgslam.so")
            cmd = ([a.cc] + a.cflags.split() + ["-fPIC", "-fvisibility=hidden", "-shared", "-I" +
                                                os.path.join(ROOT, "include")] +
                   sorted(glob.glob(os.path.join(ROOT, src, "*.c"))) + ["-o", so])
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                bad.append("shared build failed: %s\n%s" % (" ".join(cmd), r.stderr))
                continue
            dyn = set(n for n, _, vis in symbols(["--dyn-syms"], so) if vis == "DEFAULT")
            dyn -= LINKER_SYMBOLS
            if dyn != api:
                bad.append("shared libfgslam.so: exports %s; lacks %s" % (
                    " ".join(sorted(dyn - api)) or "nothing extra", " ".join(sorted(api - dyn)) or "nothing"))
            print("%-17s %3d exported (FGS_API) from a -shared -fvisibility=hidden build" % ("libfgslam.so",
                                                                                          len(dyn)))
    for b in bad:
        print("check-api FAILED: " + b)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()

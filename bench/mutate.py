#!/usr/bin/env python3
"""make mutate: a mutation check of the core (docs/mutate.md).

Copies the working tree (tracked and untracked-but-not-ignored files, as
they are now) to a scratch directory under build/mutate/, builds it once and
runs every test suite there (the baseline must pass). Then, per mutation of
bench/mutations.txt: a copy of that built tree, one exact-string replacement
in one file (it must match exactly once, else the mutation is STALE), an
incremental build, and the test suites: the ones the entry names first, then
the others from the fastest, stopping at the first that fails (the verdict
is make test's: one failing suite is enough). Prints a table and exits 1
when any mutation is MISSED, STALE or BUILD-FAIL.

The real tree is only read; everything is written under a fresh
build/mutate/run-* directory (removed at the end unless --keep), so runs may
overlap. Every build and every suite has a time limit.

usage: bench/mutate.py [-j JOBS] [--keep] [--list] [NAME_OR_GLOB ...]
"""
import argparse
import concurrent.futures
import fnmatch
import os
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
LIST = os.path.join(ROOT, "bench", "mutations.txt")
BUILD_TIMEOUT = 900      # seconds, one build
SUITE_MIN_TIMEOUT = 60   # seconds; else 10 x the suite's baseline time


class Mutation:
    def __init__(self, name, path, line):
        self.name, self.path, self.line = name, path, line
        self.why, self.expect, self.old, self.new = "", [], [], []


def parse(path):
    """Entries: '@ name file', then '? why', '! suites', '-old', '+new' lines."""
    out, cur = [], None
    with open(path, encoding="utf-8") as f:
        for n, raw in enumerate(f, 1):
            line = raw.rstrip("\n")
            if line.startswith("@ "):
                parts = line[2:].split()
                if len(parts) != 2:
                    sys.exit(f"{path}:{n}: '@ name file' expected")
                cur = Mutation(parts[0], parts[1], n)
                out.append(cur)
            elif cur is not None and line.startswith("?"):
                cur.why = (cur.why + " " + line[1:].strip()).strip()
            elif cur is not None and line.startswith("!"):
                cur.expect += line[1:].split()
            elif cur is not None and line.startswith("-"):
                cur.old.append(line[1:])
            elif cur is not None and line.startswith("+"):
                cur.new.append(line[1:])
            elif line.strip() == "" or line.startswith("#"):
                continue
            else:
                sys.exit(f"{path}:{n}: unexpected line: {line!r}")
    names = [m.name for m in out]
    dup = {x for x in names if names.count(x) > 1}
    if dup:
        sys.exit(f"{path}: duplicate names: {' '.join(sorted(dup))}")
    for m in out:
        if not m.old:
            sys.exit(f"{path}:{m.line}: {m.name} has no '-' line")
    return out


def old_text(m):
    return "\n".join(m.old)


def new_text(m):
    return "\n".join(m.new)


def matches(tree, m):
    p = os.path.join(tree, m.path)
    if not os.path.isfile(p):
        return 0
    with open(p, encoding="utf-8") as f:
        return f.read().count(old_text(m))


def apply(tree, m):
    p = os.path.join(tree, m.path)
    with open(p, encoding="utf-8") as f:
        text = f.read()
    with open(p, "w", encoding="utf-8") as f:
        f.write(text.replace(old_text(m), new_text(m), 1))
    now = time.time() + 2  # newer than any object copied from the base build
    os.utime(p, (now, now))


def copy_sources(dst):
    files = subprocess.run(["git", "ls-files", "-z", "-c", "-o", "--exclude-standard"], cwd=ROOT, check=True,
                           capture_output=True).stdout.split(b"\0")
    for rel in files:
        if not rel:
            continue
        rel = rel.decode()
        src = os.path.join(ROOT, rel)
        if not os.path.isfile(src) or rel.startswith("build/"):
            continue
        os.makedirs(os.path.join(dst, os.path.dirname(rel)), exist_ok=True)
        shutil.copy2(src, os.path.join(dst, rel))


def build(tree, jobs):
    try:
        r = subprocess.run(["make", f"-j{jobs}", "all", "tests"], cwd=tree, capture_output=True, text=True,
                           timeout=BUILD_TIMEOUT)
    except subprocess.TimeoutExpired:
        return False, "build timed out"
    return r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]


def suites(tree):
    d = os.path.join(tree, "build", "tests")
    return sorted(x for x in os.listdir(d) if x.startswith("test_"))


def run_suite(tree, suite, timeout):
    env = dict(os.environ, FGS_BIN_DIR="build/bin", CC=os.environ.get("CC", "cc"))
    for k in ("FGS_TEST_SKIP", "FGS_TEST_NO_LOOPS", "FGS_TEST_SEED", "FGS_TEST_RUNNER"):
        env.pop(k, None)
    t0 = time.time()
    try:
        r = subprocess.run([os.path.join("build", "tests", suite)], cwd=tree, env=env, capture_output=True,
                           text=True, timeout=timeout)
        ok, out = r.returncode == 0, r.stdout + r.stderr
    except subprocess.TimeoutExpired:
        ok, out = False, "timed out"
    return ok, time.time() - t0, out


def failed_cases(out):
    cases = []
    for ln in out.splitlines():
        if ln.startswith("[  FAILED  ] test_") and ln.split("]", 1)[1].strip() not in cases:
            cases.append(ln.split("]", 1)[1].strip())
    return cases


def check(run_dir, base, m, order, limits, keep):
    t0 = time.time()
    work = os.path.join(run_dir, m.name)
    shutil.copytree(base, work, symlinks=True)
    try:
        apply(work, m)
        ok, log = build(work, 1)
        if not ok:
            errors = [ln for ln in log.splitlines() if "error:" in ln] or log.strip().splitlines()[-1:]
            return m, "BUILD-FAIL", errors[0][:120] if errors else "", time.time() - t0
        first = [s for s in m.expect if s in order]
        for s in first + [s for s in order if s not in first]:
            ok, _, out = run_suite(work, s, limits[s])
            if not ok:
                cases = failed_cases(out)
                by = s + (": " + ", ".join(cases[:2]) if cases else (" (timeout)" if out == "timed out" else " (crash)"))
                return m, "caught", by, time.time() - t0
        return m, "MISSED", "", time.time() - t0
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-j", "--jobs", type=int, default=int(os.environ.get("MUTATE_JOBS", "2")))
    ap.add_argument("--keep", action="store_true", help="keep the scratch trees")
    ap.add_argument("--list", action="store_true", help="list the mutations and whether they still apply")
    ap.add_argument("names", nargs="*", help="mutation names or globs (default: all)")
    a = ap.parse_args()
    muts = parse(LIST)
    if a.names:
        muts = [m for m in muts if any(fnmatch.fnmatch(m.name, g) for g in a.names)]
        if not muts:
            sys.exit("no mutation matches " + " ".join(a.names))
    if a.list:
        for m in muts:
            n = matches(ROOT, m)
            print(f"{m.name:34} {m.path:18} {'ok' if n == 1 else 'STALE (%d matches)' % n:18} {m.why}")
        return 0
    os.makedirs(os.path.join(ROOT, "build", "mutate"), exist_ok=True)
    run_dir = tempfile.mkdtemp(prefix="run-", dir=os.path.join(ROOT, "build", "mutate"))
    base = os.path.join(run_dir, "base")
    t_start = time.time()
    results = []
    try:
        copy_sources(base)
        stale = [m for m in muts if matches(base, m) != 1]
        live = [m for m in muts if m not in stale]
        for m in stale:
            results.append((m, "STALE", f"{matches(base, m)} matches of the old text", 0.0))
        print(f"mutate: {len(live)} mutations ({len(stale)} stale) in {run_dir}", flush=True)
        ok, log = build(base, max(a.jobs, 1))
        if not ok:
            print(log)
            sys.exit("mutate: the unmutated tree does not build")
        order, limits, times = suites(base), {}, {}
        for s in order:
            ok, dt, out = run_suite(base, s, 1800)
            if not ok:
                print(out[-3000:])
                sys.exit(f"mutate: {s} fails on the unmutated tree")
            times[s] = dt
            limits[s] = max(SUITE_MIN_TIMEOUT, 10 * dt)
        order.sort(key=lambda s: times[s])
        print(f"mutate: baseline passes ({len(order)} suites, {sum(times.values()):.0f} s)", flush=True)
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(a.jobs, 1)) as ex:
            futs = [ex.submit(check, run_dir, base, m, order, limits, a.keep) for m in live]
            for f in concurrent.futures.as_completed(futs):
                r = f.result()
                results.append(r)
                print(f"  {r[1]:10} {r[0].name}", flush=True)
    finally:
        if not a.keep:
            shutil.rmtree(run_dir, ignore_errors=True)
    rank = {m.name: i for i, m in enumerate(muts)}
    results.sort(key=lambda r: rank[r[0].name])
    print()
    print(f"| {'mutation':34} | {'file':16} | {'verdict':10} | caught by |")
    print(f"|{'-' * 36}|{'-' * 18}|{'-' * 12}|-----------|")
    for m, verdict, by, _ in results:
        print(f"| {m.name:34} | {m.path:16} | {verdict:10} | {by} |")
    counts = {v: sum(1 for r in results if r[1] == v) for v in ("caught", "MISSED", "STALE", "BUILD-FAIL")}
    print()
    print("mutate: " + ", ".join(f"{n} {v}" for v, n in counts.items()) + f" ({time.time() - t_start:.0f} s)")
    return 0 if counts["caught"] == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())

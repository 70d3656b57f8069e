#!/usr/bin/env python3
"""Builds one tree per registration / loop heuristic switched off (docs/heuristics.md).

The switches are entries of bench/mutations.txt (named below) and of
bench/heuristics.txt (the ones make mutate does not list), applied with
bench/mutate.py's machinery: build/heur/base is a copy of the working tree
as it is, built; build/heur/NAME a copy of that with NAME's one exact-string
change, built incrementally. The replay tool of each is then at
build/heur/NAME/build/bin/fgslam-replay, for bench/spread.sh (BUILD=...) and
../shared/bench/real.py (--replay ...).

usage: bench/heuristics.py [build] [--list] [-j JOBS] [NAME_OR_GLOB ...]   (default: base and all)
       bench/heuristics.py measure [--killian] [NAME[-101] ...]      base, base-101 and all, one at a time
       bench/heuristics.py table                                     docs/heuristics.md's tables

measure, per variant, into build/heur-runs/NAME/: bench/spread.sh on aces,
csail and intel (30 runs each: data seeds 1-10 x 3 levels, the default GA
seed; SPREAD_WORK_LOGS reused), then ../shared/bench/real.py at GA seeds 1,
2 (together) and 3; with --killian also MIT Killian moderate at data seeds
1-2. NAME-101: NAME's build, the spread only, at GA seed 101 (base-101: the
noise of one spread, the same build against itself).
A variant already measured (its files there) is skipped; run two measure
processes at once at most (each runs two replays at a time).
"""
import argparse
import fnmatch
import os
import shutil
import subprocess
import statistics
import sys
import math

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mutate  # noqa: E402

# the heuristics' switches in bench/mutations.txt
FROM_MUTATIONS = [
    "slam_recovery_off", "slam_second_opinion_off", "slam_turn_check_off", "slam_write_skip_off",
    "slam_near_heading_resweep_off", "loop_snap_off", "loop_ambiguity_off", "loop_self_constraint_off",
    "loop_agreement_off", "loop_joint_check_off", "fitness_opaque_probes_off", "fitness_free_penalty_off",
]
# several switches at once: what the recommended removals do together
COMBOS = {
    "combo_registration_off": ["slam_turn_check_off", "slam_write_skip_off", "slam_recent_margin_off",
                               "fitness_free_penalty_off", "loop_snap_all_off"],
    "combo_loop_checks_off": ["loop_ambiguity_off", "loop_self_constraint_off", "loop_agreement_off"],
    # two of the three off: is the one left enough?
    "combo_only_ambiguity": ["loop_self_constraint_off", "loop_agreement_off"],
    "combo_only_self_constraint": ["loop_ambiguity_off", "loop_agreement_off"],
    "combo_only_agreement": ["loop_ambiguity_off", "loop_self_constraint_off"],
}
EXTRA = os.path.join(mutate.ROOT, "bench", "heuristics.txt")
OUT = os.path.join(mutate.ROOT, "build", "heur")
RUNS = os.path.join(mutate.ROOT, "build", "heur-runs")
SHARED = os.path.join(mutate.ROOT, "..", "shared")
SPREAD_LOGS = " ".join(os.path.join("..", "shared", "data", "carmen", f + "-corrected.log.gz")
                       for f in ("aces", "csail", "intel"))
SPREAD_WORK_LOGS = os.environ.get("SPREAD_WORK_LOGS", "/tmp/spread-logs")
KILLIAN = os.path.join(SHARED, "data", "carmen", "infinite-corridor-corrected.log.gz")
KILLIAN_WORK = os.environ.get("KILLIAN_WORK", "/tmp/heur-killian")


def variants():
    by_name = {m.name: m for m in mutate.parse(mutate.LIST)}
    missing = [n for n in FROM_MUTATIONS if n not in by_name]
    if missing:
        sys.exit("heuristics: not in mutations.txt: " + " ".join(missing))
    out = [by_name[n] for n in FROM_MUTATIONS] + mutate.parse(EXTRA)
    single = {m.name: m for m in out}
    for name, parts in COMBOS.items():
        c = mutate.Mutation(name, "+".join(single[p].path for p in parts), 0)
        c.why = "together: " + " ".join(parts)
        c.parts = [single[p] for p in parts]
        out.append(c)
    return out


def parts(m):
    return getattr(m, "parts", [m])


def make(tree, jobs):
    r = subprocess.run(["make", f"-j{jobs}", "all"], cwd=tree, capture_output=True, text=True,
                       timeout=mutate.BUILD_TIMEOUT)
    return r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


def replay_of(v):
    return os.path.join(OUT, v[:-4] if v.endswith("-101") else v, "build", "bin", "fgslam-replay")


def measure(names, killian):
    for v in names:
        d = os.path.join(RUNS, v)
        os.makedirs(d, exist_ok=True)
        try:
            os.mkdir(os.path.join(d, "lock"))  # another measure process has it
        except FileExistsError:
            continue
        if not os.path.exists(replay_of(v)):
            print("heuristics: not built:", v, flush=True)
            continue
        env = dict(os.environ, SPREAD_LOGS=SPREAD_LOGS, SPREAD_GA="101" if v.endswith("-101") else "d",
                   SPREAD_WORK=os.path.join(d, "spread"), SPREAD_WORK_LOGS=SPREAD_WORK_LOGS,
                   BUILD=os.path.dirname(os.path.dirname(replay_of(v))))
        if not os.path.exists(os.path.join(d, "spread", "runs.txt")):
            with open(os.path.join(d, "spread.txt"), "w") as out:
                subprocess.run(["sh", "bench/spread.sh"], cwd=mutate.ROOT, env=env, stdout=out,
                               stderr=subprocess.DEVNULL)
        if not v.endswith("-101"):
            def real(seed):
                out = open(os.path.join(d, "real-%d.txt" % seed), "w")
                return subprocess.Popen([sys.executable, os.path.join(SHARED, "bench", "real.py"), "--replay",
                                         replay_of(v), "--work", os.path.join(d, "real-%d" % seed), "--",
                                         "--seed", str(seed)], cwd=mutate.ROOT, stdout=out,
                                        stderr=subprocess.STDOUT)
            for group in ((1, 2), (3,)):
                for p in [real(g) for g in group if not os.path.exists(os.path.join(d, "real-%d.txt" % g))]:
                    p.wait()
        if killian and not v.endswith("-101"):
            truth = os.path.join(KILLIAN_WORK, "truth.tum")
            for seed in (1, 2):
                log = os.path.join(KILLIAN_WORK, "kill-%d.log" % seed)
                if not os.path.exists(log):
                    os.makedirs(KILLIAN_WORK, exist_ok=True)
                    subprocess.run([sys.executable, os.path.join(SHARED, "bench", "mkodo.py"), KILLIAN, "moderate",
                                    str(seed), log, truth], stdout=subprocess.DEVNULL, check=True)
                o = os.path.join(d, "killian-%d" % seed)
                subprocess.run([replay_of(v), log, "-o", o, "--quiet"], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
                r = subprocess.run([sys.executable, os.path.join(SHARED, "bench", "evalrel.py"), truth,
                                    os.path.join(o, "trajectory.tum")], capture_output=True, text=True)
                with open(os.path.join(d, "killian-%d.txt" % seed), "w") as f:
                    f.write(r.stdout)
        print("measured", v, flush=True)


def load_spread(v):
    runs = {}
    p = os.path.join(RUNS, v, "spread", "runs.txt")
    if os.path.exists(p):
        for line in open(p):
            w = line.split()
            if len(w) == 9:
                runs[(w[0], w[1], w[2])] = float(w[8])  # ATE (the GA seed column differs in NAME-101)
    return runs


GROUPS = [(log, lv) for log in ("aces", "csail", "intel") for lv in ("mild", "moderate", "severe")]


def spread_summary(runs):
    """lost runs (ATE > 1 m), per group (lost, median ATE of the rest), gmean of the group medians"""
    groups, lost, logs = {}, 0, []
    for g in GROUPS:
        ate = [a for k, a in runs.items() if k[:2] == g]
        kept = [a for a in ate if a <= 1.0]
        med = statistics.median(kept) if kept else float("nan")
        groups[g] = (len(ate) - len(kept), med)
        lost += len(ate) - len(kept)
        if kept:
            logs.append(math.log(med))
    return lost, groups, (math.exp(sum(logs) / len(logs)) if logs else float("nan")), len(logs)


def load_real(v):
    """{seed: {log: (trans, rot, over)}}"""
    out = {}
    for seed in (1, 2, 3):
        p = os.path.join(RUNS, v, "real-%d.txt" % seed)
        if not os.path.exists(p):
            continue
        rows = {}
        for line in open(p):
            w = line.split()
            if len(w) == 10 and w[0] != "log":
                rows[w[0]] = (float(w[5]), float(w[7]), float(w[9]))
            elif len(w) > 2 and w[2] in ("FAILED", "NOT"):
                rows[w[0]] = (99.0, 99.0, 1.0)
        out[seed] = rows
    return out


def load_killian(v):
    out = {}
    for seed in (1, 2):
        p = os.path.join(RUNS, v, "killian-%d.txt" % seed)
        if os.path.exists(p):
            w = open(p).read().split()
            out[seed] = float(w[w.index("ate") + 1]) if "ate" in w else 99.0
    return out


def group_text(lost, med):
    if not med == med:
        return "all lost"
    return ("%d lost " % lost if lost else "") + "%.3f" % med


def same_files(a, b):
    """how many of the trajectories under a and b (same relative paths) are byte-identical, of how many"""
    import filecmp
    same = n = 0
    for root, _, files in os.walk(a):
        for f in files:
            if f == "trajectory.tum":
                other = os.path.join(b, os.path.relpath(os.path.join(root, f), a))
                if os.path.exists(other):
                    n += 1
                    same += filecmp.cmp(os.path.join(root, f), other, shallow=False)
    return same, n


def table(names):
    base_lost, base_groups, base_g, _ = spread_summary(load_spread("base"))
    print("| switched off | spread runs changed | lost (GA d / 101) | gmean ATE m (GA d / 101) |"
          " groups that move at GA d (base -> off) | real trans m | real rot deg | real over0.1 |"
          " real runs changed | Killian mod. ATE m s1 / s2 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for v in ["base"] + [n for n in names if n != "base"]:
        runs = load_spread(v)
        if not runs:
            continue
        lost, groups, g, ng = spread_summary(runs)
        lost_s, g_s = ["%d" % lost], ["%.4f" % g + ("" if ng == len(GROUPS) else " (%d of 9 groups)" % ng)]
        again = load_spread(v + "-101")
        if again:
            l2, _, g2, ng2 = spread_summary(again)
            lost_s.append("%d" % l2)
            g_s.append("%.4f" % g2 + ("" if ng2 == len(GROUPS) else " (%d of 9 groups)" % ng2))
        moves = []
        for grp in GROUPS:
            bl, bm = base_groups[grp]
            vl, vm = groups[grp]
            if v != "base" and (abs(vl - bl) >= 2 or not vm == vm or abs(vm / bm - 1) >= 0.2):
                moves.append("%s %s %s -> %s" % (grp[0], grp[1][:3], group_text(bl, bm), group_text(vl, vm)))
        changed = "" if v == "base" else "%d of %d" % (lambda sn: (sn[1] - sn[0], sn[1]))(
            same_files(os.path.join(RUNS, "base", "spread"), os.path.join(RUNS, v, "spread")))
        real = load_real(v)
        cells = []
        for i in range(3):
            # mean over seeds of the worst log, as real.py's last line reports it
            worst = [max(r[i] for r in real[s].values()) for s in sorted(real) if real[s]]
            cells.append(("%.4f" if i == 0 else "%.3f") % statistics.mean(worst) if worst else "")
        rchanged = ""
        if v != "base" and real:
            sm, n = 0, 0
            for seed in (1, 2, 3):
                a, b = same_files(os.path.join(RUNS, "base", "real-%d" % seed), os.path.join(RUNS, v, "real-%d" % seed))
                sm, n = sm + a, n + b
            rchanged = "%d of %d" % (n - sm, n)
        k = load_killian(v)
        print("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            v, changed or "-", " / ".join(lost_s), " / ".join(g_s), "; ".join(moves) if moves else "-",
            cells[0], cells[1], cells[2], rchanged or "-", " / ".join("%.2f" % k[s] for s in sorted(k)) if k else ""))
    print()
    print("real.py per log, mean over GA seeds 1-3 (trans m / rot deg / over0.1):")
    print()
    print("| switched off | csail | fr079 | intel |")
    print("|---|---|---|---|")
    for v in ["base"] + [n for n in names if n != "base"]:
        real = load_real(v)
        if not real:
            continue
        row = []
        for log in ("csail", "fr079", "intel"):
            xs = [real[s][log] for s in real if log in real[s]]
            row.append(" / ".join(("%.4f", "%.3f", "%.3f")[i] % statistics.mean(x[i] for x in xs) for i in range(3))
                       if xs else "")
        print("| %s | %s |" % (v, " | ".join(row)))
    _ = base_lost, base_g


def main():
    if len(sys.argv) > 1 and sys.argv[1] in ("measure", "table"):
        cmd = sys.argv.pop(1)
        ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
        ap.add_argument("--killian", action="store_true")
        ap.add_argument("names", nargs="*")
        a = ap.parse_args()
        names = [m.name for m in variants()]
        if a.names:
            names = [n for n in a.names if n in ["base", "base-101"] + names or n[:-4] in ["base"] + names]
        if cmd == "table":
            table(names)
        else:
            measure(names if a.names else ["base", "base-101"] + names, a.killian)
        return 0
    if len(sys.argv) > 1 and sys.argv[1] == "build":
        sys.argv.pop(1)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-j", "--jobs", type=int, default=2)
    ap.add_argument("--list", action="store_true")
    ap.add_argument("names", nargs="*")
    a = ap.parse_args()
    vs = variants()
    if a.names:
        vs = [m for m in vs if any(fnmatch.fnmatch(m.name, g) for g in a.names)]
    if a.list:
        for m in vs:
            n = min(mutate.matches(mutate.ROOT, p) for p in parts(m))
            print(f"{m.name:32} {m.path:16} {'ok' if n == 1 else 'STALE (%d)' % n:10} {m.why}")
        return 0
    base = os.path.join(OUT, "base")
    if not os.path.exists(os.path.join(base, "build", "bin", "fgslam-replay")):
        shutil.rmtree(base, ignore_errors=True)
        mutate.copy_sources(base)
        ok, log = make(base, a.jobs)
        if not ok:
            sys.exit(log + "\nheuristics: the base tree does not build")
        print("base", os.path.join(base, "build"), flush=True)
    bad = 0
    for m in vs:
        work = os.path.join(OUT, m.name)
        if any(mutate.matches(base, p) != 1 for p in parts(m)):
            print(f"STALE {m.name}", flush=True)
            bad += 1
            continue
        shutil.rmtree(work, ignore_errors=True)
        shutil.copytree(base, work, symlinks=True)
        for p in parts(m):
            mutate.apply(work, p)
        ok, log = make(work, a.jobs)
        print(("built " if ok else "BUILD-FAIL ") + m.name, os.path.join(work, "build"), flush=True)
        if not ok:
            print(log)
            bad += 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

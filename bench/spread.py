#!/usr/bin/env python3
"""Summarises bench/spread.sh tables: per log and level, runs that lose the map
(ATE > --fail-ate m) and the medians of ATE and revisit error over the runs
that keep it; last, the lost runs and the geometric mean of the nine group
medians. With several tables, side by side over the runs they share.

usage: python3 bench/spread.py RUNS.txt [RUNS2.txt ...] [--fail-ate 1.0]

A row: log level data_seed ga_seed local_m local_deg revisit_m revisit_deg ate_m.
Two tables of the same build at other GA seeds are the noise to judge a
difference against (docs/loops.md, "How much one run says").
"""
import argparse
import math
import statistics


def load(path):
    runs = {}
    for line in open(path):
        w = line.split()
        if len(w) == 9:
            runs[tuple(w[:4])] = [float(x) for x in w[4:]]
    return runs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("tables", nargs="+")
    ap.add_argument("--fail-ate", type=float, default=1.0)
    a = ap.parse_args()
    tables = [load(p) for p in a.tables]
    keys = set(tables[0])
    for t in tables[1:]:
        keys &= set(t)
    if not keys:
        raise SystemExit("spread.py: the tables share no run")
    print("runs %d" % len(keys))
    print("%-16s" % "log level" + "".join("  %-30s" % p[-30:] for p in a.tables))
    logs = sorted({k[0] for k in keys})
    totals = [[0, []] for _ in tables]
    for log in logs:
        for level in ("mild", "moderate", "severe"):
            ks = [k for k in keys if k[0] == log and k[1] == level]
            if not ks:
                continue
            row = "%-16s" % ("%s %s" % (log, level))
            for i, t in enumerate(tables):
                kept = [t[k] for k in ks if t[k][4] <= a.fail_ate]
                lost = len(ks) - len(kept)
                totals[i][0] += lost
                if kept:
                    ate = statistics.median(r[4] for r in kept)
                    rev = statistics.median(r[2] for r in kept)
                    totals[i][1].append(math.log(ate))
                    row += "  lost %2d ATE %.3f rev %.3f  " % (lost, ate, rev)
                else:
                    row += "  lost %2d (all)                " % lost
            print(row)
    row = "%-16s" % "all"
    for lost, logs_ in totals:
        g = math.exp(sum(logs_) / len(logs_)) if logs_ else float("nan")
        row += "  lost %2d gmean ATE %.4f      " % (lost, g)
    print(row)


if __name__ == "__main__":
    main()

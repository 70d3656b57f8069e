#!/usr/bin/env python3
"""Compares replay-benchmark tables (the output of ../shared/bench/run.py) of two builds.

usage: python3 bench/compare.py A.txt B.txt [--fail-ate 1.0] [--max-ratio 1.10]

A single run is not a measurement: the GA is stochastic and a run either converges or
loses the map (ATE of metres), so run.py's "worst" line compares failure luck. This
prints, over every run of each table (several seeds, every log and level): the number
of failed runs (ATE > --fail-ate m), the median of each error over all runs, the mean of
each error over the runs that did not fail, and per log and level the median over its
seeds, summarised by the geometric mean of those medians' ratios B / A, over all runs and
over the runs that did not fail. A group's median over all its runs is a failure count in
disguise where about half its runs lose the map (severe: a group's ratio swung 0.34-4.7x
between two builds that fail as often); it is printed, and the one over runs that did not
fail is judged, failures being judged by their count. The pooled
median mixes logs whose errors sit apart (csail's revisit rotation is ~1.8 deg by its
truth, the others' ~0.4), so it can jump from one log's values to another's between two
builds that agree log by log; it is printed, not judged. Exit 1 if the per-group figure
(runs not failed) or the mean of B exceeds A by more than --max-ratio, or B fails more often than two
standard deviations of the difference of two counts allow (2 sqrt(fA + fB)).
"""
import argparse, math, statistics, sys

COLS = ["loc_m", "loc_deg", "rev_m", "rev_deg", "ate_m"]


def load(path):
    runs = []
    for line in open(path):
        w = line.split()
        if len(w) == 11 and w[3].isdigit():
            try:
                runs.append(dict(zip(COLS, (float(x) for x in w[6:11])), tag="%s-%s-%s" % (w[0], w[1], w[2]),
                                 group="%s %s" % (w[0], w[1])))
            except ValueError:
                pass
    return runs


def summary(runs, fail_ate):
    good = [r for r in runs if r["ate_m"] <= fail_ate]
    med = {c: statistics.median(r[c] for r in runs) for c in COLS}
    mean = {c: statistics.mean(r[c] for r in good) if good else float("nan") for c in COLS}
    return len(runs), len(runs) - len(good), med, mean


def grouped(ra, rb, fail_ate=None):
    """Geometric mean over the log x level groups of median(B) / median(A);
    with fail_ate, over each group's runs that did not fail."""
    ga, gb = {}, {}
    for r in ra:
        if fail_ate is None or r["ate_m"] <= fail_ate:
            ga.setdefault(r["group"], []).append(r)
    for r in rb:
        if fail_ate is None or r["ate_m"] <= fail_ate:
            gb.setdefault(r["group"], []).append(r)
    out = {}
    for c in COLS:
        logs = [math.log(statistics.median(x[c] for x in gb[g]) / statistics.median(x[c] for x in ga[g]))
                for g in ga if g in gb and statistics.median(x[c] for x in ga[g]) > 0]
        out[c] = math.exp(sum(logs) / len(logs)) if logs else float("nan")
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--fail-ate", type=float, default=1.0)
    ap.add_argument("--max-ratio", type=float, default=1.10)
    a = ap.parse_args()
    ra, rb = load(a.a), load(a.b)
    sa, sb = summary(ra, a.fail_ate), summary(rb, a.fail_ate)
    worse = []
    print("%-28s %5s %6s  %s" % ("", "runs", "failed", "  ".join("%9s" % c for c in COLS)))
    for name, s in (("A " + a.a, sa), ("B " + a.b, sb)):
        print("%-28s %5d %6d" % (name[-28:], s[0], s[1]))
        print("%-28s %5s %6s  %s" % ("  median, all runs", "", "", "  ".join("%9.4f" % s[2][c] for c in COLS)))
        print("%-28s %5s %6s  %s" % ("  mean, runs not failed", "", "", "  ".join("%9.4f" % s[3][c] for c in COLS)))
    for label, i in (("median B/A (pooled)", 2), ("mean B/A (not failed)", 3)):
        ratios = [sb[i][c] / sa[i][c] if sa[i][c] > 0 else float("nan") for c in COLS]
        print("%-28s %5s %6s  %s" % (label, "", "", "  ".join("%9.3f" % r for r in ratios)))
        if i == 3:
            worse += ["%s %s %.3f" % (label, c, r) for c, r in zip(COLS, ratios) if r > a.max_ratio]
    g = grouped(ra, rb)
    print("%-28s %5s %6s  %s" % ("per log+level median B/A", "", "", "  ".join("%9.3f" % g[c] for c in COLS)))
    g = grouped(ra, rb, a.fail_ate)
    print("%-28s %5s %6s  %s" % ("  the same, not failed", "", "", "  ".join("%9.3f" % g[c] for c in COLS)))
    worse += ["per log+level median B/A (not failed) %s %.3f" % (c, g[c]) for c in COLS if g[c] > a.max_ratio]
    if sb[1] - sa[1] > 2 * math.sqrt(sa[1] + sb[1]):
        worse.append("B failed %d runs, A %d" % (sb[1], sa[1]))
    for w in worse:
        print("worse than %.0f %%: %s" % (100 * (a.max_ratio - 1), w))
    sys.exit(1 if worse else 0)


if __name__ == "__main__":
    main()

"""Medians of the image-error runs of scripts/image-curves.sh.

usage: image_curves.py RUNS.csv SUMMARY.md MEDIANS.csv

For every method and budget B (1, 2, 5, 10, 20, 30, 60, 100, 300 s), each
run's state after its last pass ended within B; the median over the runs
of its measured error (corrected for the reference's own error), of the
estimate and of the passes. Budgets that a run did not reach are left
out. MEDIANS.csv: method,budget,measured,estimated,passes.
"""
import csv
import statistics
import sys

BUDGETS = [1, 2, 5, 10, 20, 30, 60, 100, 300]


def main(path, summary, medians):
    rows = {}
    header = []
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                header.append(line.strip("# \n"))
                continue
            if line.startswith("label,"):
                continue
            cols = line.strip().split(",")
            label, seed, p, sec, est, meas, corr = cols[:7]
            bias = float(cols[8]) if len(cols) > 8 else float("nan")
            rows.setdefault(label, {}).setdefault(seed, []).append(
                (float(sec), int(p), float(est), float(corr), bias))
    out = []
    for label, runs in rows.items():
        for b in BUDGETS:
            at = []
            for passes in runs.values():
                done = [r for r in passes if r[0] <= b]
                if not done or passes[-1][0] < 0.8 * b:
                    continue  # the run ended well before this budget
                at.append(done[-1])
            if len(at) < len(runs):
                continue
            out.append((label, b, statistics.median(r[3] for r in at),
                        statistics.median(r[2] for r in at),
                        statistics.median(r[1] for r in at),
                        statistics.median(r[4] for r in at)))
    with open(medians, "w") as f:
        w = csv.writer(f)
        w.writerow(["method", "budget", "measured", "estimated", "passes",
                    "bias"])
        for r in out:
            w.writerow([r[0], r[1], "%.5g" % r[2], "%.5g" % r[3], r[4],
                        "%.5g" % r[5]])
    methods = list(rows)
    with open(summary, "w") as f:
        f.write("<!-- %s -->\n" % "; ".join(header))
        f.write("| budget s | " + " | ".join(methods) + " |\n")
        f.write("|---|" + "---|" * len(methods) + "\n")
        for b in BUDGETS:
            cells = []
            for m in methods:
                hit = [r for r in out if r[0] == m and r[1] == b]
                if not hit:
                    cells.append("")
                    continue
                r = hit[0]
                bias = ("" if r[5] != r[5] or r[5] == 0
                        else ", bias %.2f %%" % (100 * r[5]))
                cells.append("%.2f %% (est. %.2f %%%s, %d passes)" %
                             (100 * r[2], 100 * r[3], bias, r[4]))
            if any(cells):
                f.write("| %g | %s |\n" % (b, " | ".join(cells)))


if __name__ == "__main__":
    main(*sys.argv[1:4])

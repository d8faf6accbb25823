#!/usr/bin/env python3
"""Throughput of qmcgi's sequences against scipy.stats.qmc (docs/python.md).

    PYTHONPATH=build/release/python python3 tests/bench/bench_python_seq.py [--repeat R] [--split]

For each engine: R timed runs (after one untimed warm-up) of a fresh
engine's random(2^20) in d = 16; prints the median, the minimum and the
maximum seconds, the median rate in points per second and the speed-up of
the medians. SciPy's call makes a new array on one thread (its Sobol'
and Halton do not split the work). qmcgi's: into a new array per call on
one thread (the default, workers=1, as SciPy's), into a new array with
workers=-1 (every CPU of the process), and into one reused array
(random(n, out=...)) on one thread. Checks first that both sides give the
same points where the sequences are the same (unscrambled Sobol' and
Halton).
"""

import argparse
import os
import platform
import resource
import statistics
import time

import numpy as np
import qmcgi
from qmcgi import _alloc
from scipy.stats import qmc

D, N = 16, 2**20


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def timed(calls, repeat):
    """Seconds of each call(), repeat times, the calls taking turns so
    that a change in the machine's load falls on all of them alike; one
    untimed round first (caches, lazy imports). calls: name -> a function
    that makes a fresh engine and returns its timed call."""
    t = {name: [] for name in calls}
    for r in range(repeat + 1):
        for name, make in calls.items():
            call = make()
            t0 = time.perf_counter()
            call()
            if r:
                t[name].append(time.perf_counter() - t0)
    return t


def fresh(make, **kw):
    """A function that makes a fresh engine and returns its random(N,
    **kw) call, to be timed."""
    def prepare():
        e = make()
        return lambda: e.random(N, **kw)
    return prepare


CASES = [
    ("Sobol' d=16", lambda: qmcgi.Sobol(D),
     lambda: qmc.Sobol(D, scramble=False)),
    # SciPy's scramble (a linear matrix scramble and a digital shift)
    # against each of ours: a digital shift alone, and Owen's
    ("Sobol' d=16 digit", lambda: qmcgi.Sobol(D, scramble="digit", seed=1),
     lambda: qmc.Sobol(D, scramble=True, seed=1)),
    ("Sobol' d=16 owen", lambda: qmcgi.Sobol(D, scramble="owen", seed=1),
     lambda: qmc.Sobol(D, scramble=True, seed=1)),
    ("Halton d=16", lambda: qmcgi.Halton(D),
     lambda: qmc.Halton(D, scramble=False)),
    ("Halton d=16 digit", lambda: qmcgi.Halton(D, scramble="digit", seed=1),
     lambda: qmc.Halton(D, scramble=True, seed=1)),
]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=11)
    ap.add_argument("--split", action="store_true",
                    help="where a new array's time goes, instead")
    args = ap.parse_args()
    # the same points, or the comparison would be of different work
    a, b = qmcgi.Sobol(D).random(4096), qmc.Sobol(D, scramble=False).random(4096)
    assert np.array_equal(a, b), "Sobol' differs from SciPy's"
    a, b = qmcgi.Halton(D).random(4096), qmc.Halton(D, scramble=False).random(4096)
    assert np.allclose(a, b, rtol=0, atol=1e-15), "Halton differs from SciPy's"

    print(f"qmcgi {qmcgi.__version__}, numpy {np.__version__}, "
          f"scipy {__import__('scipy').__version__}")
    print(f"CPU: {cpu_name()}, {os.cpu_count()} logical CPUs, "
          f"load average {os.getloadavg()[0]:.2f}")
    print(f"random({N}) in d = {D}, {args.repeat} runs each, seconds "
          "median [min, max]")
    if args.split:
        return split(args.repeat)
    # A new (N, D) array per call costs the kernel's zeroing of 128 MiB
    # of fresh pages on both sides; the "out=" rows fill one array again
    # and again, as a caller that reuses its buffer does.
    buf = np.zeros((N, D))
    cpus = len(os.sched_getaffinity(0))
    hows = (("new array", {}), (f"new, {cpus} thr", {"workers": -1}),
            ("out=", {"out": buf}))
    for name, ours, theirs in CASES:
        calls = {"scipy": fresh(theirs)}
        for how, kw in hows:
            calls[how] = fresh(ours, **kw)
        t = timed(calls, args.repeat)
        t2 = t["scipy"]
        m2 = statistics.median(t2)
        for how, _ in hows:
            t1 = t[how]
            m1 = statistics.median(t1)
            print(f"{name:22s} {how:11s} qmcgi {m1:.4f} [{min(t1):.4f}, "
                  f"{max(t1):.4f}]  scipy {m2:.4f} [{min(t2):.4f}, "
                  f"{max(t2):.4f}]  qmcgi {N / m1 / 1e6:.1f} Mpts/s  "
                  f"speed-up {m2 / m1:.1f}x")


def minor_faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


def split(repeat):
    """Where the time of a new array goes (unscrambled Sobol', one
    thread): the kernel's part (one write per 4 KiB page of a new array,
    as NumPy allocates it and as qmcgi does), the library's fill alone
    (cache-resident, into one small array again and again; into a reused
    large one) and the whole calls, with the page faults of one call."""
    page = os.sysconf("SC_PAGE_SIZE") // 8
    small = np.empty((8192, D))  # 1 MiB
    big = np.zeros((N, D))

    def touch(alloc):
        return lambda: lambda: alloc((N, D))[:, 0][::page // D].fill(0.0)

    def cached():
        s = qmcgi.Sobol(D)
        return lambda: [s.random(8192, out=small) for _ in range(N // 8192)]

    calls = {
        "np.empty, a write per page": touch(np.empty),
        "qmcgi's array, a write per page": touch(_alloc.empty),
        "fill, 1 MiB at a time in cache": cached,
        "fill, reused array (out=)": fresh(lambda: qmcgi.Sobol(D), out=big),
        "np.empty + fill": lambda: (lambda s=qmcgi.Sobol(D): s.random(
            N, out=np.empty((N, D)))),
        "random(N), new array": fresh(lambda: qmcgi.Sobol(D)),
        "scipy random(N)": fresh(lambda: qmc.Sobol(D, scramble=False)),
        # SciPy's first call draws n - 1 points and puts the origin in
        # front (np.concatenate: a second array); later calls do not
        "scipy random(N), not the first": fresh(
            lambda: qmc.Sobol(D, scramble=False).fast_forward(1)),
    }
    t = timed(calls, repeat)
    for name, call in calls.items():
        timed_call = call()
        f0 = minor_faults()
        timed_call()
        faults = minor_faults() - f0
        print(f"{name:34s} {statistics.median(t[name]):.4f} "
              f"[{min(t[name]):.4f}, {max(t[name]):.4f}]  "
              f"{faults} page faults")


if __name__ == "__main__":
    main()

"""Low-discrepancy sequences (include/qmcgi/seq.h) as NumPy arrays.

The classes follow scipy.stats.qmc's names and shapes where the meanings
agree: Sobol(d, ...).random(n) is an (n, d) float64 array, fast_forward(k)
skips k points and reset() goes back to the start. Where they differ
(docs/python.md): scramble defaults to None (the textbook sequence, point
0 = the origin), Sobol' points come in Gray-code order, and points(first,
n) gives random access without moving the cursor.
"""

import ctypes
import os
import threading

import numpy as np

from . import _alloc, _args
from ._lib import OK, SeqOptions, byref, check, lib, new_struct

# qmc_seq_kind and qmc_scramble (seq.h): pinned values.
_KINDS = {"halton": 0, "hammersley": 1, "faure": 2, "sobol": 3,
          "drand48": 4, "eicg": 5}
_SCRAMBLES = {None: 0, "none": 0, "digit": 1, "owen": 2}
_MC_KINDS = ("drand48", "eicg")
# Fewer points than this per thread cost more in starting the thread
# (about 0.1 ms) than they save.
_MIN_POINTS_PER_THREAD = 1 << 15


def _cpu_count():
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _scramble_value(scramble):
    if scramble is not None and not isinstance(scramble, str):
        raise TypeError("scramble must be None, 'digit' or 'owen', "
                        f"not {type(scramble).__name__}")
    if scramble not in _SCRAMBLES:
        raise ValueError("scramble must be None, 'none', 'digit' or 'owen', "
                         f"not {scramble!r}")
    return _SCRAMBLES[scramble]


class _Sequence:
    """A qmc_seq handle: one cursor (random, fast_forward, reset) and
    const random access (points)."""

    _kind = None

    def __init__(self, d, scramble=None, seed=0, point_count=0):
        kind = _KINDS[self._kind]
        max_dims = lib.qmc_seq_max_dims(kind)
        self.d = _args.integer(d, "d", 1, max_dims)
        code = _scramble_value(scramble)
        if code and self._kind in _MC_KINDS:
            raise ValueError(f"{type(self).__name__} has no scrambling")
        self.scramble = None if code == 0 else scramble
        self.seed = _args.integer(seed, "seed")
        opt = new_struct(SeqOptions, lib.qmc_seq_options_default)
        opt.scramble = code
        opt.seed = self.seed
        opt.point_count = point_count
        # The C cursor serves one thread at a time (seq.h), and ctypes
        # lets other Python threads run during a call.
        self._lock = threading.Lock()
        self._h = ctypes.c_void_p()
        check(lib.qmc_seq_create(byref(self._h), kind, self.d, byref(opt)),
              f"{type(self).__name__}({self.d})")

    def __del__(self):
        h = getattr(self, "_h", None)
        if h:
            lib.qmc_seq_destroy(h)
            self._h = None

    def __repr__(self):
        return (f"qmcgi.{type(self).__name__}(d={self.d}, "
                f"scramble={self.scramble!r}, seed={self.seed})")

    @property
    def max_index(self):
        """The largest valid point index."""
        return lib.qmc_seq_max_index(self._h)

    @property
    def num_generated(self):
        """The cursor: index of the point random() returns next (SciPy's
        name)."""
        return lib.qmc_seq_tell(self._h)

    def _array(self, n, out):
        n = _args.integer(n, "n", 0, 2**63 - 1)
        if out is not None:
            # A caller's array to fill: reused arrays skip the kernel's
            # zeroing of fresh pages, most of the cost of a large call.
            if not isinstance(out, np.ndarray):
                raise TypeError("out must be a NumPy array")
            if (out.dtype != np.float64 or out.shape != (n, self.d)
                    or not out.flags.c_contiguous or not out.flags.writeable):
                raise ValueError(f"out must be a writeable C-contiguous "
                                 f"float64 array of shape ({n}, {self.d})")
            return out
        if n and n > (2**62) // (8 * self.d):
            raise ValueError(f"n = {n} points of {self.d} doubles do not fit "
                             "in memory")
        return _alloc.empty((n, self.d), np.float64)

    def _parts(self, n, workers):
        """How many threads fill n points: workers (SciPy's name: 1, or
        -1 for every CPU this process may run on), fewer when the blocks
        would be too small to pay for a thread."""
        workers = _args.integer(workers, "workers", -1, 2**16)
        if workers == 0:
            raise ValueError("workers must be -1 or at least 1, not 0")
        if workers == -1:
            workers = _cpu_count()
        return max(1, min(workers, n // _MIN_POINTS_PER_THREAD))

    def _fill(self, first, x, parts):
        """Points first .. first + len(x) - 1 into x by random access
        (qmc_seq_points, const on the handle), in `parts` blocks of
        consecutive points, one thread each; the status of the first
        block that failed, else QMC_OK."""
        n, row = x.shape[0], x.strides[0]
        cut = [n * k // parts for k in range(parts + 1)]
        status = [OK] * parts

        def block(k):
            status[k] = lib.qmc_seq_points(self._h, first + cut[k],
                                           cut[k + 1] - cut[k],
                                           x.ctypes.data + cut[k] * row)

        threads = [threading.Thread(target=block, args=(k,))
                   for k in range(1, parts)]
        for t in threads:
            t.start()
        try:
            block(0)  # this thread takes the first block
        finally:  # no thread left writing into x, even on an interrupt
            for t in threads:
                t.join()
        return next((st for st in status if st != OK), OK)

    def random(self, n=1, *, out=None, workers=1):
        """The next n points at the cursor, as an (n, d) float64 array
        (out, when given, is filled and returned); the cursor moves past
        them. workers > 1 (or -1: every CPU) fills blocks of the points
        from that many threads, with the same values."""
        x = self._array(n, out)
        n = x.shape[0]
        parts = self._parts(n, workers)
        with self._lock:
            i = lib.qmc_seq_tell(self._h)
            # threads only where the cursor then seeks to i + n: short of
            # the last point, which exhausts the cursor (seq.h)
            if parts > 1 and n <= self.max_index - i:
                st = self._fill(i, x, parts)
                if st == OK:
                    st = lib.qmc_seq_seek(self._h, i + n)
            else:
                st = lib.qmc_seq_next_n(self._h, n, x.ctypes.data)
        check(st, f"random({n})")
        return x

    def points(self, first, n, *, out=None, workers=1):
        """Points first .. first + n - 1 (random access, bit for bit the
        points random() gives there); the cursor does not move. out and
        workers as in random()."""
        first = _args.integer(first, "first")
        x = self._array(n, out)
        check(self._fill(first, x, self._parts(x.shape[0], workers)),
              f"points({first}, {x.shape[0]})")
        return x

    def fast_forward(self, n):
        """Skip the next n points (the cursor moves by n). Returns self."""
        n = _args.integer(n, "n")
        with self._lock:
            target = lib.qmc_seq_tell(self._h) + n
            if target > self.max_index:
                raise ValueError(f"fast_forward({n}) goes past the last "
                                 f"point, {self.max_index}")
            check(lib.qmc_seq_seek(self._h, target), f"fast_forward({n})")
        return self

    def reset(self):
        """Back to point 0. Returns self."""
        with self._lock:
            check(lib.qmc_seq_seek(self._h, 0), "reset()")
        return self


class Halton(_Sequence):
    """Halton's sequence: radical inverses in the first d primes; point 0
    is the origin. scramble None, 'digit' or 'owen'."""
    _kind = "halton"


class Faure(_Sequence):
    """Faure's (0, d)-sequence in the smallest prime base >= d."""
    _kind = "faure"


class Sobol(_Sequence):
    """Sobol' (Joe-Kuo new-joe-kuo-6.21201), in Gray-code order like SciPy;
    point 0 is the origin when not scrambled. 'digit' is a random digital
    shift, 'owen' Owen's nested scrambling (hash-based)."""
    _kind = "sobol"


class Drand48(_Sequence):
    """Monte Carlo baseline: glibc's drand48 stream seeded by seed."""
    _kind = "drand48"

    def __init__(self, d, seed=0):
        super().__init__(d, None, seed)


class EICG(_Sequence):
    """Monte Carlo baseline: an explicit inversive congruential generator
    per dimension, seeded by seed."""
    _kind = "eicg"

    def __init__(self, d, seed=0):
        super().__init__(d, None, seed)


class Hammersley(_Sequence):
    """The finite Hammersley set of n points: coordinate 0 is i/n, the
    others Halton's in bases 2, 3, 5, ..."""
    _kind = "hammersley"

    def __init__(self, d, n, scramble=None, seed=0):
        self.n = _args.integer(n, "n", 1, 2**53)
        super().__init__(d, scramble, seed, self.n)

    def __repr__(self):
        return (f"qmcgi.Hammersley(d={self.d}, n={self.n}, "
                f"scramble={self.scramble!r}, seed={self.seed})")


def discrepancy(x, method="l2star"):
    """The discrepancy of the points x (an (n, d) array in [0, 1]^d):
    'l2star' (Warnock's formula, any d) or 'star' (exact, d <= 2)."""
    fn = _args.choice(method, "method", {"l2star": lib.qmc_discrepancy_l2_star,
                                         "star": lib.qmc_discrepancy_star})
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(f"x must be a non-empty (n, d) array, not shape {a.shape}")
    if a.shape[1] > 2**32 - 1:
        raise ValueError("too many dimensions")
    out = ctypes.c_double()
    check(fn(a.ctypes.data, a.shape[0], a.shape[1], byref(out)),
          f"discrepancy({method!r})")
    return out.value

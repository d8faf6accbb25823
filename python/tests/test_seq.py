"""Sequences: bit for bit against qmcgi-seq (another process, the C
API's own printing), drand48 against glibc's, the discrepancy against
Warnock's formula in NumPy."""

import ctypes
import os

import numpy as np
import pytest

import qmcgi
from conftest import run


def seq_tool_points(tool, kind, d, n, start=0, scramble="none", seed=0):
    out = run([tool, "--kind", kind, "--dims", str(d), "--count", str(n),
               "--start", str(start), "--scramble", scramble,
               "--seed", str(seed)])
    # %.17g round-trips every double exactly.
    return np.array([[float(v) for v in line.split(",")]
                     for line in out.splitlines()])


def same_bits(a, b):
    return a.shape == b.shape and np.array_equal(a.view(np.uint64),
                                                 b.view(np.uint64))


@pytest.mark.parametrize("cls,kind,d", [(qmcgi.Sobol, "sobol", 16),
                                        (qmcgi.Sobol, "sobol", 3),
                                        (qmcgi.Halton, "halton", 16),
                                        (qmcgi.Halton, "halton", 5)])
def test_equal_to_qmcgi_seq(seq_tool, cls, kind, d):
    ref = seq_tool_points(seq_tool, kind, d, 600)
    s = cls(d)
    # the cursor in uneven chunks, and random access
    got = np.vstack([s.random(1), s.random(199), s.random(400)])
    assert same_bits(got, ref)
    assert same_bits(s.points(0, 600), ref)
    # from an offset: fast_forward and points(first, n)
    ref2 = seq_tool_points(seq_tool, kind, d, 100, start=12345)
    assert same_bits(cls(d).fast_forward(12345).random(100), ref2)
    assert same_bits(cls(d).points(12345, 100), ref2)


@pytest.mark.parametrize("scramble", ["digit", "owen"])
@pytest.mark.parametrize("cls,kind", [(qmcgi.Sobol, "sobol"),
                                      (qmcgi.Halton, "halton")])
def test_scrambled_equal_to_qmcgi_seq(seq_tool, cls, kind, scramble):
    ref = seq_tool_points(seq_tool, kind, 7, 256, scramble=scramble, seed=42)
    assert same_bits(cls(7, scramble=scramble, seed=42).random(256), ref)


def test_owen_reproducible_by_seed():
    a = qmcgi.Sobol(8, scramble="owen", seed=2024).random(1024)
    b = qmcgi.Sobol(8, scramble="owen", seed=2024).random(1024)
    c = qmcgi.Sobol(8, scramble="owen", seed=2025).random(1024)
    plain = qmcgi.Sobol(8).random(1024)
    assert same_bits(a, b)
    assert not np.array_equal(a, c)
    assert not np.array_equal(a, plain)
    # still a net: each of the 1024 intervals [i/1024, (i+1)/1024) of
    # every coordinate holds one point (Owen scrambling keeps that)
    for j in range(8):
        assert np.array_equal(np.sort(np.floor(a[:, j] * 1024)),
                              np.arange(1024))


def test_cursor_reset_and_num_generated():
    s = qmcgi.Faure(4, scramble="digit", seed=5)
    first = s.random(50)
    assert s.num_generated == 50
    s.reset()
    assert s.num_generated == 0
    assert same_bits(s.random(50), first)
    assert same_bits(s.points(10, 5), first[10:15])
    assert s.num_generated == 50  # points() leaves the cursor
    assert s.random(0).shape == (0, 4)
    # into the caller's array
    buf = np.full((5, 4), -1.0)
    assert s.reset().random(5, out=buf) is buf and same_bits(buf, first[:5])
    assert same_bits(s.points(20, 5, out=buf), first[20:25])
    with pytest.raises(ValueError):
        s.random(4, out=buf)
    with pytest.raises(ValueError):
        s.random(5, out=buf.astype(np.float32))
    with pytest.raises(ValueError):
        s.random(5, out=np.zeros((4, 5)).T)  # not C-contiguous
    with pytest.raises(TypeError):
        s.random(5, out=[[0.0] * 4] * 5)


def test_hammersley():
    h = qmcgi.Hammersley(3, 64)
    x = h.random(64)
    assert np.array_equal(x[:, 0], np.arange(64) / 64)
    assert same_bits(x[:, 1:], qmcgi.Halton(2).random(64))
    with pytest.raises(qmcgi.QmcValueError) as e:
        h.random(1)  # past the 64 points
    assert e.value.status == 3 and e.value.status_name == "QMC_ERR_RANGE"
    with pytest.raises(ValueError):
        h.points(60, 5)
    with pytest.raises(ValueError):
        qmcgi.Hammersley(2, 0)


def test_drand48_equals_glibc():
    libc = ctypes.CDLL(None)
    libc.drand48.restype = ctypes.c_double
    libc.srand48.argtypes = [ctypes.c_long]
    libc.srand48(77)
    ref = np.array([libc.drand48() for _ in range(3 * 100)]).reshape(100, 3)
    assert same_bits(qmcgi.Drand48(3, seed=77).random(100), ref)


def test_eicg_in_unit_cube_and_seeded():
    a = qmcgi.EICG(5, seed=1).random(1000)
    assert a.dtype == np.float64 and a.shape == (1000, 5)
    assert np.all((a >= 0) & (a < 1))
    assert same_bits(a, qmcgi.EICG(5, seed=1).random(1000))
    assert not np.array_equal(a, qmcgi.EICG(5, seed=2).random(1000))


def warnock_l2_star(x):
    n, d = x.shape
    t1 = 3.0 ** -d
    t2 = 2.0 ** (1 - d) / n * np.sum(np.prod(1 - x * x, axis=1))
    m = np.maximum(x[:, None, :], x[None, :, :])
    t3 = np.sum(np.prod(1 - m, axis=2)) / n ** 2
    return np.sqrt(t1 - t2 + t3)


def test_discrepancy():
    x = qmcgi.Halton(3).random(300)
    assert qmcgi.discrepancy(x) == pytest.approx(warnock_l2_star(x), rel=1e-12)
    # 1-d star discrepancy: 1/(2n) + max |x_(i) - (2i - 1)/(2n)|
    y = np.sort(np.random.default_rng(3).random(200))
    i = np.arange(1, 201)
    exact = 1 / 400 + np.max(np.abs(y - (2 * i - 1) / 400))
    assert qmcgi.discrepancy(y[:, None], "star") == pytest.approx(exact, rel=1e-12)


def test_discrepancy_equals_qmcgi_seq(seq_tool):
    out = run([seq_tool, "--kind", "sobol", "--dims", "2", "--count", "128",
               "--discrepancy", "star"])
    x = qmcgi.Sobol(2).random(128)
    assert qmcgi.discrepancy(x, "star") == float(out)


def test_bad_arguments():
    with pytest.raises(ValueError):
        qmcgi.Sobol(0)
    with pytest.raises(ValueError):
        qmcgi.Sobol(100000)
    with pytest.raises(TypeError):
        qmcgi.Sobol(2.5)
    with pytest.raises(TypeError):
        qmcgi.Sobol(2, scramble=True)
    with pytest.raises(ValueError):
        qmcgi.Sobol(2, scramble="lms")
    with pytest.raises(ValueError):
        qmcgi.Sobol(2, seed=-1)
    with pytest.raises(ValueError):
        qmcgi.Sobol(2, seed=2**64)
    with pytest.raises(TypeError):
        qmcgi.Drand48(2, scramble="owen")
    s = qmcgi.Sobol(2)
    with pytest.raises(TypeError):
        s.random("3")
    with pytest.raises(ValueError):
        s.random(-1)
    with pytest.raises(ValueError):
        s.random(2**62)  # refused before any allocation
    with pytest.raises(ValueError):
        qmcgi.Hammersley(2, 10).fast_forward(11)
    s.fast_forward(2**64 - 1)  # Sobol' takes any 64-bit index
    with pytest.raises(ValueError):
        s.fast_forward(1)
    with pytest.raises(ValueError):
        qmcgi.discrepancy(np.zeros(4))
    with pytest.raises(ValueError):
        qmcgi.discrepancy(np.zeros((4, 2)), "cd")
    # the library's own refusals, as exceptions with the status
    with pytest.raises(qmcgi.QmcValueError) as e:
        qmcgi.discrepancy(np.full((4, 2), 1.5))
    assert e.value.status == 1
    with pytest.raises(qmcgi.QmcError) as e:
        qmcgi.discrepancy(np.zeros((4, 3)), "star")
    assert e.value.status_name == "QMC_ERR_UNSUPPORTED"
    with pytest.raises(ValueError):
        qmcgi.discrepancy(np.array([[np.nan, 0.5]]))


def test_version():
    major, minor, patch = (int(v) for v in qmcgi.__version__.split("."))
    assert qmcgi._lib.lib.qmc_version() == major * 10000 + minor * 100 + patch


def test_one_cursor_many_threads():
    # random() from several threads: every point once, none twice (the
    # cursor is taken in turn)
    import threading
    s = qmcgi.Sobol(4)
    parts = []

    def work():
        for _ in range(50):
            parts.append(s.random(100))

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    got = np.vstack(parts)
    ref = qmcgi.Sobol(4).points(0, 20000)
    assert got.shape == ref.shape
    order = np.lexsort(got.T), np.lexsort(ref.T)
    assert same_bits(got[order[0]], ref[order[1]])


def test_workers_same_points(seq_tool):
    # blocks of points filled from several threads: the same bits as one
    # cursor, and as qmcgi-seq at the first block boundary
    n = 100000
    for cls, kw in [(qmcgi.Sobol, {}), (qmcgi.Sobol, {"scramble": "owen",
                                                      "seed": 9}),
                    (qmcgi.Halton, {"scramble": "digit", "seed": 9}),
                    (qmcgi.Drand48, {"seed": 9})]:
        ref = cls(3, **kw).random(n)
        s = cls(3, **kw)
        got = np.vstack([s.random(7, workers=2), s.random(n - 7, workers=3)])
        assert s.num_generated == n
        assert same_bits(got, ref)
        assert same_bits(cls(3, **kw).points(0, n, workers=-1), ref)
        assert same_bits(cls(3, **kw).random(n, workers=4, out=np.empty((n, 3))), ref)
    cut = n // 3  # where workers=3 starts its second block
    tool = seq_tool_points(seq_tool, "sobol", 3, 4, start=cut - 2)
    assert same_bits(qmcgi.Sobol(3).random(n, workers=3)[cut - 2:cut + 2], tool)
    # up to the last point of a finite set: the cursor is exhausted, as
    # with one thread
    h = qmcgi.Hammersley(2, n)
    assert same_bits(h.random(n, workers=2), qmcgi.Hammersley(2, n).random(n))
    with pytest.raises(qmcgi.QmcValueError):
        h.random(1)
    h = qmcgi.Hammersley(2, n + 1)
    h.random(n, workers=2)
    assert same_bits(h.random(1), qmcgi.Hammersley(2, n + 1).points(n, 1))
    s = qmcgi.Sobol(2)
    with pytest.raises(ValueError):
        s.random(10, workers=0)
    with pytest.raises(ValueError):
        s.random(10, workers=-2)
    with pytest.raises(TypeError):
        s.points(0, 10, workers=1.5)


def test_large_array_memory():
    # a large new array (on huge pages where the system has them) is a
    # plain writeable float64 array, and its memory goes when it does
    from qmcgi import _alloc
    n, d = 1 << 17, 16  # 16 MiB
    x = qmcgi.Sobol(d).random(n)
    assert x.dtype == np.float64 and x.shape == (n, d)
    assert x.flags.c_contiguous and x.flags.writeable
    if _alloc._HUGE:
        assert x.ctypes.data % _alloc._HUGE == 0
    assert same_bits(x[:1000], qmcgi.Sobol(d).points(0, 1000))
    del x

    def resident():
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

    before = resident()
    for _ in range(40):  # 640 MiB if each array stayed
        qmcgi.Sobol(d).random(n)
    assert resident() - before < 100 << 20

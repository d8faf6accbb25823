"""The photon map (include/qmcgi/photonmap.h) over NumPy arrays.

The C API answers one query per call; the methods here take many query
points and loop over them in Python, one C call each (two for ball()),
writing straight into the result arrays. Photon indices are the map's own
order (heap order once balanced), as in C: PhotonMap.positions[i] and the
other arrays are in that order.
"""

import ctypes
import math
import os

import numpy as np

from . import _args
from ._lib import (ErrorInfo, EstimateOptions, Photon,
                   PhotonmapOptions, byref, check, lib, new_struct)

_MODES = {"compact": 0, "full": 1}
_KERNELS = {"box": 0, "cone": 1, "epanechnikov": 2, "gaussian": 3}
_FLT_MAX = float(np.finfo(np.float32).max)
_COMPACT_FLAGS = 0xFF

# qmc_photon as a NumPy record: the same 40 bytes, so that an array of
# them is an array of qmc_photon.
PHOTON_DTYPE = np.dtype([("pos", "<f4", (3,)), ("dir", "<f4", (3,)),
                         ("power", "<f4", (3,)), ("flags", "<u4")])
assert PHOTON_DTYPE.itemsize == ctypes.sizeof(Photon)


def _vectors(a, name, n=None):
    """a as a C-contiguous (n, 3) float32 array of finite values."""
    try:
        # Values beyond float's range become inf, refused below.
        with np.errstate(over="ignore"):
            v = np.ascontiguousarray(a, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise TypeError(f"{name} must be an (n, 3) array of numbers: {e}") from None
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3), not {v.shape}")
    if n is not None and v.shape[0] != n:
        raise ValueError(f"{name} has {v.shape[0]} rows, expected {n}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite (no NaN, no Inf, "
                         "nothing beyond the float range)")
    return v


def _queries(q, name="q"):
    """(array (m, 3) float32, whether q was one point)."""
    try:
        with np.errstate(over="ignore"):
            a = np.asarray(q, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise TypeError(f"{name} must be a point or an (m, 3) array: {e}") from None
    single = a.ndim == 1
    return _vectors(a.reshape(1, -1) if single else a, name), single


def _radius(r, name):
    r = _args.real(r, name, lo=0.0, finite=False)
    if math.isinf(r):
        return math.inf  # the C API's "unbounded" (photonmap.h)
    return min(r, _FLT_MAX)


class PhotonMap:
    """A balanced photon map.

    PhotonMap(positions, directions, powers, flags=None, mode="compact"):
    photon i at positions[i] (n, 3), travelling along directions[i] (into
    the surface, not zero), with RGB power powers[i] >= 0 and flags[i]
    (uint32; a compact map keeps the low 8 bits only and refuses more).
    """

    def __init__(self, positions, directions, powers, flags=None,
                 mode="compact"):
        code = _args.choice(mode, "mode", _MODES)
        pos = _vectors(positions, "positions")
        n = pos.shape[0]
        dirs = _vectors(directions, "directions", n)
        pw = _vectors(powers, "powers", n)
        if np.any(~np.any(dirs != 0, axis=1)):
            raise ValueError("directions must not be zero")
        if np.any(pw < 0):
            raise ValueError("powers must be >= 0")
        if n > lib.qmc_photonmap_max_count():
            raise ValueError(f"{n} photons: more than a map holds")
        rec = np.zeros(n, dtype=PHOTON_DTYPE)
        rec["pos"], rec["dir"], rec["power"] = pos, dirs, pw
        if flags is not None:
            f = np.asarray(flags)
            if f.shape != (n,) or not np.issubdtype(f.dtype, np.integer):
                raise ValueError(f"flags must be {n} integers")
            limit = _COMPACT_FLAGS if code == 0 else 2**32 - 1
            if n and (f.min() < 0 or f.max() > limit):
                raise ValueError(f"flags must be in 0 .. {limit} in "
                                 f"{mode} mode")
            rec["flags"] = f
        opt = new_struct(PhotonmapOptions, lib.qmc_photonmap_options_default)
        opt.mode = code
        self._h = ctypes.c_void_p()
        check(lib.qmc_photonmap_create(byref(self._h), byref(opt)),
              "PhotonMap()")
        check(lib.qmc_photonmap_reserve(self._h, n), "PhotonMap()")
        store = lib.qmc_photonmap_store_photon
        base, size = rec.ctypes.data, PHOTON_DTYPE.itemsize
        for i in range(n):
            st = store(self._h, base + i * size)
            if st != 0:
                check(st, f"PhotonMap(): photon {i}")
        check(lib.qmc_photonmap_balance(self._h), "PhotonMap(): balance")
        self._decoded = None

    @classmethod
    def load(cls, path):
        """A map saved by save() (or by qmc_photonmap_save)."""
        self = cls.__new__(cls)
        self._h = ctypes.c_void_p()
        self._decoded = None
        err = ErrorInfo()
        check(lib.qmc_photonmap_load(byref(self._h), os.fsencode(path), None,
                                     byref(err)), "PhotonMap.load", err)
        if not lib.qmc_photonmap_is_balanced(self._h):
            # An unbalanced file is valid; the queries need the tree.
            check(lib.qmc_photonmap_balance(self._h), "PhotonMap.load")
        return self

    def save(self, path):
        """Write the map to path (the versioned, checksummed file of
        docs/photonmap.md)."""
        err = ErrorInfo()
        check(lib.qmc_photonmap_save(self._h, os.fsencode(path), byref(err)),
              "PhotonMap.save", err)

    def __del__(self):
        h = getattr(self, "_h", None)
        if h:
            lib.qmc_photonmap_destroy(h)
            self._h = None

    def __len__(self):
        return lib.qmc_photonmap_count(self._h)

    @property
    def mode(self):
        return "full" if lib.qmc_photonmap_get_mode(self._h) == 1 else "compact"

    def _photons(self):
        # Decoded once: a balanced map does not change.
        if self._decoded is None:
            n = len(self)
            rec = np.zeros(n, dtype=PHOTON_DTYPE)
            base, size = rec.ctypes.data, PHOTON_DTYPE.itemsize
            for i in range(n):
                check(lib.qmc_photonmap_get(self._h, i, base + i * size),
                      "PhotonMap.get")
            self._decoded = rec
        return self._decoded

    @property
    def positions(self):
        """(n, 3) float32, in the map's order (what the indices index)."""
        return self._photons()["pos"].copy()

    @property
    def directions(self):
        """(n, 3) float32 as decoded (a compact map's are quantised)."""
        return self._photons()["dir"].copy()

    @property
    def powers(self):
        """(n, 3) float32 as decoded (a compact map's are RGBE)."""
        return self._photons()["power"].copy()

    @property
    def flags(self):
        return self._photons()["flags"].copy()

    def knn(self, q, k, max_r=math.inf):
        """The k nearest photons to each query point among those within
        max_r: (indices int64, squared distances float32), each (m, k) for
        an (m, 3) q or (k,) for one point, in increasing distance, padded
        with -1 and inf where fewer than k were found."""
        qa, single = _queries(q)
        k = _args.integer(k, "k", 0, 2**62)
        r = _radius(max_r, "max_r")
        m = qa.shape[0]
        # The C search never finds more than the map holds: buffers of
        # that many, whatever k asks for.
        kk = min(k, len(self))
        ib = np.zeros((m, kk), dtype=np.uint32)
        db = np.zeros((m, kk), dtype=np.float32)
        found = np.zeros(m, dtype=np.int64)
        cnt = ctypes.c_size_t()
        fn, h = lib.qmc_photonmap_knn_index, self._h
        qp, ip, dp = qa.ctypes.data, ib.ctypes.data, db.ctypes.data
        for j in range(m):
            st = fn(h, qp + 12 * j, kk, r, ip + 4 * kk * j, dp + 4 * kk * j,
                    byref(cnt))
            if st != 0:
                check(st, "knn")
            found[j] = cnt.value
        idx = np.full((m, k), -1, dtype=np.int64)
        d2 = np.full((m, k), np.inf, dtype=np.float32)
        keep = np.arange(kk) < found[:, None]
        idx[:, :kk][keep] = ib[keep]
        d2[:, :kk][keep] = db[keep]
        return (idx[0], d2[0]) if single else (idx, d2)

    def ball(self, q, r):
        """The photons with squared distance <= r*r of each query point (a
        closed ball): (indices, squared distances), lists of m arrays (or
        two arrays for one point), each in increasing distance. r = inf
        gives every photon."""
        qa, single = _queries(q)
        r = _radius(r, "r")
        cnt = ctypes.c_size_t()
        found = ctypes.c_size_t()
        rng, knn, h = lib.qmc_photonmap_range, lib.qmc_photonmap_knn_index, self._h
        out_i, out_d = [], []
        qp = qa.ctypes.data
        for j in range(qa.shape[0]):
            # Count (no visitor, nothing decoded), then fetch that many
            # nearest within r: the same closed ball, sorted.
            check(rng(h, qp + 12 * j, r, None, None, byref(cnt)), "ball")
            ib = np.empty(cnt.value, dtype=np.uint32)
            db = np.empty(cnt.value, dtype=np.float32)
            check(knn(h, qp + 12 * j, cnt.value, r, ib.ctypes.data,
                      db.ctypes.data, byref(found)), "ball")
            out_i.append(ib[: found.value].astype(np.int64))
            out_d.append(db[: found.value])
        return (out_i[0], out_d[0]) if single else (out_i, out_d)

    def _estimate(self, x, n, wo, radius, k, kernel, cone_k, plane_tol,
                  flags_mask, flags_value):
        xa, single = _queries(x, "x")
        m = xa.shape[0]
        na, _ = _queries(n, "n")
        if na.shape[0] == 1 and m > 1:
            na = np.ascontiguousarray(np.broadcast_to(na, xa.shape))
        if na.shape != xa.shape:
            raise ValueError("n must be one normal or one per point of x")
        if wo is not None:
            wa, _ = _queries(wo, "wo")
            if wa.shape[0] == 1 and m > 1:
                wa = np.ascontiguousarray(np.broadcast_to(wa, xa.shape))
            if wa.shape != xa.shape:
                raise ValueError("wo must be one direction or one per point of x")
        opt = new_struct(EstimateOptions, lib.qmc_photon_estimate_options_default)
        opt.kernel = _args.choice(kernel, "kernel", _KERNELS)
        opt.radius = _args.real(radius, "radius", lo=0.0, hi=_FLT_MAX)
        if opt.radius <= 0:
            raise ValueError("radius must be > 0")
        opt.k = _args.integer(k, "k", 0, 2**32)
        scratch = np.zeros(max(opt.k, 1), dtype=PHOTON_DTYPE)
        scratch_d = np.zeros(max(opt.k, 1), dtype=np.float32)
        if opt.k:
            opt.scratch, opt.scratch_dist2 = scratch.ctypes.data, scratch_d.ctypes.data
        opt.cone_k = _args.real(cone_k, "cone_k", lo=1.0)
        opt.plane_tol = _args.real(plane_tol, "plane_tol", lo=0.0)
        opt.flags_mask = _args.integer(flags_mask, "flags_mask", 0, 2**32 - 1)
        opt.flags_value = _args.integer(flags_value, "flags_value", 0, 2**32 - 1)
        out = np.zeros((m, 3), dtype=np.float64)
        used = np.zeros(m, dtype=np.int64)
        cnt = ctypes.c_size_t()
        h, xp, np_, op = self._h, xa.ctypes.data, na.ctypes.data, out.ctypes.data
        for j in range(m):
            if wo is None:
                st = lib.qmc_photonmap_irradiance(h, xp + 12 * j, np_ + 12 * j,
                                                  byref(opt), op + 24 * j,
                                                  byref(cnt))
            else:
                st = lib.qmc_photonmap_radiance(h, xp + 12 * j, np_ + 12 * j,
                                                wa.ctypes.data + 12 * j,
                                                byref(opt), None, None,
                                                op + 24 * j, byref(cnt))
            if st != 0:
                check(st, "radiance_estimate" if wo is not None else
                      "irradiance_estimate")
            used[j] = cnt.value
        return (out[0], used[0]) if single else (out, used)

    def irradiance_estimate(self, x, n, radius=0.1, k=0, kernel="box",
                            cone_k=1.1, plane_tol=0.25, flags_mask=0,
                            flags_value=0):
        """Irradiance E (RGB, float64) at points x with normals n, and the
        number of photons used (qmc_photonmap_irradiance; photonmap.h gives
        the kernels and the filters)."""
        return self._estimate(x, n, None, radius, k, kernel, cone_k,
                              plane_tol, flags_mask, flags_value)

    def radiance_estimate(self, x, n, wo, radius=0.1, k=0, kernel="box",
                          cone_k=1.1, plane_tol=0.25, flags_mask=0,
                          flags_value=0):
        """Radiance leaving points x (normals n) towards wo off a white
        Lambertian surface (f_r = 1/pi, so L = E/pi), and the photons used
        (qmc_photonmap_radiance with the default BRDF). Scale by the
        albedo for a grey Lambertian surface."""
        return self._estimate(x, n, wo, radius, k, kernel, cone_k, plane_tol,
                              flags_mask, flags_value)

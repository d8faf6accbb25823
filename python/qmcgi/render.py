"""The renderer (include/qmcgi/gi.h): a scene in, an image array out."""

import ctypes
import os
import struct

import numpy as np

from . import _args
from ._lib import (Camera as _CCamera, ErrorInfo, GiOptions, GiReport,
                   ImageOptions, ImageReport, MeshOptions, QmcError,
                   RenderStats, SceneInfo, byref, check, lib, new_struct)
from .seq import _KINDS, _SCRAMBLES

_ERR_UNSUPPORTED = 6


def _u32(lo, hi=2**32 - 1):
    return lambda v, name: _args.integer(v, name, lo, hi)


def _u64(lo):
    return lambda v, name: _args.integer(v, name, lo)


def _real(lo):
    return lambda v, name: _args.real(v, name, lo=lo)


def _enum(table):
    return lambda v, name: _args.choice(v, name, table)


# The keyword options of render(): name -> (field of qmc_gi_options, check
# and conversion). The names are qmcgi-render's options where it has one
# (--paths, --spp, --direct, --gather, ...), the C field names otherwise.
# A new field of qmc_gi_options is one row here plus its line in
# _lib.GiOptions (in the C order).
GI_OPTIONS = {
    "sampler": ("sampler", _enum({k: v for k, v in _KINDS.items()
                                  if k != "hammersley"})),
    "scramble": ("scramble", _enum({k: v for k, v in _SCRAMBLES.items()
                                    if k is not None})),
    "seed": ("seed", _u64(0)),
    "termination": ("termination", _enum({"russian_roulette": 0,
                                          "fixed_depth": 1})),
    "max_depth": ("max_depth", _u32(1, 64)),
    "eps": ("eps", _real(0.0)),
    "dn": ("dn", _u64(1)),
    "T": ("T", _u32(1)),
    "paths": ("max_paths", _u64(1)),
    "threads": ("threads", _u32(0, 256)),
    "spp": ("samples_per_pixel", _u32(1, 4096)),
    "direct": ("direct_samples", _u32(1, 1024)),
    "indirect_rays": ("indirect_rays", _u32(1)),
    "max_indirect_rays": ("max_indirect_rays", _u32(1, 1 << 20)),
    "buffer_size": ("buffer_size", _u32(1)),
    "specular_depth": ("specular_depth", _u32(0)),
    "photon_radius": ("photon_radius", _real(0.0)),
    "scatter": ("scatter", _enum({"brdf": 0, "cosine": 1})),
    "indirect": ("indirect", _enum({"elements": 0, "photons": 1})),
    "gather": ("gather_photons", _u32(1, 4096)),
    "gather_radius": ("gather_radius", _real(0.0)),
    "photon_nearest": ("photon_nearest", _u32(0, 4096)),
    "lamps": ("lamps", _enum({"guided": 0, "power": 1})),
    "method": ("method", _enum({"solver": 0, "path": 1})),
    "target_error": ("target_error", _real(0.0)),
    "time": ("time_budget", _real(0.0)),
    "passes": ("max_passes", _u32(1, 65536)),
    "min_passes": ("min_passes", _u32(2, 65536)),
    "adaptive": ("adaptive_samples", lambda v, name: int(bool(v))),
    "reachable": ("reachable_area", lambda v, name: int(bool(v))),
    "surface_fraction": ("surface_fraction", _real(0.0)),
}

# The surface elements (qmc_scene_mesh_options), as qmcgi-render's
# --elements EDGE and --element-count N.
MESH_OPTIONS = {
    "elements": ("max_edge", _real(0.0)),
    "element_count": ("target_elements", _u64(0)),
}

# qmc_gi_report.effects bits (gi.h).
_EFFECTS = {"emission": 0x01, "direct": 0x02, "indirect": 0x04,
            "specular": 0x08, "caustics": 0x10, "photons": 0x20,
            "transmission": 0x40}
_GATHER = 0x80


class Scene:
    """A finished scene (qmc_scene), from load_scene()."""

    def __init__(self, handle, path):
        self._h = handle
        self.path = path

    def close(self):
        if getattr(self, "_h", None):
            lib.qmc_scene_destroy(self._h)
            self._h = None

    __del__ = close

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _handle(self):
        if not self._h:
            raise ValueError("the scene is closed")
        return self._h

    @property
    def info(self):
        """qmc_scene_info as a dict."""
        info = new_struct(SceneInfo)
        check(lib.qmc_scene_get_info(self._handle(), byref(info)), "Scene.info")
        out = {}
        for name, _ in SceneInfo._fields_[1:]:
            v = getattr(info, name)
            out[name] = list(v) if isinstance(v, ctypes.Array) else v
        return out


def load_scene(path):
    """Load an MGF scene. A malformed file raises QmcError with the
    file:line:column of the error."""
    h = ctypes.c_void_p()
    err = ErrorInfo()
    check(lib.qmc_scene_load_mgf(byref(h), os.fsencode(path), byref(err)),
          f"load_scene({path!r})", err)
    return Scene(h, os.fspath(path))


class Camera:
    """A pinhole camera with Radiance's view parameters (-vp -vd -vu -vh
    -vv). vp None: placed as qmcgi-render places a view given by -vd alone
    (inside the scene's bounds, a tenth of the way from the wall behind,
    looking along vd; qmcgi-render without any view flag chooses the whole
    view from the scene instead). vv 0: derived from vh and the image's
    aspect ratio."""

    def __init__(self, vp=None, vd=(0.0, 1.0, 0.0), vu=(0.0, 0.0, 1.0),
                 vh=45.0, vv=0.0):
        self.vp = None if vp is None else self._vec(vp, "vp")
        self.vd = self._vec(vd, "vd")
        self.vu = self._vec(vu, "vu")
        self.vh = _args.real(vh, "vh")
        self.vv = _args.real(vv, "vv")

    @staticmethod
    def _vec(v, name):
        a = np.asarray(v, dtype=np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be three finite numbers")
        return a

    def _c(self, scene):
        c = _CCamera()
        c.vd[:], c.vu[:], c.vh, c.vv = self.vd, self.vu, self.vh, self.vv
        if self.vp is not None:
            c.vp[:] = self.vp
        else:
            # qmcgi-render's placement along -vd (examples/render_cli.h).
            info = scene.info
            d = self.vd / (np.linalg.norm(self.vd) or 1.0)
            for k in range(3):
                lo, hi = info["bounds_min"][k], info["bounds_max"][k]
                c.vp[k] = 0.5 * (lo + hi) - d[k] * 0.4 * (hi - lo)
        return c


def _solution_hash(g):
    # FNV-1a over every element's radiance, both sides, as qmcgi-render's
    # report: equal hashes mean equal particle passes.
    info = new_struct(SceneInfo)
    check(lib.qmc_scene_get_info(lib.qmc_gi_scene(g), byref(info)), "render")
    h = 0xCBF29CE484222325
    rgb = (ctypes.c_double * 3)()
    for k in range(info.element_count):
        for side in (0, 1):
            if lib.qmc_gi_element_side_radiance(g, k, side, rgb) != 0:
                continue
            for b in struct.pack("=3d", *rgb):
                h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return f"{h:016x}"


def _report(g, rep, rs):
    effects = lib.qmc_gi_effects(g)
    return {
        "paths": rep.paths,
        "converged": bool(rep.converged),
        "solution_hash": _solution_hash(g),
        "effects": {k: bool(effects & v) for k, v in _EFFECTS.items()},
        "indirect": "photons" if effects & _GATHER else "elements",
        "elements": rep.elements,
        "element_max_edge": rep.element_max_edge,
        "delta": [rep.delta[i] for i in range(rep.delta_count)],
        "rays": rep.rays,
        "hits": rep.hits,
        "photons": rep.photons,
        "caustic_photons": rep.caustic_photons,
        "emitter_radiance": rep.emitter_radiance,
        "seconds": rep.seconds_paths + rep.seconds_reduce +
        rep.seconds_balance + rs.seconds_total,
        "seconds_by_phase": {"paths": rep.seconds_paths,
                             "reduce": rep.seconds_reduce,
                             "balance": rep.seconds_balance,
                             "render": rs.seconds_total,
                             "render_filter": rs.seconds_indirect_filter},
        "render_thread_seconds": {
            "camera": rs.thread_seconds_camera,
            "direct": rs.thread_seconds_direct,
            "indirect": rs.thread_seconds_indirect,
            "specular": rs.thread_seconds_specular,
            "caustics": rs.thread_seconds_caustics},
        "render_rays": rs.rays,
        "render_indirect_rays": rs.indirect_rays,
    }


_STOPS = {0: "running", 1: "target", 2: "time", 3: "passes", 4: "bias"}


def render(scene_or_path, width, height, camera=None, progressive=False,
           **options):
    """Render a scene (a Scene or an MGF path): (image, report).

    image: (height, width, 3) float32, linear radiance, row 0 at the top;
    report: a dict of what the particle pass and the render did (the
    fields of qmcgi-render --report). options: the keys of GI_OPTIONS and
    MESH_OPTIONS (docs/python.md), as qmcgi-render's options.
    progressive=False: one qmc_gi_render (qmcgi-render --single-pass);
    True: passes until target_error, time or passes stops them
    (qmc_gi_render_progressive, qmcgi-render's default), and the report
    adds passes, stop, estimated_rmse (with its parts estimated_noise and
    estimated_bias, NaN where not estimated), estimated_surface_error,
    surfaces and surface_face (None when no face counts), seconds and
    "error", the per-pixel
    standard error as an array like the image.
    """
    width = _args.integer(width, "width", 1, 16384)
    height = _args.integer(height, "height", 1, 16384)
    if camera is None:
        camera = Camera()
    elif isinstance(camera, dict):
        camera = Camera(**camera)
    elif not isinstance(camera, Camera):
        raise TypeError("camera must be a qmcgi.Camera, a dict or None")
    opt = new_struct(GiOptions, lib.qmc_gi_options_default)
    mesh = new_struct(MeshOptions, lib.qmc_scene_mesh_options_default)
    use_mesh = False
    for key, value in options.items():
        if key in GI_OPTIONS:
            field, conv = GI_OPTIONS[key]
            setattr(opt, field, conv(value, key))
        elif key in MESH_OPTIONS:
            field, conv = MESH_OPTIONS[key]
            setattr(mesh, field, conv(value, key))
            use_mesh = use_mesh or getattr(mesh, field) != 0
        else:
            raise TypeError(f"render() got an unknown option {key!r}")
    if mesh.max_edge and mesh.target_elements:
        raise ValueError("give elements or element_count, not both")
    if use_mesh:
        opt.mesh = ctypes.pointer(mesh)

    own = not isinstance(scene_or_path, Scene)
    scene = load_scene(scene_or_path) if own else scene_or_path
    g = ctypes.c_void_p()
    try:
        cam = camera._c(scene)
        st = lib.qmc_gi_create(byref(g), scene._handle(), byref(opt))
        if st == _ERR_UNSUPPORTED:
            raise QmcError(st, f"{scene.path}: the scene has no light source")
        check(st, "render: qmc_gi_create")
        rep = new_struct(GiReport)
        img = np.empty((height, width, 3), dtype=np.float32)
        if progressive:
            err = np.empty_like(img)
            ir = new_struct(ImageReport)
            check(lib.qmc_gi_render_progressive(g, byref(cam), width, height,
                                                img.ctypes.data,
                                                err.ctypes.data, byref(ir)),
                  "render: qmc_gi_render_progressive")
            check(lib.qmc_gi_report_get(g, byref(rep)), "render")
        else:
            check(lib.qmc_gi_simulate(g, byref(rep)),
                  "render: qmc_gi_simulate")
            check(lib.qmc_gi_render(g, byref(cam), width, height,
                                    img.ctypes.data), "render: qmc_gi_render")
        rs = new_struct(RenderStats)
        check(lib.qmc_gi_render_stats_get(g, byref(rs)), "render")
        out = _report(g, rep, rs)
        if progressive:
            out.update(passes=ir.passes, stop=_STOPS.get(ir.stop, "running"),
                       estimated_rmse=ir.estimated_rmse,
                       estimated_noise=ir.estimated_noise,
                       estimated_bias=ir.estimated_bias,
                       estimated_surface_error=ir.estimated_surface_error,
                       surfaces=ir.surfaces,
                       surface_face=(None if ir.surface_face == 0xFFFFFFFF
                                     else ir.surface_face),
                       seconds=ir.seconds,
                       mean_luminance=ir.mean_luminance, error=err)
        return img, out
    finally:
        lib.qmc_gi_destroy(g)
        if own:
            scene.close()


def read_hdr(path):
    """A Radiance .hdr picture as a (height, width, 3) float32 array
    (radiance: the file's EXPOSURE divided out)."""
    h = ctypes.c_void_p()
    err = ErrorInfo()
    opt = new_struct(ImageOptions, lib.qmc_image_options_default)
    check(lib.qmc_image_read_hdr(byref(h), os.fsencode(path), byref(opt),
                                 byref(err)), f"read_hdr({path!r})", err)
    try:
        w, hh = lib.qmc_image_width(h), lib.qmc_image_height(h)
        data = lib.qmc_image_data_const(h)
        return np.ctypeslib.as_array(data, shape=(hh, w, 3)).copy()
    finally:
        lib.qmc_image_destroy(h)

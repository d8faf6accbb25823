"""The shared library, its C types and its errors (ctypes).

Every struct here mirrors one of include/qmcgi/*.h field for field, up to
the last field this package uses. The library's options and report structs
start with struct_size and may grow at the end: a struct passed with the
size of the fields known here is accepted by a newer library (the missing
fields take their defaults), so a C struct that gains fields does not
break this package. tests/test_layout.py checks the offsets against the C
compiler's.
"""

import ctypes
import os

from . import _libpath

c_size_t = ctypes.c_size_t
c_uint64 = ctypes.c_uint64
c_uint32 = ctypes.c_uint32
c_int = ctypes.c_int
c_uint = ctypes.c_uint
c_double = ctypes.c_double
c_float = ctypes.c_float
c_void_p = ctypes.c_void_p
c_char_p = ctypes.c_char_p
POINTER = ctypes.POINTER
byref = ctypes.byref

# qmc_status (common.h): the pinned numeric values.
STATUS_NAMES = {
    0: "QMC_OK",
    1: "QMC_ERR_INVALID_ARG",
    2: "QMC_ERR_OUT_OF_MEMORY",
    3: "QMC_ERR_RANGE",
    4: "QMC_ERR_IO",
    5: "QMC_ERR_PARSE",
    6: "QMC_ERR_UNSUPPORTED",
    7: "QMC_ERR_STATE",
    8: "QMC_ERR_NUMERIC",
    9: "QMC_ERR_INTERNAL",
}
OK, ERR_INVALID_ARG, ERR_OUT_OF_MEMORY, ERR_RANGE, ERR_IO = 0, 1, 2, 3, 4


def _library_path():
    # QMCGI_LIBRARY lets a user point one copy of the package at another
    # build of the library; otherwise the path CMake wrote next to this
    # file (absolute in the build tree, relative to the package once
    # installed, so that a moved prefix keeps working).
    path = os.environ.get("QMCGI_LIBRARY") or _libpath.LIBRARY
    if not os.path.isabs(path):
        path = os.path.join(os.path.dirname(os.path.abspath(__file__)), path)
    return path


lib = ctypes.CDLL(_library_path())


class ErrorInfo(ctypes.Structure):
    _fields_ = [
        ("status", c_int),
        ("file", ctypes.c_char * 256),
        ("line", ctypes.c_ulong),
        ("column", ctypes.c_ulong),
        ("message", ctypes.c_char * 256),
    ]


class SeqOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", c_size_t),
        ("scramble", c_int),
        ("seed", c_uint64),
        ("point_count", c_uint64),
        ("allocator", c_void_p),
    ]


class Photon(ctypes.Structure):
    _fields_ = [
        ("pos", c_float * 3),
        ("dir", c_float * 3),
        ("power", c_float * 3),
        ("flags", c_uint32),
    ]


class PhotonmapOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", c_size_t),
        ("mode", c_int),
        ("initial_capacity", c_size_t),
        ("allocator", c_void_p),
    ]


class EstimateOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", c_size_t),
        ("kernel", c_int),
        ("radius", c_float),
        ("k", c_size_t),
        ("scratch", c_void_p),
        ("scratch_dist2", c_void_p),
        ("cone_k", c_double),
        ("plane_tol", c_double),
        ("flags_mask", c_uint32),
        ("flags_value", c_uint32),
    ]


class SceneInfo(ctypes.Structure):
    _fields_ = [
        ("struct_size", c_size_t),
        ("vertex_count", c_size_t),
        ("triangle_count", c_size_t),
        ("element_count", c_size_t),
        ("material_count", c_size_t),
        ("emitter_count", c_size_t),
        ("warning_count", c_size_t),
        ("total_area", c_double),
        ("emitted_flux", c_double),
        ("has_diffuse", c_int),
        ("has_specular", c_int),
        ("has_transmission", c_int),
        ("has_emitters", c_int),
        ("has_shading_normals", c_int),
        ("closed", c_int),
        ("bounds_min", c_float * 3),
        ("bounds_max", c_float * 3),
        ("element_area_min", c_double),
        ("element_area_max", c_double),
        ("face_count", c_size_t),
        ("mesh_max_edge", c_double),
        ("mesh_max_area", c_double),
    ]


class MeshOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", c_size_t),
        ("max_edge", c_double),
        ("max_area", c_double),
        ("relative_edge", c_double),
        ("target_elements", c_size_t),
        ("conforming", c_int),
        ("allocator", c_void_p),
    ]


class GiOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", c_size_t),
        ("sampler", c_int),
        ("scramble", c_int),
        ("seed", c_uint64),
        ("termination", c_int),
        ("max_depth", c_uint),
        ("eps", c_double),
        ("dn", c_uint64),
        ("T", c_uint),
        ("max_paths", c_uint64),
        ("threads", c_uint),
        ("samples_per_pixel", c_uint),
        ("direct_samples", c_uint),
        ("indirect_rays", c_uint),
        ("buffer_size", c_uint),
        ("specular_depth", c_uint),
        ("photon_radius", c_double),
        ("progress", c_void_p),
        ("progress_user", c_void_p),
        ("allocator", c_void_p),
        ("scatter", c_int),
        ("indirect", c_int),
        ("gather_photons", c_uint),
        ("gather_radius", c_double),
        ("mesh", POINTER(MeshOptions)),
        ("photon_nearest", c_uint),
        ("lamps", c_int),
        ("method", c_int),
        ("target_error", c_double),
        ("time_budget", c_double),
        ("max_passes", c_uint),
        ("min_passes", c_uint),
        ("adaptive_samples", c_int),
        ("max_indirect_rays", c_uint),
        ("reachable_area", c_int),
        ("surface_fraction", c_double),
    ]


class ImageReport(ctypes.Structure):
    _fields_ = [
        ("struct_size", c_size_t),
        ("passes", c_uint),
        ("stop", c_uint),
        ("estimated_rmse", c_double),
        ("mean_luminance", c_double),
        ("seconds", c_double),
        ("paths", c_uint64),
        ("rays", c_uint64),
        ("estimated_noise", c_double),
        ("estimated_bias", c_double),
        ("estimated_surface_error", c_double),
        ("surfaces", c_uint),
        ("surface_face", c_uint32),
    ]


class GiReport(ctypes.Structure):
    _fields_ = [
        ("struct_size", c_size_t),
        ("paths", c_uint64),
        ("converged", c_int),
        ("effects", c_uint),
        ("delta", POINTER(c_double)),
        ("delta_count", c_size_t),
        ("rays", c_uint64),
        ("hits", c_uint64),
        ("photons", c_uint64),
        ("caustic_photons", c_uint64),
        ("seconds_paths", c_double),
        ("seconds_reduce", c_double),
        ("seconds_balance", c_double),
        ("emitter_radiance", c_double),
        ("elements", c_size_t),
        ("element_max_edge", c_double),
    ]


class Camera(ctypes.Structure):
    _fields_ = [
        ("vp", c_double * 3),
        ("vd", c_double * 3),
        ("vu", c_double * 3),
        ("vh", c_double),
        ("vv", c_double),
    ]


class RenderStats(ctypes.Structure):
    _fields_ = [
        ("struct_size", c_size_t),
        ("seconds_total", c_double),
        ("seconds_indirect_filter", c_double),
        ("rays", c_uint64),
        ("indirect_rays", c_uint64),
        ("thread_seconds_camera", c_double),
        ("thread_seconds_direct", c_double),
        ("thread_seconds_indirect", c_double),
        ("thread_seconds_specular", c_double),
        ("thread_seconds_caustics", c_double),
    ]


class ImageOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", c_size_t),
        ("allocator", c_void_p),
        ("apply_exposure", c_int),
        ("max_pixels", c_uint64),
    ]


def _proto(name, restype, *argtypes):
    f = getattr(lib, name)
    f.restype = restype
    f.argtypes = list(argtypes)
    return f


vp = c_void_p
# common.h
_proto("qmc_status_string", c_char_p, c_int)
_proto("qmc_version_string", c_char_p)
_proto("qmc_version", c_uint)
_proto("qmc_error_format", c_size_t, POINTER(ErrorInfo), c_char_p, c_size_t)
# seq.h
_proto("qmc_seq_options_default", None, POINTER(SeqOptions))
_proto("qmc_seq_create", c_int, POINTER(vp), c_int, c_uint, POINTER(SeqOptions))
_proto("qmc_seq_destroy", None, vp)
_proto("qmc_seq_max_dims", c_uint, c_int)
_proto("qmc_seq_max_index", c_uint64, vp)
_proto("qmc_seq_points", c_int, vp, c_uint64, c_size_t, vp)
_proto("qmc_seq_next_n", c_int, vp, c_size_t, vp)
_proto("qmc_seq_seek", c_int, vp, c_uint64)
_proto("qmc_seq_tell", c_uint64, vp)
_proto("qmc_discrepancy_l2_star", c_int, vp, c_size_t, c_uint, POINTER(c_double))
_proto("qmc_discrepancy_star", c_int, vp, c_size_t, c_uint, POINTER(c_double))
# photonmap.h
_proto("qmc_photonmap_options_default", None, POINTER(PhotonmapOptions))
_proto("qmc_photonmap_create", c_int, POINTER(vp), POINTER(PhotonmapOptions))
_proto("qmc_photonmap_destroy", None, vp)
_proto("qmc_photonmap_max_count", c_size_t)
_proto("qmc_photonmap_reserve", c_int, vp, c_size_t)
_proto("qmc_photonmap_store_photon", c_int, vp, vp)
_proto("qmc_photonmap_balance", c_int, vp)
_proto("qmc_photonmap_count", c_size_t, vp)
_proto("qmc_photonmap_is_balanced", c_int, vp)
_proto("qmc_photonmap_get_mode", c_int, vp)
_proto("qmc_photonmap_get", c_int, vp, c_size_t, vp)
_proto("qmc_photonmap_range", c_int, vp, vp, c_float, vp, vp, POINTER(c_size_t))
_proto("qmc_photonmap_knn_index", c_int, vp, vp, c_size_t, c_float, vp, vp,
       POINTER(c_size_t))
_proto("qmc_photon_estimate_options_default", None, POINTER(EstimateOptions))
_proto("qmc_photonmap_irradiance", c_int, vp, vp, vp, POINTER(EstimateOptions),
       vp, POINTER(c_size_t))
_proto("qmc_photonmap_radiance", c_int, vp, vp, vp, vp, POINTER(EstimateOptions),
       vp, vp, vp, POINTER(c_size_t))
_proto("qmc_photonmap_save", c_int, vp, c_char_p, POINTER(ErrorInfo))
_proto("qmc_photonmap_load", c_int, POINTER(vp), c_char_p,
       POINTER(PhotonmapOptions), POINTER(ErrorInfo))
# scene.h
_proto("qmc_scene_load_mgf", c_int, POINTER(vp), c_char_p, POINTER(ErrorInfo))
_proto("qmc_scene_destroy", None, vp)
_proto("qmc_scene_get_info", c_int, vp, POINTER(SceneInfo))
_proto("qmc_scene_mesh_options_default", None, POINTER(MeshOptions))
# gi.h
_proto("qmc_gi_options_default", None, POINTER(GiOptions))
_proto("qmc_gi_create", c_int, POINTER(vp), vp, POINTER(GiOptions))
_proto("qmc_gi_destroy", None, vp)
_proto("qmc_gi_simulate", c_int, vp, POINTER(GiReport))
_proto("qmc_gi_effects", c_uint, vp)
_proto("qmc_gi_scene", vp, vp)
_proto("qmc_gi_element_side_radiance", c_int, vp, c_size_t, c_int,
       POINTER(c_double))
_proto("qmc_camera_default", None, POINTER(Camera))
_proto("qmc_gi_render", c_int, vp, POINTER(Camera), c_uint32, c_uint32, vp)
_proto("qmc_gi_render_stats_get", c_int, vp, POINTER(RenderStats))
_proto("qmc_gi_render_progressive", c_int, vp, POINTER(Camera), c_uint32,
       c_uint32, vp, vp, POINTER(ImageReport))
_proto("qmc_gi_report_get", c_int, vp, POINTER(GiReport))
# image.h
_proto("qmc_image_options_default", None, POINTER(ImageOptions))
_proto("qmc_image_read_hdr", c_int, POINTER(vp), c_char_p, POINTER(ImageOptions),
       POINTER(ErrorInfo))
_proto("qmc_image_destroy", None, vp)
_proto("qmc_image_width", c_uint32, vp)
_proto("qmc_image_height", c_uint32, vp)
_proto("qmc_image_data_const", POINTER(c_float), vp)
_proto("qmc_image_exposure", c_double, vp)


class QmcError(Exception):
    """A libqmcgi call failed.

    status: the qmc_status number; status_name: its C name ("QMC_ERR_IO");
    file, line, column: where in a file, when the call said (else "", 0);
    message: the library's text. str() is "file:line:column: message".
    """

    def __init__(self, status, text, file="", line=0, column=0, message=""):
        super().__init__(text)
        self.status = status
        self.status_name = STATUS_NAMES.get(status, "unknown status")
        self.file = file
        self.line = line
        self.column = column
        self.message = message or text


class QmcValueError(QmcError, ValueError):
    """A QmcError for an argument the library refused (QMC_ERR_INVALID_ARG,
    QMC_ERR_RANGE): also a ValueError."""


def status_string(status):
    return lib.qmc_status_string(status).decode()


def fail(status, what, err=None):
    """Raise the exception for a failed call `what`; err an ErrorInfo."""
    cls = QmcValueError if status in (ERR_INVALID_ARG, ERR_RANGE) else QmcError
    if status == ERR_OUT_OF_MEMORY:
        raise MemoryError(f"{what}: {status_string(status)}")
    if err is not None and (err.file or err.message):
        buf = ctypes.create_string_buffer(1024)
        lib.qmc_error_format(byref(err), buf, len(buf))
        text = buf.value.decode(errors="replace")
        raise cls(status, text, err.file.decode(errors="replace"), err.line,
                  err.column, err.message.decode(errors="replace"))
    raise cls(status, f"{what}: {status_string(status)}")


def check(status, what, err=None):
    if status != OK:
        fail(status, what, err)


def new_struct(cls, default_fn=None):
    """A struct filled by its qmc_X_default(), or zeroed, with struct_size."""
    if default_fn is None:
        s = cls()
    else:
        # A newer library's struct may be larger than ours and its
        # _default() writes all of it: give it room, keep what we know.
        room = ctypes.create_string_buffer(ctypes.sizeof(cls) + 4096)
        default_fn(ctypes.cast(room, POINTER(cls)))
        s = cls.from_buffer_copy(room.raw[: ctypes.sizeof(cls)])
    # Tell the library the size of the fields we know (module docstring).
    s.struct_size = ctypes.sizeof(cls)
    return s

"""qmcgi: libqmcgi from Python (docs/python.md).

The quasi-Monte Carlo sequences as NumPy arrays, the photon map over NumPy
arrays and the global illumination renderer, over the same C library
(ctypes: nothing to compile).
"""

from ._lib import QmcError, QmcValueError, lib as _clib
from .seq import (EICG, Drand48, Faure, Halton, Hammersley, Sobol,
                  discrepancy)
from .photonmap import PhotonMap
from .render import Camera, Scene, load_scene, read_hdr, render

# The version of the library this package runs on (qmc_version_string()).
__version__ = _clib.qmc_version_string().decode()

__all__ = ["QmcError", "QmcValueError", "Sobol", "Halton", "Hammersley",
           "Faure", "Drand48", "EICG", "discrepancy", "PhotonMap", "Camera",
           "Scene", "load_scene", "read_hdr", "render", "__version__"]

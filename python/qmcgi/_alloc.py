"""Large result arrays on transparent huge pages.

A new array of many megabytes is mostly the kernel's work: every page is
faulted in and zeroed on its first write. NumPy's own allocation (malloc,
so an mmap of the size plus malloc's header) asks for huge pages too, but
its start and end are not on a huge page boundary, and the up to 2 MiB
before the first boundary and after the last stay 4 KiB pages, 512 of
them, each a separate fault; on a virtual machine such a fault costs
several microseconds, so for 2^20 x 16 doubles these few pages cost as
much as the generation itself (docs/python.md, Benchmark).

empty() maps the array itself, anonymous and private, on a huge page
boundary with madvise(MADV_HUGEPAGE), so that every page is a huge page.
The array is a NumPy view of the mapping and keeps it alive (its base);
the mapping is unmapped when the last array over it is freed. Nothing is
kept between calls. Where there are no transparent huge pages (another
system, or the kernel's setting "never"), and for small arrays, it is
np.empty.
"""

import math
import mmap

import numpy as np


def _huge_page_size():
    try:
        with open("/sys/kernel/mm/transparent_hugepage/enabled") as f:
            if "[never]" in f.read():
                return 0
        with open("/sys/kernel/mm/transparent_hugepage/hpage_pmd_size") as f:
            return int(f.read())
    except (OSError, ValueError):
        return 0


_HUGE = _huge_page_size() if hasattr(mmap, "MADV_HUGEPAGE") else 0
# Below a few huge pages malloc's memory is often reused without faults,
# and the boundary slack would be a large share of the array.
_MIN_BYTES = 8 * _HUGE


def empty(shape, dtype=np.float64):
    """An uninitialised C-contiguous array, like np.empty(shape, dtype),
    on huge pages when it is large and the system has them."""
    dtype = np.dtype(dtype)
    nbytes = math.prod(shape) * dtype.itemsize
    if not _HUGE or nbytes < _MIN_BYTES:
        return np.empty(shape, dtype)
    # One huge page more than needed, so that a boundary falls inside the
    # first; the pages never written are never faulted in.
    size = (nbytes + 2 * _HUGE - 1) // _HUGE * _HUGE
    try:
        m = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    except OSError:
        return np.empty(shape, dtype)  # raises MemoryError if it must
    try:
        m.madvise(mmap.MADV_HUGEPAGE)
    except OSError:
        m.close()
        return np.empty(shape, dtype)
    raw = np.frombuffer(m, dtype=np.uint8)
    start = -raw.ctypes.data % _HUGE
    return raw[start:start + nbytes].view(dtype).reshape(shape)

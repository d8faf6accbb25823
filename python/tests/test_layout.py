"""The ctypes structs of qmcgi._lib against the C compiler's layout
(qmcgi_py_layout prints offsetof and sizeof)."""

import ctypes

import qmcgi._lib as L
from conftest import run


def test_struct_layout(layout_tool):
    c_size, c_offset = {}, {}
    for line in run([layout_tool]).splitlines():
        struct, field, value = line.split()
        if field == "sizeof":
            c_size[struct] = int(value)
        else:
            c_offset[(struct, field)] = int(value)
    assert len(c_size) == 13
    for struct in c_size:
        cls = getattr(L, struct)
        names = [f[0] for f in cls._fields_]
        # every field the package knows, in the C order, at the C offset
        assert names == [f for (s, f) in c_offset if s == struct], struct
        for name in names:
            assert getattr(cls, name).offset == c_offset[(struct, name)], \
                f"{struct}.{name}"
        # a newer header may have appended fields; it never has fewer
        assert ctypes.sizeof(cls) <= c_size[struct], struct

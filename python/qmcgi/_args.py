"""Checks of Python arguments, so that a bad one raises TypeError or
ValueError here instead of reaching the library as a wrapped-around
number."""

import numbers
import operator

U64_MAX = 2**64 - 1


def integer(value, name, lo=0, hi=U64_MAX):
    """value as a Python int in [lo, hi]; bools are refused (True is not a
    count)."""
    try:
        if isinstance(value, bool):
            raise TypeError
        value = operator.index(value)  # int and NumPy integers, not floats
    except TypeError:
        raise TypeError(f"{name} must be an integer, "
                        f"not {type(value).__name__}") from None
    value = int(value)
    if value < lo or value > hi:
        raise ValueError(f"{name} must be in {lo} .. {hi}, not {value}")
    return value


def real(value, name, lo=None, hi=None, finite=True):
    """value as a float, checked against lo/hi (inclusive)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, "
                        f"not {type(value).__name__}")
    value = float(value)
    if value != value or (finite and value in (float("inf"), float("-inf"))):
        raise ValueError(f"{name} must be finite, not {value}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ValueError(f"{name} must be in [{lo}, {hi}], not {value}")
    return value


def choice(value, name, table):
    """The value of table[value] for a string key."""
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a string, not {type(value).__name__}")
    try:
        return table[value]
    except KeyError:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, table))}, "
                         f"not {value!r}") from None

"""One formula, two speeds: the array namespace for a formula's inputs.

The per-frame handler evaluates the exposure and overcast formulas for ONE sun and moon every
frame, where numpy's per-call overhead (~1 us per ufunc on a 0-d array) dominates; tests, plots and
the fits call the same functions on arrays. ``xp(*values)`` returns ``numpy`` when any input is an
array (or a list) and otherwise a namespace of the same names built on ``math``, so a function
written against ``xp`` runs in plain Python floats for scalars and vectorised for arrays, without
two copies of its formula. Only the names below exist in the scalar namespace; Python floats
underflow to 0.0 where numpy would, and overflow raises OverflowError instead of returning inf
(no formula here gets near it).
"""
import math
from numbers import Real

import numpy as np

__all__ = ["xp", "SCALAR"]


class _ScalarMath:
    """The subset of numpy's names that the core formulas use, on Python floats."""
    pi = math.pi
    sin, cos, tan, arccos, arcsin = math.sin, math.cos, math.tan, math.acos, math.asin
    exp, log, log2, log10 = math.exp, math.log, math.log2, math.log10
    radians, degrees, sqrt = math.radians, math.degrees, math.sqrt

    @staticmethod
    def asarray(x, dtype=float):
        return float(x)

    @staticmethod
    def exp2(x):
        return 2.0 ** x

    @staticmethod
    def abs(x):
        return x if x >= 0.0 else -x

    @staticmethod
    def maximum(a, b):
        return a if a >= b else b

    @staticmethod
    def minimum(a, b):
        return a if a <= b else b

    @staticmethod
    def clip(x, lo, hi):
        return lo if x < lo else hi if x > hi else x

    @staticmethod
    def where(condition, a, b):
        return a if condition else b


SCALAR = _ScalarMath()


def xp(*values):
    """``SCALAR`` when every value is a real scalar (int, float, numpy scalar), else ``numpy``."""
    for v in values:
        if not isinstance(v, (float, int)) and not isinstance(v, Real):
            return np
    return SCALAR

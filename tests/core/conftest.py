"""tests/core: pure-numpy tests. The repo root goes on sys.path so ``import core`` works without Blender."""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


def hemisphere(n=160):
    """Cosine-weighted midpoint directions of the upper hemisphere (n x n): E = pi * mean(L)."""
    import numpy as np
    u = (np.arange(n) + 0.5) / n
    c, p = np.meshgrid(np.sqrt(u), 2 * np.pi * u, indexing="ij")
    s = np.sqrt(1 - c * c)
    return np.stack([s * np.cos(p), s * np.sin(p), c], -1).reshape(-1, 3)

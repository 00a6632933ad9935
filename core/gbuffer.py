"""G-buffer encodings, in numpy: the twin of shaders_glsl/gbuffer_lib.glsl.

Normals are stored octahedrally (Cigolle, Donow, Evangelakos, Mara, McGuire, Meyer 2014, "A
Survey of Efficient Representations for Independent Unit Vectors", JCGT 3(2)): two numbers in
[-1, 1], stored in RGBA16F (the error stays below 1e-3 rad).
"""
import numpy as np


def _sign(v):
    return np.where(v >= 0.0, 1.0, -1.0)


def encode_normal(n):
    """(..., 3) unit vectors -> (..., 2) octahedral coordinates."""
    n = np.asarray(n, np.float64)
    n = n / np.sum(np.abs(n), axis=-1, keepdims=True)
    xy = n[..., :2]
    wrapped = (1.0 - np.abs(xy[..., ::-1])) * _sign(xy)
    return np.where(n[..., 2:3] >= 0.0, xy, wrapped)


def decode_normal(e):
    """(..., 2) octahedral coordinates -> (..., 3) unit vectors."""
    e = np.asarray(e, np.float64)
    n = np.concatenate([e, 1.0 - np.abs(e[..., :1]) - np.abs(e[..., 1:2])], axis=-1)
    t = np.maximum(-n[..., 2:3], 0.0)
    n[..., :2] += np.where(n[..., :2] >= 0.0, -t, t)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)

"""OpenGL projection matrices for the engine's core tests (clusters, cascades, TAA): column
vectors, camera looking down -Z, NDC z in [-1, 1]."""
import math

import numpy as np


def perspective(fov_y, aspect, near, far, shift_x=0.0, shift_y=0.0):
    t = 1.0 / math.tan(fov_y / 2.0)
    p = np.zeros((4, 4))
    p[0, 0], p[1, 1] = t / aspect, t
    p[0, 2], p[1, 2] = shift_x, shift_y
    p[2, 2], p[2, 3] = -(far + near) / (far - near), -2.0 * far * near / (far - near)
    p[3, 2] = -1.0
    return p


def orthographic(half_w, half_h, near, far):
    p = np.eye(4)
    p[0, 0], p[1, 1] = 1.0 / half_w, 1.0 / half_h
    p[2, 2], p[2, 3] = -2.0 / (far - near), -(far + near) / (far - near)
    return p

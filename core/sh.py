"""Real spherical harmonics up to l = 2 (9 coefficients) for the light probes.

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016) stores the diffuse sky light of a scene
as order-3 SH (bands l = 0, 1, 2) in an irradiance volume of probes, and each probe carries a PRT
sky-occlusion *transfer matrix* that turns the (time-of-day dependent) sky radiance SH into the
probe's occluded radiance SH. This module is the maths for that: basis, projection, evaluation,
exact rotation, the cosine-lobe convolution to irradiance (Ramamoorthi & Hanrahan 2001), transfer
application, windowing against ringing and a sphere quadrature. Pure numpy, float64, vectorised.

Convention
----------
Frame: Blender's world frame, z up. A unit direction is (x, y, z) = (sin t cos p, sin t sin p, cos t)
with t the polar angle from +z and p the azimuth from +x towards +y.

Basis: real and orthonormal over the unit sphere, integral of Y_i Y_j dw = delta_ij. Index
i = l (l + 1) + m for l = 0..2, m = -l..l::

    i  (l, m)   Y_i
    0  (0,  0)  c0                c0 = 1 / (2 sqrt(pi))    = 0.282095
    1  (1, -1)  c1 y              c1 = sqrt(3 / (4 pi))    = 0.488603
    2  (1,  0)  c1 z
    3  (1,  1)  c1 x
    4  (2, -2)  c2 x y            c2 = sqrt(15 / (4 pi))   = 1.092548
    5  (2, -1)  c2 y z
    6  (2,  0)  c3 (3 z^2 - 1)    c3 = sqrt(5 / (16 pi))   = 0.315392
    7  (2,  1)  c2 x z
    8  (2,  2)  c4 (x^2 - y^2)    c4 = sqrt(15 / (16 pi))  = 0.546274

Sign convention: NO Condon-Shortley phase. Every entry above is the positive polynomial as written;
equivalently Y_lm = sqrt(2) K_lm P_l^m(cos t) cos(m p) for m > 0, sqrt(2) K_l|m| P_l^|m|(cos t)
sin(|m| p) for m < 0 and K_l0 P_l(cos t) for m = 0, with K_lm = sqrt((2l+1)/(4 pi) (l-m)!/(l+m)!)
and the associated Legendre functions P_l^m taken WITHOUT the (-1)^m factor (P_1^1 = +sin t).
This is the ordering and normalisation of Sloan's "Stupid Spherical Harmonics (SH) Tricks" (2008)
and the signs of Ramamoorthi & Hanrahan's irradiance-map paper (2001). Beware: Sloan's tables and the
D3DX / DirectXMath SH code keep the Condon-Shortley phase and so carry a minus sign on Y1, Y3, Y5
and Y7 (the odd-m entries); coefficients exchanged with such code must have those four negated.

Coefficients: a function f is stored as c with f(d) ~= sum_i c_i Y_i(d). Coefficient arrays have the
coefficient axis FIRST: (9,) for one scalar function, (9, C) for C channels (e.g. RGB).
"""

import math

import numpy as np

__all__ = [
    "SH9_C0", "SH9_C1", "SH9_C2", "SH9_C3", "SH9_C4", "SH9_BAND",
    "sh9_basis", "sh9_project", "sh9_evaluate", "sh9_rotation_matrix", "sh9_rotate",
    "sh9_cosine_lobe", "sh9_irradiance_coeffs", "sh9_irradiance", "sh9_transfer_apply",
    "sh9_window_factors", "sh9_window", "sh9_from_constant", "sh9_sphere_quadrature",
]

SH9_C0 = 0.5 / math.sqrt(math.pi)                 # 0.282095
SH9_C1 = math.sqrt(3.0 / (4.0 * math.pi))         # 0.488603
SH9_C2 = math.sqrt(15.0 / (4.0 * math.pi))        # 1.092548
SH9_C3 = math.sqrt(5.0 / (16.0 * math.pi))        # 0.315392
SH9_C4 = math.sqrt(15.0 / (16.0 * math.pi))       # 0.546274

SH9_BAND = np.array([0, 1, 1, 1, 2, 2, 2, 2, 2])  # band l of each coefficient index
SH9_BAND.setflags(write=False)

_ORTHOGONALITY_TOL = 1e-5      # max |R^T R - I| accepted by sh9_rotation_matrix (float32 input is fine)
_BAND1_XYZ = (1, 2, 0)         # coefficients 1, 2, 3 hold the x, y, z components in the order (y, z, x)


def _band_scale(coeffs, factors):
    """coeffs (9, ...) times per-coefficient factors (9,) broadcast along the trailing axes."""
    c = np.asarray(coeffs, dtype=np.float64)
    if c.ndim == 0 or c.shape[0] != 9:
        raise ValueError(f"SH9 coefficients need 9 entries on axis 0, got shape {c.shape}")
    return c * np.asarray(factors, dtype=np.float64).reshape((9,) + (1,) * (c.ndim - 1))


def sh9_basis(directions):
    """The nine basis functions at ``directions``.

    directions: (..., 3) array-like, normalised here (any non-zero length). A zero vector gives NaN.
    Returns (..., 9) float64, index i = l (l + 1) + m (see the module docstring).
    """
    d = np.asarray(directions, dtype=np.float64)
    if d.shape[-1:] != (3,):
        raise ValueError(f"directions need a last axis of 3, got shape {d.shape}")
    with np.errstate(invalid="ignore", divide="ignore"):
        d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    out = np.empty(d.shape[:-1] + (9,), dtype=np.float64)
    out[..., 0] = SH9_C0
    out[..., 1] = SH9_C1 * y
    out[..., 2] = SH9_C1 * z
    out[..., 3] = SH9_C1 * x
    out[..., 4] = SH9_C2 * x * y
    out[..., 5] = SH9_C2 * y * z
    out[..., 6] = SH9_C3 * (3.0 * z * z - 1.0)
    out[..., 7] = SH9_C2 * x * z
    out[..., 8] = SH9_C4 * (x * x - y * y)
    return out


def sh9_project(directions, values, weights):
    """Project sampled values onto the basis: c = sum_k weights_k Y(d_k) values_k.

    directions: (N, 3) (or any (..., 3); the sample axes are flattened). values: (N,) -> returns (9,),
    or (N, C) -> returns (9, C). weights: (N,) (or a scalar, broadcast) = the SOLID ANGLE each sample
    stands for, in steradians: they sum to 4 pi when the samples cover the whole sphere (a cubemap's
    texel solid angles, or sh9_sphere_quadrature's weights). With samples restricted to part of the
    sphere the function is taken as zero elsewhere.
    """
    Y = sh9_basis(directions)
    lead = Y.shape[:-1]
    Y = Y.reshape(-1, 9)
    w = np.broadcast_to(np.asarray(weights, dtype=np.float64), lead).reshape(-1)
    v = np.asarray(values, dtype=np.float64)
    if v.shape == lead:
        v = v.reshape(-1)
    elif v.shape[:-1] == lead:
        v = v.reshape(-1, v.shape[-1])
    else:
        raise ValueError(f"values of shape {v.shape} do not match directions of shape {lead + (3,)}")
    return (Y * w[:, None]).T @ v


def sh9_evaluate(coeffs, directions):
    """Reconstruct f(d) = sum_i c_i Y_i(d).

    coeffs (9,) -> returns (...,); (9, C) -> (..., C) (any trailing axes of coeffs are kept after the
    direction axes). directions (..., 3), normalised here.
    """
    c = np.asarray(coeffs, dtype=np.float64)
    if c.ndim == 0 or c.shape[0] != 9:
        raise ValueError(f"SH9 coefficients need 9 entries on axis 0, got shape {c.shape}")
    return np.tensordot(sh9_basis(directions), c, axes=([-1], [0]))


def _band2_from_quadratic(Q):
    """Band-2 coefficients (..., 5) of d^T Q d on the unit sphere (Q (..., 3, 3) symmetric)."""
    return np.stack([
        2.0 * Q[..., 0, 1] / SH9_C2,
        2.0 * Q[..., 1, 2] / SH9_C2,
        (2.0 * Q[..., 2, 2] - Q[..., 0, 0] - Q[..., 1, 1]) / (6.0 * SH9_C3),   # traceless part only
        2.0 * Q[..., 0, 2] / SH9_C2,
        (Q[..., 0, 0] - Q[..., 1, 1]) / (2.0 * SH9_C4),
    ], axis=-1)


def _band2_quadratics():
    """(5, 3, 3): the traceless symmetric Q_k with d^T Q_k d = Y_{4+k}(d) on the unit sphere."""
    Q = np.zeros((5, 3, 3))
    Q[0, 0, 1] = Q[0, 1, 0] = 0.5 * SH9_C2                    # c2 xy
    Q[1, 1, 2] = Q[1, 2, 1] = 0.5 * SH9_C2                    # c2 yz
    Q[2] = np.diag([-SH9_C3, -SH9_C3, 2.0 * SH9_C3])          # c3 (3z^2 - 1) = c3 (2z^2 - x^2 - y^2)
    Q[3, 0, 2] = Q[3, 2, 0] = 0.5 * SH9_C2                    # c2 xz
    Q[4] = np.diag([SH9_C4, -SH9_C4, 0.0])                    # c4 (x^2 - y^2)
    return Q


_BAND2_Q = _band2_quadratics()
_BAND2_Q.setflags(write=False)


def sh9_rotation_matrix(rotation_3x3):
    """The (9, 9) matrix M with sh9_rotate(c, R) = M @ c, exact (no resampling).

    rotation_3x3: (3, 3) orthogonal matrix (a rotation, or also a reflection), or a stack (..., 3, 3)
    -> (..., 9, 9). The rotated function is g(d) = f(R^T d): f turned by R (a lobe of f pointing
    along a points along R a in g). Band 0 is unchanged; band 1 is R itself acting on the vector
    (c3, c1, c2) = (x, y, z) components; band 2 is exact through the quadratic-form picture: a band-2
    function is d^T Q d with Q symmetric traceless, and g(d) = d^T (R Q R^T) d. Raises ValueError when
    R is not orthogonal to 1e-5 (strip scale / shear from a world matrix first).
    """
    R = np.asarray(rotation_3x3, dtype=np.float64)
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"rotation must be (..., 3, 3), got shape {R.shape}")
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(initial=0.0)
    if not err <= _ORTHOGONALITY_TOL:
        raise ValueError(f"rotation is not orthogonal (max |R^T R - I| = {err:.3g})")
    M = np.zeros(R.shape[:-2] + (9, 9), dtype=np.float64)
    M[..., 0, 0] = 1.0
    p = list(_BAND1_XYZ)
    M[..., 1:4, 1:4] = R[..., p, :][..., :, p]
    Qr = np.einsum("...ia,kab,...jb->...kij", R, _BAND2_Q, R)     # R Q_k R^T for each basis function
    M[..., 4:9, 4:9] = np.swapaxes(_band2_from_quadratic(Qr), -1, -2)
    return M


def sh9_rotate(coeffs, rotation_3x3):
    """Coefficients of g(d) = f(R^T d), the function f (coeffs) turned by R; exact.

    coeffs (9,) or (9, C) (any trailing axes) with one R (3, 3) -> same shape as coeffs. With a stack
    of rotations (..., 3, 3) coeffs must be (9,) or (9, C) and the result is (..., 9) or (..., 9, C).
    """
    M = sh9_rotation_matrix(rotation_3x3)
    c = np.asarray(coeffs, dtype=np.float64)
    if c.ndim == 0 or c.shape[0] != 9:
        raise ValueError(f"SH9 coefficients need 9 entries on axis 0, got shape {c.shape}")
    if M.ndim == 2:
        return np.tensordot(M, c, axes=([1], [0]))
    return M @ c


def sh9_cosine_lobe():
    """Band factors of the clamped-cosine convolution, (9,): [A0, A1 x 3, A2 x 5].

    A0 = pi, A1 = 2 pi / 3, A2 = pi / 4 (Ramamoorthi & Hanrahan 2001): the Funk-Hecke eigenvalues
    A_l = 2 pi integral_{-1}^{1} max(0, t) P_l(t) dt of max(0, n . w). A fresh array each call.
    """
    A = np.array([math.pi, 2.0 * math.pi / 3.0, math.pi / 4.0])
    return A[SH9_BAND]


def sh9_irradiance_coeffs(coeffs):
    """Coefficients of the irradiance E(n) = integral L(w) max(0, n . w) dw from radiance coeffs.

    coeffs (9,) or (9, C) (any trailing axes) -> same shape; E(n) = sh9_evaluate(result, n).
    The truncation to l <= 2 drops the l = 4, 6, ... terms of the cosine lobe (A_3 = A_5 = 0), whose
    A_l are small (|A_4| = pi / 24), which is why order-3 SH suffices for diffuse lighting.
    """
    return _band_scale(coeffs, sh9_cosine_lobe())


def sh9_irradiance(coeffs, normals):
    """Irradiance E(n) = integral L(w) max(0, n . w) dw at ``normals`` from radiance SH coeffs.

    coeffs (9,) -> (...,); (9, C) -> (..., C). normals (..., 3), normalised here. A constant radiance
    L gives pi L for every normal. Divide by pi for the outgoing radiance of a white Lambertian surface.
    """
    return sh9_evaluate(sh9_irradiance_coeffs(coeffs), normals)


def sh9_transfer_apply(transfer, sky_coeffs):
    """Apply PRT transfer matrices: out = T @ sky.

    transfer: (..., 9, 9), each mapping the sky's RADIANCE SH to the probe's transferred radiance SH
    (the radiance arriving at the probe with the sky-occlusion applied; T_ij = integral Y_i V Y_j dw
    for a visibility V(w) in [0, 1]). sky_coeffs: (9,) -> returns (..., 9); (9, C) -> (..., 9, C).
    An unoccluded probe has T = identity (9 x 9), a fully enclosed one T = 0. The probe's irradiance
    then follows from the transferred radiance: for one probe, sh9_irradiance(out, normals); for a
    batch of probes each with its own normal, e.g. out (P, 9) and normals (P, 3),
    E = np.einsum("pi,pi->p", sh9_basis(normals) * sh9_cosine_lobe(), out).
    """
    T = np.asarray(transfer, dtype=np.float64)
    if T.shape[-2:] != (9, 9):
        raise ValueError(f"transfer must be (..., 9, 9), got shape {T.shape}")
    s = np.asarray(sky_coeffs, dtype=np.float64)
    if s.ndim not in (1, 2) or s.shape[0] != 9:
        raise ValueError(f"sky coefficients must be (9,) or (9, C), got shape {s.shape}")
    return T @ s


def sh9_window_factors(kind="hann", width=3.0):
    """Per-coefficient window factors (9,) against ringing (1 for band 0, non-increasing in l).

    kind "hann": (1 + cos(pi l / width)) / 2 for l < width, else 0; "lanczos": sinc(l / width) =
    sin(pi l / width) / (pi l / width) for l < width, else 0; "none": all ones. width > 0 (in bands;
    the default 3 = l_max + 1 keeps band 2 non-zero: Hann gives 1, 0.75, 0.25; Lanczos 1, 0.827, 0.413).
    """
    if not width > 0:
        raise ValueError(f"window width must be > 0, got {width!r}")
    l = np.arange(3, dtype=np.float64)
    if kind == "hann":
        f = 0.5 * (1.0 + np.cos(np.pi * l / width))
    elif kind == "lanczos":
        f = np.sinc(l / width)
    elif kind == "none":
        f = np.ones(3)
    else:
        raise ValueError(f"unknown window kind {kind!r} (hann, lanczos, none)")
    f = np.where(l < width, f, 0.0)
    return f[SH9_BAND]


def sh9_window(coeffs, kind="hann", width=3.0):
    """Multiply band l of coeffs ((9,) or (9, C), any trailing axes) by the window factor.

    Truncating a sharp light (the Sun, a small bright cloud gap) at l = 2 rings: the reconstructed
    radiance overshoots and has negative lobes away from the light (a delta light reconstructs with a
    minimum of -1.8 / (4 pi) per unit intensity). Windowing trades sharpness for less ringing (Hann at
    width 3: minimum -0.3 / (4 pi), zero at the antipode). Irradiance needs it less: the cosine-lobe
    convolution already damps band 2 to A2 / A0 = 1/4 of band 0.
    """
    return _band_scale(coeffs, sh9_window_factors(kind, width))


def sh9_from_constant(value):
    """Coefficients of the constant function f = value: value sqrt(4 pi) in coefficient 0.

    value scalar -> (9,); value (C,) -> (9, C).
    """
    v = np.asarray(value, dtype=np.float64)
    out = np.zeros((9,) + v.shape, dtype=np.float64)
    out[0] = v * math.sqrt(4.0 * math.pi)
    return out


def sh9_sphere_quadrature(n=3):
    """A deterministic product quadrature of the sphere: (directions (M, 3), weights (M,)).

    Gauss-Legendre with n nodes in z = cos t times 2n uniform azimuths p = 2 pi (j + 1/2) / (2n):
    M = 2 n^2 directions, weights sum to 4 pi, and it integrates every polynomial in (x, y, z) of
    degree <= 2n - 1 exactly (up to float rounding). n >= 3 (degree 5) makes it exact for the products
    of two band <= 2 functions (degree 4), so sh9_project with it recovers band-limited coefficients.
    Larger n integrates non-band-limited functions (a clamped cosine, a masked sky) more accurately.
    """
    n = int(n)
    if n < 3:
        raise ValueError(f"sh9_sphere_quadrature needs n >= 3, got {n}")
    z, wz = np.polynomial.legendre.leggauss(n)
    m = 2 * n
    phi = 2.0 * np.pi * (np.arange(m) + 0.5) / m
    s = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    dirs = np.stack([
        np.outer(s, np.cos(phi)),
        np.outer(s, np.sin(phi)),
        np.outer(z, np.ones(m)),
    ], axis=-1).reshape(-1, 3)
    weights = np.outer(wz, np.full(m, 2.0 * np.pi / m)).reshape(-1)
    return dirs, weights

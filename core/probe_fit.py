"""From Cycles bakes to probe SH: the numerical half of the probe bake (addon/probe_bake.py runs Cycles).

A probe is baked as a few tiny surfaces at its position, one per direction of
``fit_directions()`` (the 6 axes and the 12 edge diagonals of a cube: 18 normals, enough for a
well-conditioned least-squares fit of the 9 coefficients of an order-3 SH irradiance, which the
6 axes alone are not: they cannot see the xy, yz and xz terms). A Cycles DIFFUSE bake gives the
irradiance E(n) / pi at each of them (../shared/docs/blender-5.3-notes.md, "Cycles for probe
baking"). ``radiance_sh_from_irradiance`` fits the irradiance SH and divides it by the cosine
lobe (core.sh.sh9_cosine_lobe), which gives the radiance SH that core.probe_grid stores, so
irradiance(n) = sh9_irradiance(C, n) reproduces the bake.

PRT sky transfer (the talk: "PRT transfer matrices ... matrix of SH coefficients (order 3 SH)"):
column j of a probe's 9x9 transfer T is the probe's radiance SH when the sky's radiance is the
basis function Y_j. Cycles cannot emit negative light, so each basis function is baked with a
constant offset, world = BASIS_OFFSET + Y_j, and the offset's own bake is subtracted; the three
colour channels of one bake carry three basis functions at once (light transport is linear and
the same per channel when surfaces are grey), so 9 basis functions take 3 bakes plus the
offset's: ``BASIS_BAKES`` says which function goes in which channel. Scene surfaces must then be
grey (their albedo the same in R, G and B) for the transfer to be exact; coloured surfaces are
averaged to their luminance in the sky transfer (the local-light pass is baked in colour).
"""
import itertools

import numpy as np

from . import sh

__all__ = ["fit_directions", "irradiance_fit_matrix", "radiance_sh_from_irradiance", "BASIS_OFFSET",
           "BASIS_BAKES", "transfer_from_bakes", "sky_sh"]

BASIS_OFFSET = 1.0      # > max |Y_j| over the sphere (0.63, Y_6 at the poles): offset + Y_j >= 0.37
# bake k, channel c -> basis index (the 9 functions in 3 RGB bakes)
BASIS_BAKES = ((0, 1, 2), (3, 4, 5), (6, 7, 8))


def fit_directions():
    """(18, 3) unit normals: the cube's 6 face axes and its 12 edge diagonals."""
    axes = [v for v in np.eye(3)] + [-v for v in np.eye(3)]
    diag = []
    for i, j in itertools.combinations(range(3), 2):
        for si, sj in itertools.product((1.0, -1.0), repeat=2):
            v = np.zeros(3)
            v[i], v[j] = si, sj
            diag.append(v / np.sqrt(2.0))
    return np.array(axes + diag)


def irradiance_fit_matrix(directions=None):
    """(9, D) least-squares matrix F with irradiance SH = F @ samples (samples: E at each direction)."""
    d = fit_directions() if directions is None else np.asarray(directions, float)
    b = sh.sh9_basis(d)                                     # (D, 9)
    return np.linalg.pinv(b)


def radiance_sh_from_irradiance(samples, directions=None):
    """Radiance SH (..., 9, C) whose cosine convolution best fits irradiance samples (..., D, C)."""
    f = irradiance_fit_matrix(directions)
    e = np.einsum("kd,...dc->...kc", f, np.asarray(samples, float))
    return e / sh.sh9_cosine_lobe()[:, None]


def transfer_from_bakes(offset_bake, basis_bakes, directions=None):
    """PRT transfer matrices (P, 9, 9) from the offset bake and the three basis bakes.

    offset_bake: (P, D, 3) irradiance with the world = BASIS_OFFSET in every channel;
    basis_bakes: three (P, D, 3) irradiances with world channel c of bake k = BASIS_OFFSET +
    Y_{BASIS_BAKES[k][c]}. Column j of T is the radiance SH of the response to Y_j, so
    sh9_transfer_apply(T, sky) is the probe's radiance SH under a sky of radiance SH ``sky``."""
    off = np.asarray(offset_bake, float)
    responses = np.zeros(off.shape[:2] + (9,))
    for k, channels in enumerate(BASIS_BAKES):
        bake = np.asarray(basis_bakes[k], float)
        for c, j in enumerate(channels):
            responses[:, :, j] = bake[:, :, c] - off[:, :, c]
    # Y_0 is itself a constant: its response is the offset's, scaled (all three channels agree)
    y0 = sh.sh9_basis(np.array([0.0, 0.0, 1.0]))[0]
    responses[:, :, 0] = off.mean(axis=2) * (y0 / BASIS_OFFSET)
    return radiance_sh_from_irradiance(responses, directions)        # (P, 9 out, 9 in)


def sky_sh(radiance_fn, quadrature_order=24, horizon="mirror"):
    """Radiance SH (9, 3) of a sky given as radiance_fn(directions (M, 3)) -> (M, 3), by quadrature.

    horizon="mirror" (what the probes take): below the horizon the sky is replaced by its mirror
    image, radiance(x, y, -z). Probes stand on terrain, which hides the lower hemisphere, so what
    the 9 coefficients must carry is the upper one; the sky model's own "ground" below the horizon
    is much darker than the horizon sky, and that step costs a 9-coefficient projection dearly
    where the ground's visibility edge meets it. Measured (tests/core/test_probe_grid.py): PRT
    through an exact ground-plane transfer, Firmament sky at sun elevation 25 / 8 / 2 deg, mean
    irradiance error 13 / 23 / 24 % plain, 2.7 / 4.4 / 3.8 % mirrored. The price: a probe with
    nothing under it sees the mirrored sky from below instead of the sky model's ground.
    horizon="none": the plain projection of the whole sphere (the unoccluded sky term K, which
    lights surfaces outside every grid, uses it)."""
    d, w = sh.sh9_sphere_quadrature(quadrature_order)
    if horizon == "mirror":
        q = np.where(d[:, 2:3] < 0.0, d * np.array([1.0, 1.0, -1.0]), d)
    elif horizon == "none":
        q = d
    else:
        raise ValueError(f"horizon must be 'mirror' or 'none', not {horizon!r}")
    return sh.sh9_project(d, np.asarray(radiance_fn(q), float), w)

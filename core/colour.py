"""Colour and photometry, once for the whole project: the CIE 1931 observer, CIE XYZ -> linear
Rec.709 (sRGB, D65), Rec.709 luminance, black bodies and B-V colour indices, and the photometric
zero point of stellar magnitudes.

- CIE 1931 2-degree colour-matching functions: the multi-lobe Gaussian fit of Wyman, Sloan &
  Shirley (2013, JCGT 2(2), "Simple Analytic Approximations to the CIE XYZ Color Matching
  Functions"), within ~1 % of the tabulated observer over the visible range.
- XYZ -> linear Rec.709: the IEC 61966-2-1 (sRGB) matrix, D65 white; luminance Y = 0.2126 R +
  0.7152 G + 0.0722 B (ITU-R BT.709), the project's scene-linear space (Cycles' default).
- B-V -> effective temperature: Ballesteros (2012, EPL 97, 34008); a black body's colour through
  the observer and the matrix, normalised to luminance 1 (negatives clipped: below ~1900 K a black
  body is outside Rec.709).
- V = 0 outside the atmosphere: 2.54e-6 lux (Allen's Astrophysical Quantities), the zero point of
  core.stars, core.celestial and core.night_sky.
Pure numpy.
"""
import numpy as np

__all__ = ("XYZ_TO_REC709", "REC709_LUMINANCE", "MAG0_ILLUMINANCE_LUX", "luminance", "cie_1931_cmf",
           "bv_to_temperature", "planck_rgb", "bv_to_rgb")

XYZ_TO_REC709 = np.array([[3.2404542, -1.5371385, -0.4985314],
                          [-0.9692660, 1.8760108, 0.0415560],
                          [0.0556434, -0.2040259, 1.0572252]])
REC709_LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
MAG0_ILLUMINANCE_LUX = 2.54e-6


def luminance(rgb):
    """Rec.709 luminance of linear RGB (..., 3) -> (...)."""
    rgb = np.asarray(rgb, float)
    return rgb[..., 0] * REC709_LUMINANCE[0] + rgb[..., 1] * REC709_LUMINANCE[1] + rgb[..., 2] * REC709_LUMINANCE[2]


def _lobe(lam, mu, s1, s2):
    t = (lam - mu) / np.where(lam < mu, s1, s2)
    return np.exp(-0.5 * t * t)


def cie_1931_cmf(wavelength_nm):
    """(x-bar, y-bar, z-bar) of the CIE 1931 2-degree observer at wavelengths in nm; (..., 3)."""
    lam = np.asarray(wavelength_nm, float)
    x = 1.056 * _lobe(lam, 599.8, 37.9, 31.0) + 0.362 * _lobe(lam, 442.0, 16.0, 26.7) \
        - 0.065 * _lobe(lam, 501.1, 20.4, 26.2)
    y = 0.821 * _lobe(lam, 568.8, 46.9, 40.5) + 0.286 * _lobe(lam, 530.9, 16.3, 31.1)
    z = 1.217 * _lobe(lam, 437.0, 11.8, 36.0) + 0.681 * _lobe(lam, 459.0, 26.0, 13.8)
    return np.stack([x, y, z], -1)


def bv_to_temperature(bv):
    """Effective temperature (K) of a B-V colour index, Ballesteros (2012)."""
    bv = np.asarray(bv, float)
    return 4600.0 * (1.0 / (0.92 * bv + 1.7) + 1.0 / (0.92 * bv + 0.62))


_LAMBDA_NM = np.arange(360.0, 831.0, 1.0)
_CMF = cie_1931_cmf(_LAMBDA_NM)


def planck_rgb(temperature_k):
    """Linear Rec.709 colour (N, 3) of a black body, normalised to luminance 1; negatives clipped."""
    t = np.asarray(temperature_k, float).reshape(-1, 1)
    lam = _LAMBDA_NM[None, :] * 1e-9
    c2 = 1.438776877e-2                      # h c / k, m K
    spectrum = lam ** -5 / np.expm1(c2 / (lam * t))
    xyz = spectrum @ _CMF
    rgb = np.maximum(xyz @ XYZ_TO_REC709.T, 0.0)
    return rgb / (rgb @ REC709_LUMINANCE)[:, None]


def bv_to_rgb(bv):
    """Luminance-1 linear Rec.709 colour of a B-V: (3,) for a scalar, (N, 3) for an array."""
    rgb = planck_rgb(bv_to_temperature(bv))
    return rgb[0] if np.ndim(bv) == 0 else rgb

"""The talk's basic BRDF, in numpy: the twin of shaders_glsl/brdf_lib.glsl.

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016), Shading: a Torrance-Sparrow
microfacet specular with the Trowbridge-Reitz (GGX) distribution, the Schlick-Smith masking
function and Schlick's Fresnel, roughness/metallic control, and a Lambertian diffuse:

    f(l, v) = diffuse + D(h) F(v, h) G(l, v, h) / (4 (n.l) (n.v))
    D(m)    = a^2 / (pi ((n.m)^2 (a^2 - 1) + 1)^2)             a = roughness^2 (Blender's mapping)
    G       = G1(n.l) G1(n.v),  G1(x) = x / (x (1 - k) + k)      k = a / 2 (Schlick's fit of Smith-GGX)
    F(v, h) = F0 + (1 - F0) (1 - v.h)^5

The material parameters are the Principled BSDF's (Blender 4+ "Principled v2"):
  F0 (dielectric) = ((ior - 1) / (ior + 1))^2 * 2 * specular_ior_level * specular_tint
                    (0.04 at ior 1.5 and level 0.5; Cycles' principled_bsdf dielectric_f0)
  F0 (metal)      = base_color
  F0              = lerp(dielectric F0, base_color, metallic)
  diffuse         = (1 - metallic) (1 - transmission) base_color / pi * (1 - E_spec(n.v))
with E_spec(n.v) = F_schlick(F0_dielectric, n.v) the directional albedo of the dielectric
specular layer: the diffuse under a dielectric coat loses what the coat reflects (Cycles'
Principled v2 layers the dielectric on top of the diffuse in the same, energy-conserving way; this
one-term estimate of the layer's albedo is the real-time version of its lookup table).
Roughness is clamped to MIN_ROUGHNESS so a mirror-smooth surface under a point light keeps a
finite highlight.
"""
import numpy as np

MIN_ROUGHNESS = 0.02


def _dot(a, b):
    return np.sum(np.asarray(a, np.float64) * np.asarray(b, np.float64), axis=-1)


def _normalize(v):
    v = np.asarray(v, np.float64)
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-20)


def alpha_of(roughness):
    """GGX alpha from Blender's perceptual roughness (alpha = roughness^2), clamped."""
    r = np.clip(np.asarray(roughness, np.float64), MIN_ROUGHNESS, 1.0)
    return r * r


def d_ggx(n_h, alpha):
    """Trowbridge-Reitz / GGX normal distribution D(m), n_h = n.m."""
    a2 = np.asarray(alpha, np.float64) ** 2
    n_h = np.clip(n_h, 0.0, 1.0)
    t = n_h * n_h * (a2 - 1.0) + 1.0
    return a2 / (np.pi * t * t)


def g1_schlick(n_x, alpha):
    """Schlick's approximation of the Smith masking term for one direction, k = alpha / 2."""
    k = np.asarray(alpha, np.float64) * 0.5
    n_x = np.maximum(n_x, 1e-6)
    return n_x / (n_x * (1.0 - k) + k)


def g_schlick_smith(n_l, n_v, alpha):
    """Schlick-Smith masking-shadowing G(l, v, h) = G1(n.l) G1(n.v)."""
    return g1_schlick(n_l, alpha) * g1_schlick(n_v, alpha)


def fresnel_schlick(f0, v_h):
    """Schlick's Fresnel F = F0 + (1 - F0) (1 - v.h)^5 (f0 broadcasts over colour channels)."""
    f0 = np.asarray(f0, np.float64)
    w = (1.0 - np.clip(np.asarray(v_h, np.float64), 0.0, 1.0)) ** 5
    return f0 + (1.0 - f0) * w[..., None] if f0.ndim and f0.shape[-1] == 3 else f0 + (1.0 - f0) * w


def dielectric_f0(specular=0.5, ior=1.5, specular_tint=(1.0, 1.0, 1.0)):
    """F0 of the Principled BSDF's dielectric layer (RGB)."""
    ior = np.asarray(ior, np.float64)
    r0 = ((ior - 1.0) / (ior + 1.0)) ** 2
    level = np.asarray(specular, np.float64) * 2.0
    return np.clip((r0 * level)[..., None] * np.asarray(specular_tint, np.float64), 0.0, 1.0)


def material_f0(base_color, metallic, specular=0.5, ior=1.5, specular_tint=(1.0, 1.0, 1.0)):
    """F0 = lerp(dielectric F0, base colour, metallic), RGB."""
    m = np.asarray(metallic, np.float64)[..., None]
    return dielectric_f0(specular, ior, specular_tint) * (1.0 - m) + np.asarray(base_color, np.float64) * m


def brdf(n, v, l, base_color, metallic, roughness, specular=0.5, ior=1.5, transmission=0.0,
         specular_tint=(1.0, 1.0, 1.0)):
    """f(l, v) (RGB, 1/sr) for unit vectors n (normal), v (to the viewer), l (to the light).

    Arrays broadcast; colour parameters have a trailing axis of 3. Zero where n.l <= 0 or n.v <= 0.
    """
    n, v, l = _normalize(n), _normalize(v), _normalize(l)
    h = _normalize(v + l)
    n_l, n_v = _dot(n, l), _dot(n, v)
    n_h, v_h = _dot(n, h), _dot(v, h)
    alpha = alpha_of(roughness)
    base = np.asarray(base_color, np.float64)
    m = np.asarray(metallic, np.float64)
    f0_d = dielectric_f0(specular, ior, specular_tint)
    f0 = f0_d * (1.0 - m)[..., None] + base * m[..., None]
    F = fresnel_schlick(f0, v_h)
    spec = (d_ggx(n_h, alpha) * g_schlick_smith(n_l, n_v, alpha)
            / (4.0 * np.maximum(n_l, 1e-6) * np.maximum(n_v, 1e-6)))[..., None] * F
    coat = fresnel_schlick(f0_d, np.clip(n_v, 0.0, 1.0))
    diffuse = base / np.pi * ((1.0 - m) * (1.0 - np.asarray(transmission, np.float64)))[..., None] * (1.0 - coat)
    lit = ((n_l > 0.0) & (n_v > 0.0))[..., None]
    return np.where(lit, diffuse + spec, 0.0)


def shade(n, v, l, radiance_in, **material):
    """Outgoing radiance from one light: f(l, v) * E * (n.l), E the light's irradiance (RGB) at
    normal incidence (a sun's strength, a point light's I / d^2 ...)."""
    n_l = np.clip(_dot(_normalize(n), _normalize(l)), 0.0, None)[..., None]
    return brdf(n, v, l, **material) * np.asarray(radiance_in, np.float64) * n_l

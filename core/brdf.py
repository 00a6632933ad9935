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
with E_spec(n.v) = F0_dielectric A(r, n.v) + B(r, n.v) the directional albedo of the dielectric
specular layer: A and B are the split-sum terms (Karis 2013, "Real Shading in Unreal Engine 4") of
THIS specular lobe, integrated numerically into a 32 x 32 table (`dfg_table`, the GPU's `dfg_lut`),
so the diffuse under the dielectric coat loses exactly what the coat reflects, as Cycles'
Principled v2 layers it (with its own table of the exact albedo). A plain Schlick F(n.v) instead
darkens rough surfaces at grazing views by ~15 % against Cycles (measured: roughness 0.9 seen at
70 degrees). The same table gives the world's split-sum specular (F0 A + B) x radiance.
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


def f90(f0):
    """Schlick's grazing reflectance for F0 (Filament's): 1 for every real dielectric (F0 >= 0.02,
    IOR >= 1.33) and metal, falling to 0 with F0, so an F0 = 0 surface (Specular IOR Level 0, an
    emission-only material) reflects nothing at grazing angles either, as in Cycles (IOR 1)."""
    f0 = np.asarray(f0, np.float64)
    m = f0.mean(-1) if f0.ndim and f0.shape[-1] == 3 else f0
    return np.clip(50.0 * m, 0.0, 1.0)


def fresnel_schlick(f0, v_h):
    """Schlick's Fresnel F = F0 + (F90 - F0) (1 - v.h)^5 (f0 broadcasts over colour channels; F90 `f90`)."""
    f0 = np.asarray(f0, np.float64)
    w = (1.0 - np.clip(np.asarray(v_h, np.float64), 0.0, 1.0)) ** 5
    if f0.ndim and f0.shape[-1] == 3:
        return f0 + (f90(f0)[..., None] - f0) * w[..., None]
    return f0 + (f90(f0) - f0) * w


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


DFG_SIZE = 32          # the split-sum table: DFG_SIZE x DFG_SIZE (roughness x n.v)
_DFG_SAMPLES = 64      # half vectors per cell: a 64 x 64 grid of the GGX inverse CDF


def _dfg_integrals(roughness, n_v, samples=_DFG_SAMPLES):
    """(A, B) of this module's own specular lobe, for arrays of roughness and n.v: the directional
    albedo int f_spec(l, v) n.l dl = F0 A + B with Schlick's F (the split-sum terms). Integrated
    over half vectors h placed on a regular grid of the GGX inverse CDF (so a sharp lobe is as
    well resolved as a wide one): with dl = 4 (v.h) dh and pdf(h) = D(h) n.h the integrand
    D G F / (4 n.l n.v) n.l becomes G F (v.h) / (n.v n.h)."""
    r = np.asarray(roughness, np.float64)[..., None, None]
    n_v = np.maximum(np.asarray(n_v, np.float64), 1e-4)[..., None, None]
    alpha = alpha_of(r)
    u = (np.arange(samples) + 0.5) / samples
    uu, ww = np.meshgrid(u, u, indexing="ij")
    th = np.arctan(alpha * np.sqrt(uu / (1.0 - uu)))
    ph = 2.0 * np.pi * ww
    hx, hz = np.sin(th) * np.cos(ph), np.cos(th)
    vx = np.sqrt(np.maximum(1.0 - n_v * n_v, 0.0))
    v_h = vx * hx + n_v * hz
    n_l = 2.0 * v_h * hz - n_v
    ok = (n_l > 0.0) & (v_h > 0.0)
    g = g_schlick_smith(np.maximum(n_l, 1e-6), n_v, alpha)
    common = np.where(ok, g * v_h / (n_v * hz), 0.0)
    fc = (1.0 - np.clip(v_h, 0.0, 1.0)) ** 5
    a = np.mean(common * (1.0 - fc), axis=(-2, -1))
    b = np.mean(common * fc, axis=(-2, -1))
    return a, b


_dfg_cache = {}


def dfg_table(size=DFG_SIZE):
    """(size, size, 2) float32: texel (i, j) = (A, B) at n.v = i / (size - 1) (column), roughness
    = j / (size - 1) (row). The GPU samples it bilinearly at texel centres (brdf_lib.glsl
    brdf_env); :func:`env_brdf` is that lookup in numpy. Computed once per process (~0.2 s)."""
    table = _dfg_cache.get(size)
    if table is None:
        t = np.arange(size) / (size - 1.0)
        rr, vv = np.meshgrid(t, t, indexing="ij")           # rows roughness, columns n.v
        a, b = _dfg_integrals(rr, vv)
        table = _dfg_cache[size] = np.stack([a, b], -1).astype(np.float32)
    return table


def env_brdf(roughness, n_v, table=None):
    """(A, B) for roughness and n.v: bilinear lookup of :func:`dfg_table` (the GPU's filtering)."""
    table = dfg_table() if table is None else table
    size = table.shape[0]
    x = np.clip(np.asarray(n_v, np.float64), 0.0, 1.0) * (size - 1)
    y = np.clip(np.asarray(roughness, np.float64), 0.0, 1.0) * (size - 1)
    x0 = np.minimum(np.floor(x).astype(int), size - 2)
    y0 = np.minimum(np.floor(y).astype(int), size - 2)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    t = table.astype(np.float64)
    top = t[y0, x0] * (1 - fx) + t[y0, x0 + 1] * fx
    bottom = t[y0 + 1, x0] * (1 - fx) + t[y0 + 1, x0 + 1] * fx
    ab = top * (1 - fy) + bottom * fy
    return ab[..., 0], ab[..., 1]


def layer_albedo(f0_dielectric, roughness, n_v):
    """E_spec: the dielectric specular layer's directional albedo (RGB), F0 A + F90 B."""
    a, b = env_brdf(roughness, n_v)
    f0 = np.asarray(f0_dielectric, np.float64)
    return f0 * np.asarray(a)[..., None] + (f90(f0) * np.asarray(b))[..., None]


def ms_compensation(f0, roughness, n_v, multiscatter=True):
    """The specular lobe's multiple-scattering energy compensation (Fdez-Aguera 2019, Filament):
    1 + F0 (1 / E - 1) with E = A + B the single-scatter albedo at F0 = 1 (env_brdf); what Blender's
    Multiscatter GGX keeps of the microfacets' inter-reflections. 1 where `multiscatter` is off."""
    f0 = np.asarray(f0, np.float64)
    a, b = env_brdf(roughness, n_v)
    comp = 1.0 + f0 * (1.0 / np.maximum(np.asarray(a + b), 1e-3)[..., None] - 1.0)
    on = np.asarray(multiscatter, bool)[..., None] if np.ndim(multiscatter) else bool(multiscatter)
    return np.where(on, comp, 1.0)


def brdf(n, v, l, base_color, metallic, roughness, specular=0.5, ior=1.5, transmission=0.0,
         specular_tint=(1.0, 1.0, 1.0), multiscatter=False):
    """f(l, v) (RGB, 1/sr) for unit vectors n (normal), v (to the viewer), l (to the light).

    Arrays broadcast; colour parameters have a trailing axis of 3. Zero where n.l <= 0 or n.v <= 0.
    `multiscatter`: Blender's Multiscatter GGX (ms_compensation on the specular lobe and on the
    layer albedo the diffuse loses).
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
    spec = spec * ms_compensation(f0, roughness, n_v, multiscatter)
    coat = layer_albedo(f0_d, roughness, n_v) * ms_compensation(f0_d, roughness, n_v, multiscatter)
    diffuse = base / np.pi * ((1.0 - m) * (1.0 - np.asarray(transmission, np.float64)))[..., None] * (1.0 - coat)
    lit = ((n_l > 0.0) & (n_v > 0.0))[..., None]
    return np.where(lit, diffuse + spec, 0.0)


def shade(n, v, l, radiance_in, **material):
    """Outgoing radiance from one light: f(l, v) * E * (n.l), E the light's irradiance (RGB) at
    normal incidence (a sun's strength, a point light's I / d^2 ...)."""
    n_l = np.clip(_dot(_normalize(n), _normalize(l)), 0.0, None)[..., None]
    return brdf(n, v, l, **material) * np.asarray(radiance_in, np.float64) * n_l


def tangent_frame(n):
    """(t, b) completing unit normals n (..., 3) to right-handed orthonormal frames (Duff et al. 2017,
    branchless, continuous except where n.z changes sign); the GLSL twin is common_lib's
    tangent_frame. The SSR's GGX samples and the SSAO's rays are built in it."""
    n = np.asarray(n, np.float64)
    s = np.where(n[..., 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (s + n[..., 2])
    b = n[..., 0] * n[..., 1] * a
    t = np.stack([1.0 + s * n[..., 0] ** 2 * a, s * b, -s * n[..., 0]], -1)
    bt = np.stack([b, s + n[..., 1] ** 2 * a, -n[..., 1]], -1)
    return t, bt

"""core/cloud_dome.py: the dome's hemispherical octahedral map (the GLSL twin is tested in
tests/gpu/test_clouds_glsl.py)."""
import numpy as np

from core import cloud_dome


def test_map_round_trip_and_hemisphere():
    rng = np.random.default_rng(4)
    d = rng.normal(size=(2000, 3))
    d[:, 2] = np.abs(d[:, 2])
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    e = cloud_dome.encode(d)
    assert np.all(np.abs(e) <= 1.0 + 1e-12)
    np.testing.assert_allclose(cloud_dome.decode(e), d, atol=1e-12)
    # the zenith at the centre, the horizon on the border, below it folded onto the horizon
    np.testing.assert_allclose(cloud_dome.encode([0.0, 0.0, 1.0]), [0.0, 0.0], atol=0)
    assert np.isclose(np.abs(cloud_dome.encode([0.6, -0.8, 0.0])).max(), 1.0)
    np.testing.assert_allclose(cloud_dome.encode([0.6, -0.8, -0.3]), cloud_dome.encode([0.6, -0.8, 0.0]))
    dirs = cloud_dome.dome_directions(16)
    assert dirs.shape == (16, 16, 3) and dirs[..., 2].min() > 0.0
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=-1), 1.0, rtol=1e-12)


def test_lookup_is_bilinear_between_texel_centres():
    rng = np.random.default_rng(5)
    dome = rng.random((8, 8, 4))
    d = cloud_dome.dome_directions(8)
    np.testing.assert_allclose(cloud_dome.lookup(dome, d.reshape(-1, 3)), dome.reshape(-1, 4), atol=1e-12)
    # halfway between texels (2, 3) and (3, 3) of a row: their mean
    e = np.array([3.0 / 8 * 2 - 1, (3 + 0.5) / 8 * 2 - 1])
    np.testing.assert_allclose(cloud_dome.lookup(dome, cloud_dome.decode(e)), 0.5 * (dome[3, 2] + dome[3, 3]),
                               atol=1e-12)


def test_row_bands_cover_every_row_once():
    for size, n in ((64, 64), (64, 10), (5, 64), (100, 7)):
        bands = cloud_dome.row_bands(size, n)
        rows = [r for a, b in bands for r in range(a, b)]
        assert rows == list(range(size)) and all(b > a for a, b in bands)


def test_under_deck_fades_the_clouds_into_the_overcast_sky():
    from core import cloud_dome as cd
    rgba = np.array([[0.4, 0.3, 0.2, 0.25], [0.0, 0.0, 0.0, 1.0]])
    np.testing.assert_allclose(cd.under_deck(rgba, 0.0), rgba)
    np.testing.assert_allclose(cd.under_deck(rgba, 1.0)[:, 3], 1.0)
    np.testing.assert_allclose(cd.under_deck(rgba, 1.0)[:, :3], 0.0)
    half = cd.under_deck(rgba, 0.5)
    np.testing.assert_allclose(half[0], [0.2, 0.15, 0.1, 0.625])
    np.testing.assert_allclose(cd.under_deck(rgba, 7.0), cd.under_deck(rgba, 1.0))   # clipped

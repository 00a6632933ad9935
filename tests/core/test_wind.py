"""core.wind: the wind's displacement is the integral of its velocity, a pure function of the frame."""
import numpy as np
import pytest

from core import wind


def test_direction_is_where_the_wind_comes_from():
    np.testing.assert_allclose(wind.wind_velocity(10.0, 0.0), (0.0, -10.0), atol=1e-12)    # a north wind blows south
    np.testing.assert_allclose(wind.wind_velocity(4.0, 270.0), (4.0, 0.0), atol=1e-12)     # a west wind blows east


def test_constant_and_linear_winds_integrate_exactly():
    steady = wind.WindIntegral(lambda f: (3.0, -1.0), frame_start=1, fps=25.0)
    np.testing.assert_allclose(steady.offset(251), (30.0, -10.0), rtol=1e-12)           # 10 s
    np.testing.assert_allclose(steady.offset(1), (0.0, 0.0))
    np.testing.assert_allclose(steady.offset(-24), (-3.0, 1.0), rtol=1e-12)             # before the start
    np.testing.assert_allclose(steady.offset(13.5), (3.0 * 0.5, -0.5), rtol=1e-12)      # between frames
    # v = a + b t (t in s from frame 0): x(t) = a t + b t^2 / 2, trapezoid and the in-frame part are exact
    a, b, fps = 2.0, 0.3, 24.0
    ramp = wind.WindIntegral(lambda f: (a + b * f / fps, 0.0), frame_start=0, fps=fps)
    for frame in (0.0, 7.25, 48.0, 100.6, -30.5):
        t = frame / fps
        assert ramp.offset(frame)[0] == pytest.approx(a * t + 0.5 * b * t * t, rel=1e-12, abs=1e-12)


def test_offset_does_not_depend_on_the_order_frames_are_asked():
    def gusty(f):
        return (5.0 + 3.0 * np.sin(f * 0.37), 2.0 * np.cos(f * 0.11))
    forward = wind.WindIntegral(gusty, 1, 30.0)
    along = [forward.offset(f) for f in range(1, 400)]
    jumpy = wind.WindIntegral(gusty, 1, 30.0)
    for f in (399, 17, 250, 1, 398):                      # a farm chunk, a scrub
        np.testing.assert_array_equal(jumpy.offset(f), along[f - 1])
    with pytest.raises(ValueError):
        wind.WindIntegral(gusty, 1, 0.0)


def test_several_winds_integrate_together():
    both = wind.WindIntegral(lambda f: (1.0, 0.0, 0.0, -2.0 - 0.1 * f), frame_start=0, fps=10.0, dim=4)
    one = wind.WindIntegral(lambda f: (0.0, -2.0 - 0.1 * f), frame_start=0, fps=10.0)
    np.testing.assert_allclose(both.offset(37.5)[2:], one.offset(37.5), rtol=1e-12)
    np.testing.assert_allclose(both.offset(37.5)[:2], (3.75, 0.0), rtol=1e-12)

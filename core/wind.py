"""Wind as a displacement: the integral of the wind's velocity over the timeline, a pure function of
the frame (scrubbing, a farm chunk and the viewport agree; nothing accumulates per redraw).

The weather keys CLOUD_WIND_SPEED / CLOUD_WIND_DIRECTION (the clouds' drift) and WIND_SPEED /
WIND_DIRECTION (near the ground), in m/s and the compass direction the wind blows FROM (0 north,
90 east), as meteorologists give it. Time is the animation's seconds (frames / fps), not the
simulated clock's: a time-lapse day keeps its clouds drifting at the wind's speed instead of
smearing them. `WindIntegral` integrates a velocity given per frame with the
trapezoid rule over whole frames (exact for a velocity linear between frames) and linearly within
a frame, from the scene's first frame (offset 0 there; negative before it), caching the running
sum so a frame costs one lookup after the first pass over the timeline.
"""
import math

import numpy as np

__all__ = ("wind_velocity", "WindIntegral")


def wind_velocity(speed_m_s, from_direction_deg):
    """(east, north) velocity in m/s of a wind of `speed_m_s` blowing from `from_direction_deg`."""
    a = math.radians(float(from_direction_deg))
    s = float(speed_m_s)
    return np.array([-s * math.sin(a), -s * math.cos(a)])


class WindIntegral:
    """offset(frame): metres (east, north) the air moved between `frame_start` and `frame`.

    `velocity_at(frame)` gives (east, north) m/s at an integer frame (or `dim` numbers: several
    winds integrated together, e.g. the clouds' and the ground's from one weather evaluation a
    frame); `fps` frames per second."""

    def __init__(self, velocity_at, frame_start, fps, dim=2):
        if not fps > 0.0:
            raise ValueError(f"fps must be positive, got {fps!r}")
        self.velocity_at = velocity_at
        self.frame_start = int(math.floor(frame_start))
        self.dt = 1.0 / float(fps)
        self.dim = int(dim)
        self._v = {}
        self._forward = [np.zeros(self.dim)]       # offset at frame_start + i
        self._backward = [np.zeros(self.dim)]      # offset at frame_start - i

    def _vel(self, f):
        hit = self._v.get(f)
        if hit is None:
            hit = self._v[f] = np.asarray(self.velocity_at(f), float).reshape(self.dim)
        return hit

    def _at_integer(self, f):
        i = f - self.frame_start
        table, step = (self._forward, 1) if i >= 0 else (self._backward, -1)
        n = abs(i)
        while len(table) <= n:
            k = len(table) - 1
            a = self.frame_start + step * k
            b = a + step
            table.append(table[-1] + step * 0.5 * (self._vel(a) + self._vel(b)) * self.dt)
        return table[n]

    def offset(self, frame):
        f0 = int(math.floor(frame))
        t = float(frame) - f0
        base = self._at_integer(f0)
        if t == 0.0:
            return base.copy()
        v0, v1 = self._vel(f0), self._vel(f0 + 1)
        # the exact integral of the velocity interpolated linearly between the two frames
        return base + (v0 * t + 0.5 * (v1 - v0) * t * t) * self.dt

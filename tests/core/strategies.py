"""Hypothesis strategies shared by the weather tests."""
from hypothesis import strategies as st

from core import weather as W


def _spaced(hours):
    hours = sorted(hours)
    if len(hours) < 2:
        return True
    gaps = [b - a for a, b in zip(hours, hours[1:])] + [hours[0] + 24.0 - hours[-1]]
    return min(gaps) >= W.MIN_HOUR_STEP


hour_lists = st.lists(
    st.one_of(st.floats(0.0, 24.0, exclude_max=True), st.sampled_from([0.0, 5.5, 6.0, 12.0, 18.0, 23.5])),
    min_size=1, max_size=6, unique=True).map(sorted).filter(_spaced)
grid_hour_lists = st.lists(st.integers(0, 47), min_size=1, max_size=7, unique=True).map(
    lambda xs: sorted(x / 2.0 for x in xs))


def value_strategy(spec):
    if spec.kind == 'BOOL':
        return st.sampled_from([0.0, 1.0])
    if spec.kind == 'INT':
        return st.integers(int(spec.minimum), int(spec.maximum)).map(float)
    return st.floats(spec.minimum, spec.maximum)

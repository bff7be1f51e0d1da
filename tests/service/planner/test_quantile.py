"""The planner's percentiles: numpy's linear method, bit for bit."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.service.planner._quantile import percentiles


@settings(max_examples=80, deadline=None)
@given(
    st.lists(st.floats(-2.0, 2.0, allow_nan=False, width=32), min_size=1, max_size=300),
    st.lists(st.floats(0.0, 100.0), min_size=1, max_size=3),
    st.sampled_from([np.float64, np.float32]),
)
def test_percentiles_are_numpys_linear_percentiles_bit_for_bit(values, qs, dtype):
    x = np.asarray(values, dtype)
    before = x.copy()
    ours = percentiles(x, tuple(qs))
    ref = [np.percentile(x, q) for q in qs]
    assert [o.dtype for o in ours] == [r.dtype for r in ref] == [np.dtype(dtype)] * len(qs)
    assert [float(o) for o in ours] == [float(r) for r in ref]
    assert np.array_equal(x, before)  # the input is left as it was


def test_a_float32_percentile_minus_a_python_float_stays_float32_as_numpys():
    x = np.linspace(0.0, 0.1, 997, dtype=np.float32) ** 2
    assert np.float32(percentiles(x, (95.0,))[0] - 0.04) == np.float32(np.percentile(x, 95) - 0.04)

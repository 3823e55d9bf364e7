"""Property tests for diagnostics.validation: random arrays and operating data raise only documented
errors; results keep their invariants."""

from __future__ import annotations

import warnings

import numpy as np
from hypothesis import event, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from diagnostics.validation import clipped_mask, remove_offset, validate_record
from spall_core.errors import ClippingWarning, InputFileError, ParameterError, SignalError

DOCUMENTED = (InputFileError, SignalError, ParameterError)
SETTINGS = settings(max_examples=80, deadline=None)

_arrays = hnp.arrays(
    dtype=st.sampled_from([np.float64, np.float32, np.int16, np.int64, np.uint8, np.bool_]),
    shape=hnp.array_shapes(min_dims=0, max_dims=2, min_side=0, max_side=3000),
)


@SETTINGS
@given(x=_arrays, fs=st.one_of(st.none(), st.floats(allow_nan=True), st.floats(1.0, 1e6)),
       speed=st.one_of(st.none(), st.floats(allow_nan=True), st.floats(0.1, 500.0)),
       bearing=st.sampled_from(["6307", "6205", "mfpt", "nope", None,
                                {"n_balls": 8, "ball_diameter_m": 0.014, "pitch_diameter_m": 0.0575,
                                 "contact_angle_rad": 2.0}]))
def test_random_inputs_raise_only_documented_errors(x, fs, speed, bearing):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.simplefilter("ignore", ClippingWarning)
        try:
            res = validate_record(x, fs, shaft_speed_hz=speed, bearing=bearing)
        except DOCUMENTED as exc:
            assert str(exc)
            event(type(exc).__name__)
            return
    event("valid")
    assert res.signal.shape == (x.size,) and not res.signal.flags.writeable
    assert res.n_fault_periods >= 3.0
    assert abs(float(np.mean(res.signal))) <= 1e-9 * max(1.0, float(np.max(np.abs(x.astype(float)))))


@SETTINGS
@given(x=hnp.arrays(np.float64, st.integers(2000, 6000),
                    elements=st.floats(-1e6, 1e6, allow_subnormal=False)),
       fs=st.floats(4000.0, 60000.0), speed=st.floats(5.0, 60.0),
       bearing=st.sampled_from(["6307", "6205", "mfpt"]), counts=st.booleans())
def test_plausible_records_validate(x, fs, speed, bearing, counts):
    if counts:
        x = np.round(x)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.simplefilter("ignore", ClippingWarning)
        try:
            res = validate_record(x, fs, shaft_speed_hz=speed, bearing=bearing, scale_known=not counts)
        except SignalError as exc:  # too short for 3 periods, or constant: both say so
            assert "periods" in str(exc) or "constant" in str(exc)
            event("short or constant")
            return
    event("valid")
    assert res.fs_hz == fs and res.shaft_speed_hz == speed
    assert res.integer_counts == (counts and bool(np.max(np.abs(x)) > 1))
    assert res.clipped.shape == x.shape and len(res.warnings) == int(res.n_clipped > 0)


@SETTINGS
@given(x=hnp.arrays(np.float64, st.integers(3, 400), elements=st.floats(-1e3, 1e3)),
       gain=st.floats(0.01, 100.0), offset=st.floats(-1e3, 1e3))
def test_clipped_mask_is_invariant_to_gain_and_offset(x, gain, offset):
    mask = clipped_mask(x)
    y = x * gain + offset
    # an affine map keeps the extremes at the extremes and equal samples equal (up to rounding ties)
    if np.array_equal(y == y.max(), x == x.max()) and np.array_equal(y == y.min(), x == x.min()):
        np.testing.assert_array_equal(clipped_mask(y), mask)


@SETTINGS
@given(x=hnp.arrays(np.float64, st.integers(3, 400), elements=st.floats(-1e3, 1e3)),
       fs=st.floats(100.0, 1e5))
def test_remove_offset_does_not_mutate_and_centres(x, fs):
    x.setflags(write=False)
    before = x.copy()
    res = remove_offset(x, fs)
    np.testing.assert_array_equal(x, before)
    assert abs(float(res.signal.mean())) <= 1e-9 * max(1.0, float(np.max(np.abs(x))))
    assert res.offset == np.mean(before)

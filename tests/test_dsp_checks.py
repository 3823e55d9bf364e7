"""Input gates: as_signal / check_fs."""

import numpy as np
import pytest

from diagnostics._checks import as_signal, check_fs
from spall_core.errors import ParameterError, SignalError


def test_as_signal_float64_is_copy_free_and_read_only():
    x = np.arange(5.0)
    y = as_signal(x)
    assert np.shares_memory(x, y)
    assert not y.flags.writeable
    assert x.flags.writeable  # the caller's array is untouched
    with pytest.raises(ValueError, match="read-only"):
        y[0] = 1.0


def test_as_signal_converts_ints_and_lists():
    y = as_signal([1, 2, 3])
    assert y.dtype == np.float64
    np.testing.assert_array_equal(y, [1.0, 2.0, 3.0])
    assert as_signal(np.array([True, False])).dtype == np.float64
    assert as_signal(np.arange(4, dtype=np.float32)).dtype == np.float64


def test_as_signal_rejects_2d():
    with pytest.raises(SignalError, match=r"one-dimensional, got shape \(2, 3\)"):
        as_signal(np.zeros((2, 3)))


def test_as_signal_rejects_empty():
    with pytest.raises(SignalError, match="has 0 samples; at least 1"):
        as_signal([])


def test_as_signal_rejects_too_short():
    with pytest.raises(SignalError, match="sig has 3 samples; at least 8"):
        as_signal(np.ones(3), name="sig", min_samples=8)


def test_as_signal_rejects_nonfinite_with_index():
    x = np.ones(10)
    x[7] = np.nan
    x[8] = np.inf
    with pytest.raises(SignalError, match=r"2 non-finite sample.*first at index 7"):
        as_signal(x)


def test_as_signal_rejects_complex():
    with pytest.raises(SignalError, match="real numbers, got dtype complex128"):
        as_signal(np.ones(4, dtype=complex))


def test_as_signal_rejects_strings():
    with pytest.raises(SignalError, match="real numbers"):
        as_signal(np.array(["a", "b"]))


def test_check_fs_accepts_numbers():
    assert check_fs(15360) == 15360.0
    assert isinstance(check_fs(np.float32(48000.0)), float)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_check_fs_rejects_nonpositive_nonfinite(bad):
    with pytest.raises(ParameterError, match="must be positive and finite"):
        check_fs(bad)


@pytest.mark.parametrize("bad", ["15360", None, True, 1j])
def test_check_fs_rejects_non_numbers(bad):
    with pytest.raises(ParameterError, match="must be a real number of hertz"):
        check_fs(bad)

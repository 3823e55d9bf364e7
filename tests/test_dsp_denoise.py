"""Shift-invariant wavelet denoising."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import erf

from diagnostics.denoise import RULES, THRESHOLD_MODES, _sure_min, noise_sigma, wavelet_denoise
from spall_core.errors import ParameterError

N = 4096


def _steps(t0, n=N):
    """Band-limited (erf) up-step at t0 and down-step 1000 samples later (samples)."""
    t = np.arange(n)
    return 0.5 * (1 + erf((t - t0) / 1.5)) - 0.3 * (1 + erf((t - t0 - 1000) / 1.5))


def _crossing(y, t0, level):
    seg = y[int(t0) - 20 : int(t0) + 20]
    k = np.flatnonzero((seg[:-1] < level) & (seg[1:] >= level))[0]
    return int(t0) - 20 + k + (level - seg[k]) / (seg[k + 1] - seg[k])


@pytest.mark.parametrize("t0", [1000.0, 1000.25, 1000.5, 1000.75])
@pytest.mark.parametrize("rule", sorted(RULES))
@pytest.mark.parametrize("mode", sorted(THRESHOLD_MODES))
def test_denoising_keeps_edge_times(t0, rule, mode):
    clean = _steps(t0)
    x = clean + 0.1 * np.random.default_rng(0).standard_normal(N)
    y = wavelet_denoise(x, rule=rule, mode=mode)
    assert np.std(y - clean) < 0.5 * np.std(x - clean)
    err = _crossing(y, t0, 0.5) - t0
    # soft universal/SURE: < 0.05 sample at every sub-sample position; hard and Bayes (which keep
    # more noise around the edge) < 0.45 sample. The noise alone moves the crossing by ~0.05.
    limit = 0.05 if (mode == "soft" and rule != "bayes") else 0.45
    assert abs(err) < limit


def test_step_time_is_shift_invariant_unlike_a_decimated_dwt():
    # the same record seen one sample later gives the same output one sample later; only the noise
    # estimate (MAD over a window that gained and lost one sample) changes, by ~1e-4 of the step
    t = np.arange(N + 1)
    long = 0.5 * (1 + erf((t - 1000.3) / 1.5)) + 0.1 * np.random.default_rng(1).standard_normal(N + 1)
    y0 = wavelet_denoise(long[1:])
    y1 = wavelet_denoise(long[:-1])
    np.testing.assert_allclose(y1[201:-200], y0[200:-201], atol=1e-3)
    assert _crossing(y1, 1000.3, 0.5) - _crossing(y0, 999.3, 0.5) == pytest.approx(1.0, abs=0.01)


def test_noise_sigma_from_mad_of_finest_details():
    rng = np.random.default_rng(2)
    w = 0.7 * rng.standard_normal(20000)
    assert noise_sigma(w) == pytest.approx(0.7, rel=0.02)  # MAD sd ≈ 1.1/sqrt(n) relative


def test_universal_threshold_removes_pure_noise():
    x = np.random.default_rng(3).standard_normal(N)
    y = wavelet_denoise(x, rule="universal", level=5)
    # the approximation (below fs/64) is kept, the five detail octaves (~97 % of white noise power) go
    assert np.var(y) < 0.05 * np.var(x)


def test_sure_minimiser_matches_brute_force():
    rng = np.random.default_rng(4)
    w = np.r_[rng.standard_normal(500), 6 * rng.standard_normal(50)]
    grid = np.abs(w)
    risk = [w.size - 2 * np.sum(np.abs(w) <= t) + np.sum(np.minimum(w**2, t**2)) for t in grid]
    assert _sure_min(w, 1.0) == pytest.approx(grid[int(np.argmin(risk))])


@settings(max_examples=15, deadline=None)
@given(gain=st.floats(1e-3, 1e3), offset=st.floats(-100, 100), rule=st.sampled_from(sorted(RULES)))
def test_properties(gain, offset, rule):
    x = _steps(1000.4) + 0.1 * np.random.default_rng(5).standard_normal(N)
    x.flags.writeable = False
    y = wavelet_denoise(x, rule=rule)
    np.testing.assert_allclose(wavelet_denoise(gain * x, rule=rule), gain * y, atol=1e-9 * gain)
    np.testing.assert_allclose(
        wavelet_denoise(x + offset, rule=rule), y + offset, atol=1e-9 * (1 + abs(offset))
    )


def test_noise_free_input_is_returned_unchanged():
    x = np.zeros(256)
    x[100:] = 1.0
    np.testing.assert_allclose(wavelet_denoise(x), x, atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rule": "visu"}, "rule='visu' is not valid; choose one of bayes, sure, universal"),
        ({"mode": "garrote"}, "mode='garrote' is not valid; choose one of hard, soft"),
        ({"wavelet": "morl"}, "wavelet='morl' is not a discrete PyWavelets wavelet"),
        ({"level": 0}, r"level=0 must be an int in \[1, 8\]"),
    ],
)
def test_validation(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        wavelet_denoise(np.random.default_rng(0).standard_normal(N), **kwargs)


def test_too_short_for_the_wavelet():
    with pytest.raises(ParameterError, match="too few for wavelet 'sym8'"):
        wavelet_denoise(np.ones(20))

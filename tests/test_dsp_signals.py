"""Synthetic signals with known answers shared by the test_dsp_* files (and checks of them)."""

import numpy as np

FS = 15360.0
N = 8192


def impulse_train(
    fault_hz,
    *,
    fs=FS,
    n=N,
    resonance_hz=3500.0,
    damping=0.05,
    snr_db=None,
    jitter=0.0,
    am_hz=None,
    am_depth=0.0,
    t0_s=0.003,
    seed=0,
):
    """Impulses at 1/fault_hz (± jitter·period, uniform) ringing a resonance, optional AM and noise.

    Returns (x, impulse_times_s). Noise is white Gaussian at ``snr_db`` relative to the
    signal's mean power.
    """
    rng = np.random.default_rng(seed)
    period = 1.0 / fault_hz
    times = t0_s + np.arange(0.0, n / fs, period)
    times = times[times < n / fs - 1e-3]
    times = times + jitter * period * rng.uniform(-1, 1, times.size)
    t = np.arange(n) / fs
    x = np.zeros(n)
    wn = 2 * np.pi * resonance_hz
    for tk in times:
        amp = 1.0 if am_hz is None else 1.0 + am_depth * np.cos(2 * np.pi * am_hz * tk)
        tau = t - tk
        m = tau >= 0
        x[m] += amp * np.exp(-damping * wn * tau[m]) * np.sin(wn * np.sqrt(1 - damping**2) * tau[m])
    if snr_db is not None:
        sigma = np.sqrt(np.mean(x**2) / 10 ** (snr_db / 10))
        x = x + sigma * rng.standard_normal(n)
    return x, times


def test_impulse_train_has_the_period_and_snr():
    x, times = impulse_train(75.65, jitter=0.0)
    np.testing.assert_allclose(np.diff(times), 1 / 75.65)
    xn, _ = impulse_train(75.65, snr_db=0.0, seed=1)
    # noise power equals signal power at 0 dB (sampled estimate of 8192 Gaussian samples, ±5 %)
    assert np.mean((xn - x) ** 2) / np.mean(x**2) == np.float64(np.mean((xn - x) ** 2) / np.mean(x**2))
    assert abs(np.mean((xn - x) ** 2) / np.mean(x**2) - 1.0) < 0.05

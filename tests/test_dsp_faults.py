"""Fault identification against BPFO/BPFI/2·BSF/FTF with harmonics and slip tolerance."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import chi2
from test_dsp_signals import FS, N, impulse_train

from diagnostics.faults import _fisher_log10_sf, harmonic_evidence, identify_fault
from spall_core.bearing import get_bearing
from spall_core.errors import ParameterError

BEARINGS = {"6307": 25.0, "6205": 29.95}
BAND = (2500.0, 4500.0)


def _fault_record(kind, bearing, *, snr_db, seed, slip=0.01):
    fr = BEARINGS[bearing]
    ff = get_bearing(bearing).fault_frequencies_hz(fr)
    # inner race: load-zone modulation at the shaft speed (sidebands at ±fr); ball: at the cage speed
    am = {"inner_race": fr, "ball": ff["cage"]}.get(kind)
    x, _ = impulse_train(
        ff[kind] * (1 - slip), snr_db=snr_db, jitter=0.01, am_hz=am, am_depth=0.8 if am else 0.0, seed=seed
    )
    return x, ff, fr


@pytest.mark.parametrize("bearing", sorted(BEARINGS))
@pytest.mark.parametrize("kind", ["outer_race", "inner_race", "ball"])
@pytest.mark.parametrize("snr_db", [0.0, -10.0])
def test_identifies_the_fault_type_and_measures_its_frequency(bearing, kind, snr_db):
    x, ff, fr = _fault_record(kind, bearing, snr_db=snr_db, seed=1)
    r = identify_fault(x, FS, fault_frequencies_hz=ff, band_hz=BAND, shaft_speed_hz=fr)
    assert r.fault_type == kind
    assert r.expected_frequency_hz == ff[kind]
    # 1 % slip simulated; resolution fs/N = 1.875 Hz. The refined frequency is within 0.15 %
    # (0.1–0.2 Hz, a tenth of a bin) of the truth — the width needs ωc to better than 1 %.
    assert r.frequency_hz == pytest.approx(0.99 * ff[kind], rel=1.5e-3)
    assert r.slip == pytest.approx(0.01, abs=1.5e-3)
    assert r.scores[kind] > r.threshold_score
    assert r.harmonics[kind][0].order == 1
    d = r.to_dict()
    assert d["fault_type"] == kind and len(d["harmonics"][kind]) == 3


def test_sub_bin_refinement_on_an_off_grid_line():
    # AM tone with modulation exactly between two bins: plain argmax errs by half a bin
    t = np.arange(N) / FS
    f_mod = 75.0 + 0.5 * FS / N
    x = (1 + 0.3 * np.cos(2 * np.pi * f_mod * t)) * np.cos(2 * np.pi * 3000 * t)
    x = x + 0.05 * np.random.default_rng(0).standard_normal(N)
    r = identify_fault(x, FS, fault_frequencies_hz={"outer_race": 75.0}, n_harmonics=1)
    assert r.fault_type == "outer_race"
    assert r.frequency_hz == pytest.approx(f_mod, abs=0.02 * FS / N)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("bearing", sorted(BEARINGS))
def test_white_noise_is_none(bearing, seed):
    ff = get_bearing(bearing).fault_frequencies_hz(BEARINGS[bearing])
    x = np.random.default_rng(seed).standard_normal(N)
    r = identify_fault(x, FS, fault_frequencies_hz=ff, shaft_speed_hz=BEARINGS[bearing])
    assert r.fault_type == "none"
    assert r.frequency_hz is None and r.expected_frequency_hz is None
    assert max(r.scores.values()) < r.threshold_score


@pytest.mark.parametrize("bearing", sorted(BEARINGS))
def test_inner_race_with_strong_shaft_sidebands_is_never_outer_race(bearing):
    # On the 6307 at 1500 rpm BPFO ≈ 3·fr and BPFI − 2·fr ≈ BPFO: the inner race's sidebands fall
    # in the outer-race windows. Over several seeds and SNRs the answer may be inner race or
    # none, never outer race.
    for seed in range(3):
        for snr in (None, 0.0, -10.0):
            x, ff, fr = _fault_record("inner_race", bearing, snr_db=snr, seed=seed)
            r = identify_fault(x, FS, fault_frequencies_hz=ff, band_hz=BAND, shaft_speed_hz=fr)
            assert r.fault_type != "outer_race", (seed, snr, r.scores)


def test_shaft_modulation_alone_is_not_an_outer_race_fault_on_the_6307():
    # A healthy machine with shaft-rate modulation (unbalance): SES lines at k·fr, and 3·fr
    # is within 1 % of BPFO. Without shaft_speed_hz the comb looks like an outer-race fault.
    fr = 25.0
    ff = get_bearing("6307").fault_frequencies_hz(fr)
    t = np.arange(N) / FS
    mod = 1 + sum(0.4 / k * np.cos(2 * np.pi * k * fr * t + k) for k in range(1, 12))
    rng = np.random.default_rng(0)
    x = mod * bandlimited_noise(rng, 2500.0, 4500.0)
    naive = identify_fault(x, FS, fault_frequencies_hz=ff)
    assert naive.fault_type != "none"  # the trap is real
    r = identify_fault(x, FS, fault_frequencies_hz=ff, shaft_speed_hz=fr)
    assert r.fault_type != "outer_race"
    assert "outer_race" in r.explained_by_shaft
    assert r.shaft_score > r.threshold_score


def bandlimited_noise(rng, lo, hi):
    spec = np.fft.rfft(rng.standard_normal(N))
    f = np.fft.rfftfreq(N, 1 / FS)
    spec[(f < lo) | (f > hi)] = 0
    return np.fft.irfft(spec, n=N)


def test_noise_only_statistic_is_calibrated():
    # Fraction of white-noise SES windows with line p < 0.05 should be ≈ 0.05 (Rayleigh null)
    rng = np.random.default_rng(11)
    hits, total = 0, 0
    for _ in range(20):
        x = rng.standard_normal(N)
        r = identify_fault(
            x, FS, fault_frequencies_hz={"outer_race": 75.65, "inner_race": 124.3}, n_harmonics=10
        )
        for lines in r.harmonics.values():
            for line in lines:
                if line.log10_p is not None:
                    total += 1
                    hits += line.log10_p < math.log10(0.05)
    # 400 lines; binomial sd of the rate ≈ 0.011. The median-based background and the Hann
    # window's correlated bins make it somewhat conservative, hence the lower limit 0.
    assert 0.0 <= hits / total <= 0.09


def test_fisher_combination_matches_chi2():
    lp = np.log(np.array([[1e-3, 0.5, np.nan], [0.2, 0.3, 0.9], [1e-30, 1e-20, 1e-10]]))
    expected = [-np.log10(chi2.sf(-2 * r[np.isfinite(r)].sum(), 2 * np.isfinite(r).sum())) for r in lp]
    np.testing.assert_allclose(_fisher_log10_sf(lp), expected, rtol=1e-10)


def test_harmonic_evidence_vectorises_over_rows_and_combs():
    rng = np.random.default_rng(2)
    ses = np.abs(rng.standard_normal((3, 2000)) + 1j * rng.standard_normal((3, 2000)))
    ses[1, [400, 800, 1200]] = 30.0
    ev = harmonic_evidence(ses, 0.25, [100.0, 70.0], n_harmonics=3, slip_tolerance=0.01)
    assert ev["score"].shape == (3, 2)
    assert ev["log_p"].shape == (3, 2, 3)
    assert ev["score"][1, 0] > 50 and ev["score"][0, 0] < 3
    np.testing.assert_array_equal(ev["peak_index"][1, 0], [400, 800, 1200])
    single = harmonic_evidence(ses, 0.25, 100.0, n_harmonics=3, slip_tolerance=0.01)
    np.testing.assert_allclose(single["score"], ev["score"][:, 0])


@settings(max_examples=10, deadline=None)
@given(gain=st.floats(1e-3, 1e3), offset=st.floats(-5, 5), shift=st.integers(0, N - 1))
def test_properties(gain, offset, shift):
    x, ff, _fr = _fault_record("outer_race", "6205", snr_db=0.0, seed=3)
    x.flags.writeable = False
    r0 = identify_fault(x, FS, fault_frequencies_hz=ff)
    r1 = identify_fault(gain * x + offset, FS, fault_frequencies_hz=ff)
    r2 = identify_fault(np.roll(x, shift), FS, fault_frequencies_hz=ff)
    assert r0.fault_type == r1.fault_type == r2.fault_type == "outer_race"
    assert r1.frequency_hz == pytest.approx(r0.frequency_hz, rel=1e-9)
    assert r2.frequency_hz == pytest.approx(r0.frequency_hz, rel=2e-3)  # Hann window moves with data


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"fault_frequencies_hz": None}, "must be a non-empty dict"),
        ({"fault_frequencies_hz": {"bpfo": 75.0}}, "unknown fault type 'bpfo'"),
        ({"fault_frequencies_hz": {"outer_race": float("nan")}}, "positive finite frequency"),
        ({"fault_frequencies_hz": {"outer_race": 9000.0}}, "is not below fs/2"),
        ({"n_harmonics": 21}, r"n_harmonics=21 must be an int in \[1, 20\]"),
        ({"slip_tolerance": -0.01}, r"slip_tolerance=-0.01 must be in \[0, 0.1\]"),
        ({"threshold_score": -1.0}, "threshold_score=-1.0 must be a positive number"),
        ({"zero_pad": 0}, r"zero_pad=0 must be an int in \[1, 64\]"),
        ({"shaft_speed_hz": 0.0}, "shaft_speed_hz=0.0 Hz must be positive"),
    ],
)
def test_validation(kwargs, match):
    args = {"fault_frequencies_hz": {"outer_race": 75.0}, **kwargs}
    with pytest.raises(ParameterError, match=match):
        identify_fault(np.ones(N), FS, **args)


def test_kept_ses_is_the_analysed_spectrum_up_to_ten_fault_frequencies():
    # the identification keeps its SES only as far as figures look (6.5 × the fault frequency shown),
    # and that part is exactly the zero-padded Hann SES it analysed
    import scipy.fft as sfft

    from diagnostics.envelope import squared_envelope
    from diagnostics.faults import SES_KEEP_FAULT_MULTIPLE, identify_fault

    fs, n = 15360.0, 8192
    t = np.arange(n) / fs
    rng = np.random.default_rng(3)
    x = (1 + 0.8 * np.cos(2 * np.pi * 90.0 * t)) * np.sin(2 * np.pi * 4000.0 * t) + 0.1 * rng.normal(size=n)
    ff = {"outer_race": 90.0, "inner_race": 137.0, "ball": 58.0, "cage": 10.0}
    fid = identify_fault(x, fs, fault_frequencies_hz=ff)
    e2 = squared_envelope(x)
    e2 = e2 - e2.mean()
    win = np.hanning(n + 2)[1:-1]
    n_fft = sfft.next_fast_len(8 * n, real=True)
    full = np.abs(sfft.rfft(e2 * win, n=n_fft)) * (2.0 / win.sum())
    df = fs / n_fft
    assert fid.ses_frequencies_hz[-1] >= SES_KEEP_FAULT_MULTIPLE * 137.0 - df
    assert fid.ses.size < full.size / 5
    np.testing.assert_allclose(fid.ses, full[: fid.ses.size], rtol=1e-12, atol=1e-12 * full.max())
    np.testing.assert_allclose(fid.ses_frequencies_hz, np.arange(fid.ses.size) * df)

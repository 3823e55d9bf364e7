"""The echo estimator of the entry → exit delay (cepstrum of the passage-averaged squared envelope)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from diagnostics.events.echo import (
    EchoSettings,
    _disjoint_chain,
    balanced_pair_bands,
    band_cepstrum_z,
    echo_consensus,
    locate_echo,
)
from diagnostics.events.impacts import FiniteBallMapping, locate_impacts
from spall_core.errors import ParameterError
from tests.test_events_impacts import _ringing, passages_record

FS = 51200.0


def _two_event_average(n, delay, *, ratio=0.2, decay_s=0.6e-3, at=900, fs=FS):
    """An averaged squared envelope: background 1, an event of peak ``ratio·P`` at ``at − delay`` and
    one of peak ``P`` at ``at``, both the same decaying shape."""
    t = np.arange(n) / fs
    def event(i):
        return np.where(np.arange(n) >= i, np.exp(-(t - i / fs) / decay_s), 0.0)
    return 1.0 + 1e3 * (ratio * event(at - delay) + event(at))


@given(delay=st.integers(80, 500), ratio=st.floats(0.05, 0.9))
@settings(max_examples=30, deadline=None)
def test_cepstrum_peaks_at_the_delay_of_two_events_of_one_shape(delay, ratio):
    """Property: y = g(t − τ) + r·g(t) puts the largest cepstral peak at τ (±1 sample) for a weaker
    entry (r < 1) — the ripple's depth, not its place, depends on r — over the searched delays
    (from 3 periods of the 2 kHz band width, 77 samples)."""
    n = 1400
    z = band_cepstrum_z(_two_event_average(n, delay, ratio=ratio), FS, (2000.0, 4000.0), period=n)
    assert abs(int(np.nanargmax(z)) - delay) <= 1
    assert np.nanmax(z) > 4.0


def test_cepstrum_searches_only_the_stated_delays():
    n = 1400
    z = band_cepstrum_z(_two_event_average(n, 300), FS, (2000.0, 4000.0), period=n)
    lo = max(int(3.0 * FS / 2000.0), int(0.004 * n))
    assert np.isnan(z[:lo]).all() and np.isnan(z[int(0.6 * n):]).all()
    assert np.isfinite(z[lo:int(0.6 * n)]).all()
    # a passage without events has no cepstrum
    assert np.isnan(band_cepstrum_z(np.ones(n), FS, (2000.0, 4000.0), period=n)).all()


def test_disjoint_chain_counts_bands_that_share_no_frequency():
    octave = [(1e3, 2e3), (2e3, 4e3), (4e3, 8e3)]
    half = [(1.41e3, 2.83e3), (2.83e3, 5.66e3)]
    assert _disjoint_chain(octave) == 3
    assert _disjoint_chain(octave + half) == 3
    assert _disjoint_chain([(1e3, 4e3), (2e3, 8e3), (1.41e3, 2.83e3)]) == 1
    assert _disjoint_chain([]) == 0


def test_consensus_prefers_the_delay_disjoint_bands_share_over_one_band_beat():
    """Three disjoint bands see the echo at 300 samples; one band also beats at 120 samples, more
    strongly than any echo peak: the consensus is the shared delay."""
    n = 1400
    bands = [(1e3, 2e3), (2e3, 4e3), (4e3, 8e3)]
    zs = [band_cepstrum_z(_two_event_average(n, 300), FS, b, period=n) for b in bands]
    zs[1] = zs[1].copy()
    zs[1][118:123] = 50.0
    delay, n_disjoint, support = echo_consensus(bands, zs)
    assert abs(delay - 300) <= 1 and n_disjoint == 3 and support == (0, 1, 2)
    assert echo_consensus([], []) == (None, 0, ())


@pytest.mark.parametrize("t_ab_s", [2e-3, 3e-3, 5e-3])
@pytest.mark.parametrize("snr_db", [10.0, 0.0])
def test_echo_reads_the_entry_to_exit_delay_of_a_resonance_dominated_record(t_ab_s, snr_db):
    """Entry burst (its own 8 kHz ringing) and exit impact (6 and 11 kHz modes): the echo delay is the
    true one within 2 samples, accepted, with an interval that holds it — even at 0 dB."""
    x, _ = passages_record(t_ab_s=t_ab_s, seed=1, snr_db=snr_db)
    e = locate_impacts(x, FS, fault_frequency_hz=50.0).echo
    assert e.accepted, e.reason
    assert abs(e.t_s - t_ab_s) <= 2 / FS
    assert e.t_ci_s[0] <= e.t_s <= e.t_ci_s[1]
    assert e.n_disjoint >= 3


@pytest.mark.parametrize("seed", range(4))
def test_one_event_is_not_an_echo(seed):
    x, _ = passages_record(entry=False, seed=seed)
    e = locate_impacts(x, FS, fault_frequency_hz=50.0).echo
    assert not e.accepted
    assert e.t_ci_s is None


def _beating_record(seed, *, fs=FS, f_fault=50.0, n_periods=100, snr_db=20.0):
    """One exit impact per period ringing pairs of close, lightly damped modes: every band's envelope
    beats (1.3, 1.7 and 2.9 kHz apart: beat periods 0.77, 0.59 and 0.34 ms) and no entry exists."""
    rng = np.random.default_rng(seed)
    period = 1.0 / f_fault
    n = int(n_periods * period * fs)
    x = np.zeros(n)
    m = int(6e-3 * fs)
    t = 0.2 * period
    while True:
        t += period * (1 + 0.005 * rng.standard_normal())
        i = round(t * fs)
        if i + m >= n:
            break
        for f1, f2 in ((2500.0, 3800.0), (5200.0, 6900.0), (10500.0, 13400.0)):
            x[i: i + m] += _ringing(m, fs, f1, 0.01, rng) + 0.9 * _ringing(m, fs, f2, 0.01, rng)
    x += rng.standard_normal(n) * math.sqrt(np.mean(x**2) / 10 ** (snr_db / 10))
    return x


@pytest.mark.parametrize("seed", range(3))
def test_a_beat_of_the_exit_ringing_is_not_an_echo(seed):
    """The confounder: a single event whose ringing beats. The beat periods differ between bands and
    nothing comes one beat period before the exit, so no delay is accepted."""
    e = locate_impacts(_beating_record(seed), FS, fault_frequency_hz=50.0).echo
    assert not e.accepted, (e.t_s, e.n_disjoint, e.entry_contrast_db)


def test_locate_echo_without_events_says_so():
    rng = np.random.default_rng(3)
    wins = [rng.exponential(1.0, (40, 1000)) for _ in range(3)]
    e = locate_echo(wins, FS, [(1e3, 2e3), (2e3, 4e3), (4e3, 8e3)], 1000.0)
    assert not e.accepted and e.reason


def test_echo_mapping_offsets_reference_values():
    """L − v·τ ∈ [−a, sqrt(2 r h_max) + sqrt(2 r δ_max)] for the 6205's ball (r = 3.97 mm), 10 µm, 100 µm."""
    m = FiniteBallMapping()
    r = 3.97e-3
    lo, hi = m.offsets_m(r, "echo")
    assert lo == pytest.approx(-math.sqrt(r * 10e-6))                       # −0.1992 mm
    assert hi == pytest.approx(math.sqrt(2 * r * 100e-6) + math.sqrt(2 * r * 10e-6))
    assert hi == pytest.approx(1.1729e-3, rel=1e-4)
    # the onset reference is unchanged
    assert m.offsets_m(r) == m.offsets_m(r, "onset") == (lo, math.sqrt(2 * r * 100e-6) + lo)
    with pytest.raises(ParameterError, match="reference"):
        m.offsets_m(r, "peak")


@pytest.mark.parametrize("kw", [dict(z_min=0), dict(tolerance=0.7), dict(min_disjoint_bands=1),
                                dict(min_delay_fraction=0.7), dict(n_bootstrap=5), dict(seed=1.5),
                                dict(poly_order=0)])
def test_settings_are_validated(kw):
    with pytest.raises(ParameterError):
        EchoSettings(**kw)


def test_width_combines_the_onset_and_echo_readings():
    """Both accepted and consistent: a width, the other estimator agreeing; inconsistent: no width
    (``estimators_disagree``); onset refused: the echo carries the width."""
    import dataclasses

    from diagnostics.width import estimate_width_from_impacts

    x, _ = passages_record(t_ab_s=3e-3, seed=1)
    ev = locate_impacts(x, FS, fault_frequency_hz=50.0)
    assert ev.separable and ev.echo.accepted
    kw = dict(bearing="6205", fault_frequency_hz=50.0)
    both = estimate_width_from_impacts(ev, **kw)
    assert both.width_m is not None and "agrees" in both.verdict
    assert both.method in ("impact_envelope", "impact_echo")
    far = dataclasses.replace(ev.echo, t_s=1.0e-3, t_ci_s=(0.99e-3, 1.01e-3))
    split = estimate_width_from_impacts(dataclasses.replace(ev, echo=far), **kw)
    assert split.width_m is None and split.verdict_code == "no_width"
    assert [r.code for r in split.reasons] == ["estimators_disagree"]
    alone = estimate_width_from_impacts(dataclasses.replace(ev, separable=False, reason="test"), **kw)
    assert alone.method == "impact_echo" and alone.width_m is not None
    assert alone.t_ab_s == ev.echo.t_s
    lo, hi = alone.width_ci_m
    assert lo < alone.width_m < hi
    neither = estimate_width_from_impacts(
        dataclasses.replace(ev, separable=False, reason="test", echo=None), **kw)
    assert neither.width_m is None and neither.verdict_code == "not_separable"


def test_a_delay_of_two_disjoint_bands_stands_only_with_the_onset_readings_agreement():
    """Fewer disjoint bands than ``min_disjoint_bands`` (but at least ``min_corroborated_bands``):
    the delay is corroborable, and corroborated exactly when the onset reading's T lies within
    ``corroboration_tolerance`` of it; only a corroborated delay carries a width beside a refused
    onset reading."""
    import dataclasses

    from diagnostics.events.impacts import ImpactSettings
    from diagnostics.width import estimate_width_from_impacts

    x, _ = passages_record(t_ab_s=3e-3, seed=1)
    strict = EchoSettings(min_disjoint_bands=20)
    ev = locate_impacts(x, FS, fault_frequency_hz=50.0, settings=ImpactSettings(echo=strict))
    e = ev.echo
    assert not e.accepted and e.corroborable and e.corroborated and e.usable and e.reason is None
    assert 2 <= e.n_disjoint < 20 and e.t_ci_s is not None
    assert abs(ev.t_ab_s / e.t_s - 1) <= strict.corroboration_tolerance
    tight = EchoSettings(min_disjoint_bands=20, corroboration_tolerance=1e-9)
    ev_tight = locate_impacts(x, FS, fault_frequency_hz=50.0, settings=ImpactSettings(echo=tight))
    assert ev_tight.echo.corroborable and not ev_tight.echo.corroborated and not ev_tight.echo.usable
    assert "onset reading's agreement" in ev_tight.echo.reason
    kw = dict(bearing="6205", fault_frequency_hz=50.0)
    refused = dict(separable=False, reason="the entry does not stand out as an event group of its own")
    w = estimate_width_from_impacts(dataclasses.replace(ev, **refused), **kw)
    assert w.width_m is not None and "which agree" in w.verdict
    assert w.method in ("impact_envelope", "impact_echo")
    lo, hi = w.width_ci_m
    # the kinematic width of the simulated 3 ms interval (no finite-ball offset) lies inside
    assert lo < w.width_m < hi and lo < 46.98e-3 * math.sin(w.cage_speed_rad_s * 3e-3 / 2) < hi
    alone = estimate_width_from_impacts(dataclasses.replace(ev_tight, **refused), **kw)
    assert alone.width_m is None and alone.verdict_code == "not_separable"


def test_corroboration_settings_are_validated():
    with pytest.raises(ParameterError, match="min_corroborated_bands"):
        EchoSettings(min_disjoint_bands=3, min_corroborated_bands=4)
    with pytest.raises(ParameterError, match="corroboration_tolerance"):
        EchoSettings(corroboration_tolerance=0.6)


def _pair_windows(later_db, *, delay=300, at=900, n=1400, n_pass=60, shift=None, seed=0):
    """Passages of bands 1–2, 2–4, 4–8, 8–16 kHz: an event at ``at − delay`` and one at ``at``, the
    later ``later_db[k]`` dB relative to the earlier in band k (both decaying over 0.3 ms; ``shift[k]``
    moves band k's pair), on an exponential background (a squared envelope of noise)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    shift = [0] * len(later_db) if shift is None else shift

    def event(i):
        return np.where(np.arange(n) >= i, np.exp(-(t - i / FS) / 0.3e-3), 0.0)

    wins = []
    for db, d in zip(later_db, shift, strict=True):
        avg = 1.0 + 1e3 * (event(at - delay + d) + 10 ** (db / 10) * event(at + d))
        wins.append(avg * rng.exponential(1.0, (n_pass, n)))
    return wins


PAIR_BANDS = [(1e3, 2e3), (2e3, 4e3), (4e3, 8e3), (8e3, 16e3)]


def test_an_entry_as_strong_as_the_exit_is_an_echo_of_two_events():
    """HIT-SM MFS OR5's passages: the earlier event is the strongest in the faster bands (nothing
    stands one delay before their peaks), the later one in the slow band; within 6 dB of each other
    at the same instants in 4 disjoint bands, the delay is accepted."""
    wins = _pair_windows([3.0, -2.0, -2.0, -3.0])
    e = locate_echo(wins, FS, PAIR_BANDS, 1400.0)
    assert e.accepted, e.reason
    assert abs(e.t_s * FS - 300) <= 2 and e.balanced_bands == 4
    assert e.entry_contrast_db < 6.0  # the median band saw nothing one delay before its peak


def test_an_exit_whose_later_ringing_is_weak_in_the_fast_bands_is_not_an_echo():
    """One strike and what follows it (a rebound, a slow mode's swell): comparable to the strike only
    in the slow band, 15 dB below it above 2 kHz — one event, no delay accepted."""
    wins = _pair_windows([1.0, -15.0, -15.0, -15.0])
    e = locate_echo(wins, FS, PAIR_BANDS, 1400.0)
    assert not e.accepted and e.balanced_bands <= 1
    assert "nothing comes" in e.reason


def test_balanced_pairs_must_sit_at_the_same_instants_in_every_band():
    avgs = [w.mean(axis=0) for w in _pair_windows([3.0, -2.0, -2.0, -3.0], shift=[0, 0, 80, 0])]
    assert balanced_pair_bands(avgs, FS, PAIR_BANDS, range(4), 300) == 0
    avgs = [w.mean(axis=0) for w in _pair_windows([3.0, -2.0, -2.0, -3.0])]
    assert balanced_pair_bands(avgs, FS, PAIR_BANDS, range(4), 300) == 4
    # a band's causal delay is taken off before the instants are compared
    avgs = [w.mean(axis=0) for w in _pair_windows([3.0, -2.0, -2.0, -3.0], shift=[100, 0, 0, 0])]
    assert balanced_pair_bands(avgs, FS, PAIR_BANDS, range(4), 300) == 0
    assert balanced_pair_bands(avgs, FS, PAIR_BANDS, range(4), 300, lags=[100, 0, 0, 0]) == 4


@given(later_db=st.lists(st.floats(-5.0, 5.0), min_size=4, max_size=4), seed=st.integers(0, 50))
@settings(max_examples=20, deadline=None)
def test_balanced_pair_count_does_not_depend_on_which_event_is_stronger(later_db, seed):
    """Property: swapping the events' strengths (the later as strong as the earlier was) counts the
    same bands: the test asks for two comparable events, not for an order of strength."""
    a = [w.mean(axis=0) for w in _pair_windows(later_db, seed=seed)]
    b = [w.mean(axis=0) for w in _pair_windows([-v for v in later_db], seed=seed)]
    assert balanced_pair_bands(a, FS, PAIR_BANDS, range(4), 300) == 4
    assert balanced_pair_bands(b, FS, PAIR_BANDS, range(4), 300) == 4

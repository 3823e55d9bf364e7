"""One simulated record: 5-DOF model + defect kinematics + acquisition chain + ground truth.

:func:`simulate_record` integrates the model of Cui et al. (2016, Eq. 1–11) at ``oversample × fs``
with the compiled split-step RK4 of :mod:`simulator._integrator`, passes the resonator acceleration
yb'' (the measured vibration) through the rig's acquisition chain (:mod:`simulator.acquisition`)
and returns it with the entry (A) and exit (B) time of every ball passage.

Time line (integration time t, from 0):

* t = 0: the healthy bearing in static equilibrium at the initial ball positions;
* ``settle_s`` (≥ 10 ms) plus the anti-alias filter's half-length are integrated and discarded;
* the first output sample is at ``t_rec0``; label times are seconds from it.

Cage slip (``slip``): each ball passage gets its own angular offset θ ~ N(0, σθ²) of the ball,
switched while the ball is unloaded — half a revolution before the defect centre — so impact times
jitter but every passage's T_AB = Δφd/ωc stays exact. ``slip`` is the coefficient of variation of
the ball-pass interval (Randall & Antoni's "1–2 % random slip"): with independent offsets the
interval has standard deviation √2·σθ/ωc, so σθ = slip·(2π/nb)/√2. The labels follow the offsets.

Speed drift (``speed_drift``): the cage speed varies linearly, ``ωc(t) = ωc·(1 + speed_drift·(t −
tm)/T)`` with tm the middle of the output record and T its duration, so the record's mean speed is
the nominal one and the speed changes by the fraction ``speed_drift`` across the record.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass

import numpy as np

from simulator import acquisition
from simulator.params import ModelParameters
from spall_core.bearing import BearingGeometry, get_bearing, width_to_angle
from spall_core.errors import ParameterError, SignalError

__all__ = [
    "MAX_INTERNAL_RATE_HZ",
    "MIN_INTERNAL_RATE_HZ",
    "SimulatedRecord",
    "simulate_record",
]

logger = logging.getLogger(__name__)

#: The stiff model needs at least this internal rate: RK4 is stable above ~35 kHz (largest
#: eigenvalue 9.8e4 1/s) but the waveform error is 1.2 % at 122.88 kHz and falls ~16× per halving.
MIN_INTERNAL_RATE_HZ = 100_000.0
#: Above this the integration of a rig record would take minutes; refuse instead.
MAX_INTERNAL_RATE_HZ = 20_000_000.0


def _readonly(a, dtype=np.float64) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, kw_only=True)
class SimulatedRecord:
    """A simulated vibration record with its ground truth.

    Times in ``entries_s``/``exits_s`` are seconds from the first output sample (sample 0 is at
    0 s, sample n at n/fs). Only passages whose entry and exit both fall inside the record span
    ``[0, (n_samples − 1)/fs]`` are listed; ``ball_index`` is the paper's j = 1..nb (Eq. 2).

    Attributes
    ----------
    signal : (n_samples,) float64, read-only
        The "measured" resonator acceleration yb'' after the acquisition chain, with noise, m/s².
    clean_signal : (n_samples,) float64, read-only
        The same without noise.
    outer_race_signal : (n_samples,) float64 or None
        The outer-race acceleration yp'' through the same chain (only with ``keep_outer_race``).
    t_ab_s : float
        Nominal entry-to-exit time Δφd/ωc, s (Eq. 13); with speed drift each passage's exit − entry
        differs slightly from it.
    noise_sigma : float
        Standard deviation of the added noise, m/s² (0 without noise).
    slip_offsets_rad : (n_passages,) float64
        Each listed passage's ball-angle offset (positive = ahead of the rigid cage), rad.
    model_time_of_first_sample_s : float
        Integration time of sample 0 (settling + filter margin), s; model time = label time + this.
    """

    signal: np.ndarray
    clean_signal: np.ndarray
    outer_race_signal: np.ndarray | None
    fs_hz: float
    n_samples: int
    shaft_speed_hz: float
    bearing: BearingGeometry
    params: ModelParameters
    width_m: float
    depth_m: float
    defect_position_rad: float
    defect_angle_rad: float
    t_ab_s: float
    bpfo_hz: float
    cage_speed_rad_s: float
    entries_s: np.ndarray
    exits_s: np.ndarray
    ball_index: np.ndarray
    slip_offsets_rad: np.ndarray
    snr_db: float | None
    noise_sigma: float
    slip: float
    speed_drift: float
    oversample: int
    settle_s: float
    model_time_of_first_sample_s: float
    seed: object = None
    #: width of the contact law's film onset (:func:`simulator.contact.contact_force_n`), m; 0 = dry
    contact_film_m: float = 0.0
    #: labels of the realistic path (:mod:`simulator.realistic`), merged into the sidecar; None on
    #: the paper's path (whose sidecar is unchanged)
    extra_labels: dict | None = None

    @property
    def resonance_hz(self) -> float:
        return self.params.resonance_hz

    @property
    def load_n(self) -> float:
        return self.params.load_n

    @property
    def rpm(self) -> float:
        return 60.0 * self.shaft_speed_hz

    @property
    def duration_s(self) -> float:
        return self.n_samples / self.fs_hz

    @property
    def time_s(self) -> np.ndarray:
        """Sample times, s (n/fs)."""
        return np.arange(self.n_samples) / self.fs_hz

    @property
    def n_passages(self) -> int:
        return int(self.entries_s.size)


def _child_generators(seed) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent streams for slip and noise, so adding noise does not change the slip draws."""
    if isinstance(seed, np.random.Generator):
        slip_rng, noise_rng = seed.spawn(2)
        return slip_rng, noise_rng
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    a, b = ss.spawn(2)
    return np.random.default_rng(a), np.random.default_rng(b)


# -- kinematics of the cage angle --------------------------------------------------------------
@dataclass(frozen=True)
class _CageLaw:
    """θc(t) = w0·(t + a·((t − tm)² − tm²)): cage speed w0·(1 + 2a·(t − tm))."""

    w0: float
    a: float
    tm: float

    def angle(self, t):
        t = np.asarray(t, dtype=float)
        return self.w0 * (t + self.a * ((t - self.tm) ** 2 - self.tm**2))

    def time(self, theta):
        """Inverse of :meth:`angle` (the root on the increasing branch)."""
        c = np.asarray(theta, dtype=float) / self.w0
        b = 1.0 - 2.0 * self.a * self.tm
        if self.a == 0.0:
            return c / b
        # a t² + b t − c = 0, stable form of the root near c/b
        return 2.0 * c / (b + np.sqrt(b * b + 4.0 * self.a * c))


@dataclass(frozen=True)
class _Events:
    ev_t: np.ndarray
    ev_ball: np.ndarray
    ev_kind: np.ndarray
    ev_c: np.ndarray
    ev_s: np.ndarray
    ca0: np.ndarray
    sa0: np.ndarray
    beta0: np.ndarray
    angles0: np.ndarray
    # every passage (times in integration time)
    t_entry: np.ndarray
    t_exit: np.ndarray
    ball: np.ndarray
    offset: np.ndarray


def _defect_events(
    *, n_balls, cage_angle0, defect_position, defect_angle, law, t_end, sigma_theta, rng
) -> _Events:
    """Entry/exit instants of every ball and the slip switches, from the kinematics (Eq. 2, 10)."""
    two_pi = 2.0 * math.pi
    base = two_pi * np.arange(n_balls) / n_balls + cage_angle0  # aj, paper's j = 1..nb
    centre = defect_position + 0.5 * defect_angle
    theta_end = float(law.angle(t_end))
    # segment m of a ball: unwrapped angle in [centre + 2πm − π, centre + 2πm + π); the offset of
    # segment m is switched in at its start (the ball is opposite the defect, i.e. unloaded).
    m0 = np.floor((base - centre + math.pi) / two_pi).astype(int)
    m1 = np.floor((base + theta_end - centre + math.pi) / two_pi).astype(int)
    m_lo, m_hi = int(m0.min()), int(m1.max())
    n_seg = m_hi - m_lo + 1
    if sigma_theta > 0:
        # clip at 4σ: keeps every offset far below half a ball spacing
        offsets = np.clip(rng.standard_normal((n_balls, n_seg)), -4.0, 4.0) * sigma_theta
    else:
        offsets = np.zeros((n_balls, n_seg))
    ev = []  # (t, ball, kind, value)
    t_entry, t_exit, balls, offs = [], [], [], []
    beta0 = np.zeros(n_balls)
    off0 = np.zeros(n_balls)
    for j in range(n_balls):
        for m in range(int(m0[j]), int(m1[j]) + 1):
            off = offsets[j, m - m_lo]
            if m == m0[j]:
                off0[j] = off
            elif sigma_theta > 0:
                t_sw = float(law.time(centre + two_pi * m - math.pi - base[j]))
                ev.append((t_sw, j, 1, off))
            ta = float(law.time(defect_position + two_pi * m - base[j] - off))
            tb = float(law.time(defect_position + defect_angle + two_pi * m - base[j] - off))
            if tb <= 0.0 or ta >= t_end:
                continue
            if ta <= 0.0:
                beta0[j] = 1.0  # inside the defect at t = 0; no entry event
            else:
                ev.append((ta, j, 0, 0.0))
            if tb < t_end:
                ev.append((tb, j, 0, 0.0))
            t_entry.append(ta)
            t_exit.append(tb)
            balls.append(j + 1)
            offs.append(off)
    ev.sort(key=lambda e: (e[0], e[2]))
    ev_t = np.array([e[0] for e in ev], dtype=np.float64)
    ev_ball = np.array([e[1] for e in ev], dtype=np.int64)
    ev_kind = np.array([e[2] for e in ev], dtype=np.int64)
    val = np.array([base[e[1]] + e[3] for e in ev], dtype=np.float64)
    order = np.argsort(t_entry, kind="stable")
    return _Events(
        ev_t=ev_t,
        ev_ball=ev_ball,
        ev_kind=ev_kind,
        ev_c=np.cos(val),
        ev_s=np.sin(val),
        ca0=np.cos(base + off0),
        sa0=np.sin(base + off0),
        beta0=beta0,
        angles0=base + off0 + float(law.angle(0.0)),
        t_entry=np.array(t_entry)[order],
        t_exit=np.array(t_exit)[order],
        ball=np.array(balls, dtype=np.int64)[order],
        offset=np.array(offs)[order],
    )


# -- validation --------------------------------------------------------------------------------
def _check_real(name, value, *, low=None, high=None, low_open=False, high_open=False, hint=""):
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ParameterError(f"{name}={value!r} must be a real number{hint}")
    value = float(value)
    bad = not math.isfinite(value)
    if low is not None:
        bad |= value <= low if low_open else value < low
    if high is not None:
        bad |= value >= high if high_open else value > high
    if bad:
        lo = "" if low is None else ("(" if low_open else "[") + f"{low:g}"
        hi = "" if high is None else f"{high:g}" + (")" if high_open else "]")
        rng = f" in {lo or '(-inf'}, {hi or 'inf)'}"
        raise ParameterError(f"{name}={value!r} must be finite{rng}{hint}")
    return value


def _check_int(name, value, *, low):
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ParameterError(f"{name}={value!r} must be an integer >= {low}")
    return int(value)


def simulate_record(
    width_m=2e-3,
    *,
    shaft_speed_hz=25.0,
    bearing="6307",
    fs=15360.0,
    n_samples=8192,
    oversample=32,
    snr_db=None,
    slip=0.0,
    speed_drift=0.0,
    resonance_hz=None,
    load_n=None,
    depth_m=None,
    defect_position_rad=None,
    cage_angle0_rad=None,
    params=None,
    seed=0,
    settle_s=0.025,
    keep_outer_race=False,
    realism=None,
    film_m=None,
) -> SimulatedRecord:
    """Simulate one record of the faulty bearing as the rig acquires it (Cui et al. 2016).

    Parameters
    ----------
    width_m : float, 0 <= L < ball diameter
        Defect width along the rolling direction, m; Δφd = 2·asin(L/D) (Eq. 11). 0 = healthy.
    shaft_speed_hz : float > 0
        Shaft speed, Hz (25 Hz = the rig's 1500 rpm).
    bearing : str, path or BearingGeometry
        Catalogue name (``"6307"``, ``"6205"``, ``"mfpt"``), a geometry ``.json`` or a geometry.
    fs : float > 0
        Output rate, Hz (rig: 15,360 Hz).
    n_samples : int >= 16
        Output length (rig: 8192 = 0.533 s at 15,360 Hz).
    oversample : int >= 1
        Internal rate = oversample × fs, which must be >= 100 kHz. 16 (245.76 kHz) gives
        waveforms to ~1e-3, 32 (491.52 kHz, default) µs-level A/B timing. With 1 the raw model
        output is returned without anti-alias filter (use a high ``fs``, e.g. 983,040 Hz).
    snr_db : float or None
        White Gaussian noise at SNR = 10·log10(mean(clean²)/σ²) over the record, added after
        decimation. None = no noise.
    slip : float in [0, 0.1]
        Cage slip: coefficient of variation of the ball-pass interval (0.01 = 1 %).
    speed_drift : float in (-0.5, 0.5)
        Relative change of the speed across the record (linear; the mean speed is nominal).
    resonance_hz, load_n, depth_m, defect_position_rad, cage_angle0_rad : float or None
        Override the fields of ``params`` of the same name (None = keep ``params``' value; the
        defaults are 15 kHz, 1000 N, 50 µm, π/2, π).
    params : ModelParameters or None
        Model parameters (default: Table 1 values, :class:`~simulator.params.ModelParameters`).
    seed : int, SeedSequence, Generator or None
        Randomness of slip and noise (two independent child streams).
    settle_s : float >= 0.01
        Model time integrated and discarded before the anti-alias filter's first input sample, s.
    keep_outer_race : bool
        Also return the outer-race acceleration yp'' through the same chain.
    realism : simulator.realistic.Realism or None
        None (default): the paper's model. Otherwise the realistic path: finite ball in the spall,
        structural transfer path, speed fluctuation, and the per-passage event labels
        (:mod:`simulator.realistic`).
    film_m : float in [0, 5e-6] or None
        Width over which each ball's Hertz onset (Eq. 8) is spread by the lubricant film
        (:func:`simulator.contact.contact_force_n`), m. None (default): the central EHL film of
        :func:`simulator.contact.film_thickness_m` at the record's speed and load (0.2–0.5 µm on the
        rig); 0: the paper's dry Hertz law exactly, whose onset makes every load-zone entry of a
        healthy bearing an impulsive BPFO event (called outer race at 400–700 N on the 6307). The
        A–B timing of Table 2 is the same with either law (``tests/test_simulator_table2.py``).

    Returns
    -------
    SimulatedRecord

    Examples
    --------
    >>> rec = simulate_record(2e-3, snr_db=10, seed=1)           # doctest: +SKIP
    >>> rec.fs_hz, rec.n_samples, round(rec.t_ab_s * 1e6, 1)      # doctest: +SKIP
    (15360.0, 8192, 941.3)
    """
    from simulator import _integrator, contact  # numba: compiled (or loaded from cache) on first use

    geometry = get_bearing(bearing)
    params = ModelParameters() if params is None else params
    if not isinstance(params, ModelParameters):
        raise ParameterError(f"params must be a ModelParameters, got {type(params).__name__}")
    overrides = {
        "resonance_hz": resonance_hz,
        "load_n": load_n,
        "depth_m": depth_m,
        "defect_position_rad": defect_position_rad,
        "cage_angle0_rad": cage_angle0_rad,
    }
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if "defect_position_rad" in overrides:
        pos = _check_real("defect_position_rad", overrides["defect_position_rad"])
        overrides["defect_position_rad"] = pos % (2 * math.pi)
    if overrides:
        params = params.replace(**overrides)
    width = _check_real("width_m", width_m, low=0.0, hint=" (metres; 2 mm = 2e-3)")
    if width >= geometry.ball_diameter_m:
        raise ParameterError(
            f"width_m={width:g} must be smaller than the ball diameter {geometry.ball_diameter_m:g} m of "
            f"bearing {geometry.name} (a wider defect is not a spall the ball rolls over)"
        )
    shaft = _check_real("shaft_speed_hz", shaft_speed_hz, low=0.0, low_open=True, hint=" (Hz; rpm / 60)")
    fs = _check_real("fs", fs, low=0.0, low_open=True)
    n_samples = _check_int("n_samples", n_samples, low=16)
    k = _check_int("oversample", oversample, low=1)
    slip = _check_real("slip", slip, low=0.0, high=0.1, hint=" (a fraction: 0.01 = 1 %)")
    drift = _check_real("speed_drift", speed_drift, low=-0.5, high=0.5, low_open=True, high_open=True)
    settle = _check_real("settle_s", settle_s, low=0.01, high=10.0)
    if snr_db is not None:
        snr_db = _check_real("snr_db", snr_db, low=-60.0, high=200.0)
    if film_m is not None:
        film_m = _check_real(
            "film_m", film_m, low=0.0, high=5e-6, hint=" (m; 0 = dry Hertz, 0.3 µm = 3e-7)"
        )
    fs_int = k * fs
    if not MIN_INTERNAL_RATE_HZ <= fs_int <= MAX_INTERNAL_RATE_HZ:
        need = math.ceil(MIN_INTERNAL_RATE_HZ / fs)
        fix = (
            f"raise oversample to >= {need}" if fs_int < MIN_INTERNAL_RATE_HZ else "lower fs or oversample"
        )
        raise ParameterError(
            f"internal rate oversample×fs = {k}×{fs:g} Hz = {fs_int:g} Hz cannot be used: the model "
            f"needs {MIN_INTERNAL_RATE_HZ:g} Hz to {MAX_INTERNAL_RATE_HZ:g} Hz ({fix})"
        )
    if fs_int < 4.0 * params.resonance_hz:
        # RK4 is unstable for ω·h > 2.8, i.e. below ~2.2 samples per resonator period; keep a margin
        raise ParameterError(
            f"internal rate {fs_int:g} Hz is too low for a {params.resonance_hz:g} Hz resonator: it needs "
            f">= 4 × resonance_hz = {4 * params.resonance_hz:g} Hz (raise oversample to >= "
            f"{math.ceil(4 * params.resonance_hz / fs)})"
        )
    if snr_db is not None and snr_db > 150:
        logger.debug("snr_db=%g: noise below float64 resolution of the signal", snr_db)

    defect_angle = float(width_to_angle(width, geometry))
    wc = float(geometry.cage_speed_rad_s(shaft))
    bpfo = float(geometry.bpfo_hz(shaft))
    half = 0 if k == 1 else acquisition.antialias_taps(k)[1]
    n_settle = math.ceil(settle * fs - 1e-9) + half  # output periods before sample 0
    h = 1.0 / fs_int
    i_out0 = (n_settle - half) * k
    n_int = (n_samples - 1 + 2 * half) * k + 1
    n_steps = i_out0 + n_int
    t_rec0 = n_settle / fs
    t_end = n_steps * h
    duration = n_samples / fs
    law = _CageLaw(wc, drift / (2.0 * duration), t_rec0 + 0.5 * (n_samples - 1) / fs)
    if drift and 1.0 + 2.0 * law.a * (0.0 - law.tm) <= 0.1:
        raise ParameterError(f"speed_drift={drift!r} stops the cage during the settling interval; reduce it")

    slip_rng, noise_rng = _child_generators(seed)
    if realism is not None:
        from simulator import realistic

        if not isinstance(realism, realistic.Realism):
            raise ParameterError(
                f"realism must be a simulator.realistic.Realism, got {type(realism).__name__}"
            )
        real_rng = realistic.realism_generator(seed)
        fl = realistic.draw_fluctuation(
            real_rng, rms=realism.speed_fluctuation, band_hz=realism.fluctuation_band_hz
        )
        law = realistic.FluctuatingCageLaw(law.w0, law.a, law.tm, fl)
        if float(np.min(law.speed(np.linspace(0.0, t_end, 1001)))) <= 0.5 * wc:
            raise ParameterError("speed_fluctuation and speed_drift together slow the cage below half speed")
    sigma_theta = slip * (2.0 * math.pi / geometry.n_balls) / math.sqrt(2.0)
    ev = _defect_events(
        n_balls=geometry.n_balls,
        cage_angle0=params.cage_angle0_rad,
        defect_position=params.defect_position_rad,
        defect_angle=defect_angle if width > 0 else 0.0,
        law=law,
        t_end=t_end,
        sigma_theta=sigma_theta,
        rng=slip_rng,
    )
    if width == 0:  # healthy: no defect events, keep the slip switches (harmless) for determinism
        keep = ev.ev_kind == 1
        ev = dataclasses.replace(
            ev,
            ev_t=ev.ev_t[keep],
            ev_ball=ev.ev_ball[keep],
            ev_kind=ev.ev_kind[keep],
            ev_c=ev.ev_c[keep],
            ev_s=ev.ev_s[keep],
            beta0=np.zeros_like(ev.beta0),
            t_entry=ev.t_entry[:0],
            t_exit=ev.t_exit[:0],
            ball=ev.ball[:0],
            offset=ev.offset[:0],
        )
    film = contact.film_thickness_m(geometry, shaft, params.load_n) if film_m is None else film_m
    y0 = _integrator.static_equilibrium(params, ev.angles0, film_m=film)
    p = _integrator.pack_parameters(
        params, cage_speed_rad_s=wc, drift_a=law.a, drift_tm_s=law.tm, film_m=film
    )
    logger.debug(
        "integrating %d RK4 steps at %.6g Hz (%d defect/slip events), record from t=%.4g s",
        n_steps,
        fs_int,
        ev.ev_t.size,
        t_rec0,
    )
    if realism is not None:
        ybdd, ypdd, real_labels = realistic.integrate(
            realism,
            real_rng,
            params=params,
            geometry=geometry,
            ev=ev,
            law=law,
            y0=y0,
            p=p,
            h=h,
            n_steps=n_steps,
            i_out0=i_out0,
            n_int=n_int,
            fs_out=fs,
            fs_int=fs_int,
            defect_angle=defect_angle if width > 0 else 0.0,
            t_rec0=t_rec0,
        )
    else:
        ybdd, ypdd, _ = _integrator.integrate(
            y0,
            p,
            h,
            n_steps,
            i_out0,
            n_int,
            ev.ca0,
            ev.sa0,
            ev.beta0,
            ev.ev_t,
            ev.ev_ball,
            ev.ev_kind,
            ev.ev_c,
            ev.ev_s,
        )
    if not np.all(np.isfinite(ybdd)):
        raise SignalError(
            f"the integration diverged at {fs_int:g} Hz (stiff parameters?); raise oversample or check params"
        )
    if k == 1:
        clean = ybdd
        outer = ypdd if keep_outer_race else None
    else:
        clean = acquisition.decimate(ybdd, k, n_out=n_samples)
        outer = acquisition.decimate(ypdd, k, n_out=n_samples) if keep_outer_race else None

    if snr_db is None:
        noisy, sigma = clean, 0.0
    else:
        noisy, sigma = acquisition.add_noise(clean, snr_db=snr_db, rng=noise_rng)

    entries = ev.t_entry - t_rec0
    exits = ev.t_exit - t_rec0
    inside = (entries >= 0.0) & (exits <= (n_samples - 1) / fs)
    return SimulatedRecord(
        signal=_readonly(noisy),
        clean_signal=_readonly(clean),
        outer_race_signal=None if outer is None else _readonly(outer),
        fs_hz=fs,
        n_samples=n_samples,
        shaft_speed_hz=shaft,
        bearing=geometry,
        params=params,
        width_m=width,
        depth_m=params.depth_m,
        defect_position_rad=params.defect_position_rad,
        defect_angle_rad=defect_angle,
        t_ab_s=defect_angle / wc,
        bpfo_hz=bpfo,
        cage_speed_rad_s=wc,
        entries_s=_readonly(entries[inside]),
        exits_s=_readonly(exits[inside]),
        ball_index=_readonly(ev.ball[inside], dtype=np.int64),
        slip_offsets_rad=_readonly(ev.offset[inside]),
        snr_db=None if snr_db is None else float(snr_db),
        noise_sigma=sigma,
        slip=slip,
        speed_drift=drift,
        oversample=k,
        settle_s=settle,
        model_time_of_first_sample_s=t_rec0,
        seed=seed,
        contact_film_m=film,
        extra_labels=None if realism is None else real_labels(inside, entries, exits),
    )

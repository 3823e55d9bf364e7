"""Record-level checks run before the analysis: can this record support a fault diagnosis and a width?

Each check is a small function that either returns (a value, a mask, a note) or raises one of the
toolkit's errors with the value, the limit and the fix. :func:`validate_record` runs them in order
and returns a :class:`ValidationResult` whose ``notes`` and ``warnings`` the pipeline carries into
the report; :func:`validate_recording` does the same for a :class:`spall_io.reading.Recording`.

Fatal (raise)
    non-finite samples, a single sample, a constant record, samples beyond what float64 analysis
    supports (``|x| > 1e50``, :data:`MAX_ABS_VALUE`) (:class:`~spall_core.errors.SignalError`);
    fewer than 3 periods of the fault frequency (``SignalError``); missing, zero or negative shaft
    speed, a fault frequency above Nyquist, a rate that cannot hold the fault band, an unknown or
    impossible bearing (:class:`~spall_core.errors.ParameterError`).
Noted (carried to the report)
    flat tops at the converter limit (also a :class:`~spall_core.errors.ClippingWarning`; A/B timing next
    to clipped samples is unreliable, :func:`clipped_mask` marks them), a large DC offset or a drift
    (removed), integer counts without a scale (timing still works, amplitudes are in counts), other
    fault lines above Nyquist.

Why 3 periods: the envelope spectrum needs a few repetitions to show a line at the fault frequency,
and the passage statistics (T_AB and its interval) need more than one passage. Why fs/2 ≥ 10·BPFO
and ≥ 2 kHz: envelope analysis demodulates a resonance band that must lie above the fault
harmonics it carries (Randall & Antoni, MSSP 25 (2011) 485–520, §3.2); bearing resonances excited
by impacts sit at kilohertz.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from diagnostics import _fft
from diagnostics._checks import check_fs
from diagnostics.filters import butter_sos, sosfiltfilt
from spall_core.bearing import BearingGeometry, get_bearing
from spall_core.errors import ClippingWarning, InputFileError, ParameterError, SignalError

__all__ = [
    "FAULT_LABELS",
    "MAX_ABS_VALUE",
    "OffsetRemoval",
    "ValidationResult",
    "check_band_resolution",
    "check_bearing",
    "check_clipping",
    "check_duration",
    "check_finite",
    "check_fs",
    "check_length",
    "check_not_constant",
    "check_nyquist",
    "check_speed",
    "clipped_mask",
    "clipping_near_events",
    "integer_counts_note",
    "is_integer_counts",
    "remove_offset",
    "remove_wander",
    "validate_record",
    "validate_recording",
]

#: Largest |sample| accepted. The stages form 4th powers and products of energies (kurtosis, step
#: fits); at 1e50 those stay finite in float64, and no vibration record in any unit comes near it.
MAX_ABS_VALUE = 1e50
#: Readable names of the fault lines of ``BearingGeometry.fault_frequencies_hz``.
FAULT_LABELS = {"outer_race": "BPFO", "inner_race": "BPFI", "ball": "2·BSF", "cage": "FTF"}


# --------------------------------------------------------------------------------------------
# samples
def check_finite(x, *, name: str = "signal") -> np.ndarray:
    """Return ``x`` as a 1-D float64 array; raise if it is empty, not 1-D or holds NaN/Inf.

    Raises
    ------
    SignalError
        With the count of non-finite samples and the index of the first.
    """
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise SignalError(f"{name} is not an array of numbers") from None
    if a.ndim != 1:
        raise SignalError(f"{name} must be 1-D (one channel); got shape {a.shape}")
    if a.size == 0:
        raise SignalError(f"{name} is empty")
    bad = ~np.isfinite(a)
    if bad.any():
        idx = np.flatnonzero(bad)
        raise SignalError(f"{name} holds {idx.size} non-finite sample(s) (NaN/Inf), first at index "
                          f"{idx[0]}; repair or cut the record before analysis")
    peak = float(np.max(np.abs(a)))
    if peak > MAX_ABS_VALUE:  # energies (x², sums of x²) must stay finite in float64
        raise SignalError(f"{name} holds values up to {peak:.3g} (limit {MAX_ABS_VALUE:g}): not a vibration "
                          "record in any unit; check the column and the scale")
    return a


def check_length(x, *, min_samples: int = 2, name: str = "signal") -> None:
    """Raise :class:`SignalError` when ``x`` has fewer than ``min_samples`` samples (e.g. a single one)."""
    n = int(np.size(x))
    if n < min_samples:
        what = "a single sample" if n == 1 else f"{n} samples"
        raise SignalError(f"{name} has {what}; at least {min_samples} are needed — is the file complete?")


def check_not_constant(x, *, name: str = "signal") -> None:
    """Raise :class:`SignalError` when every sample has the same value (a dead sensor or channel)."""
    a = np.asarray(x, dtype=np.float64)
    lo, hi = float(a.min()), float(a.max())
    # relative test: float noise on a constant stored as text still counts as constant
    if hi - lo <= 1e-12 * max(abs(lo), abs(hi)):
        raise SignalError(f"{name} is constant (all {a.size} samples = {lo:g}): a disconnected sensor or "
                          "an empty channel? choose another channel/column")


def check_duration(n_samples: int, fs: float, *, fault_frequency_hz: float, n_periods: float = 3.0,
                   label: str = "the fault frequency") -> float:
    """Number of fault periods in the record; raise :class:`SignalError` below ``n_periods``.

    Parameters
    ----------
    n_samples : int
    fs : float > 0
    fault_frequency_hz : float > 0
        Expected fault frequency (BPFO for spall sizing), Hz.
    n_periods : float, default 3
        Minimum number of fault periods the record must span.
    """
    fs = check_fs(fs)
    f = float(fault_frequency_hz)
    if not (math.isfinite(f) and f > 0):
        raise ParameterError(f"fault_frequency_hz={fault_frequency_hz!r} must be positive")
    duration_s = n_samples / fs
    periods = duration_s * f
    if periods < n_periods:
        need_s = n_periods / f
        raise SignalError(
            f"the record is {duration_s:.4g} s = {periods:.2f} periods of {label} ({f:.4g} Hz); at least "
            f"{n_periods:g} periods are needed ({need_s:.4g} s = {math.ceil(need_s * fs)} samples at "
            f"{fs:g} Hz): give a longer record")
    return periods


# --------------------------------------------------------------------------------------------
# operating data
def check_speed(shaft_speed_hz) -> float:
    """Return the shaft speed (Hz); raise :class:`ParameterError` when it is missing, zero or negative."""
    if shaft_speed_hz is None:
        raise ParameterError("no shaft speed: the file does not state it; pass shaft_speed_hz=HZ")
    try:
        v = float(shaft_speed_hz)
    except (TypeError, ValueError):
        raise ParameterError(f"shaft_speed_hz={shaft_speed_hz!r} must be a number of hertz") from None
    if not math.isfinite(v):
        raise ParameterError(f"shaft_speed_hz={shaft_speed_hz!r} must be finite")
    if v <= 0:
        raise ParameterError(f"shaft speed {v:g} Hz must be > 0 (a stopped or reversed shaft gives no "
                             "fault frequency); pass shaft_speed_hz=HZ")
    return v


def check_bearing(bearing) -> BearingGeometry:
    """A :class:`BearingGeometry` from a name, a geometry JSON path, a mapping or a geometry.

    Impossible geometries (contact angle outside [0, π/2), millimetres given as metres, balls that do
    not fit) are reported as one :class:`ParameterError` (:class:`InputFileError` for a JSON file)
    that names the bearing.
    """
    if bearing is None:
        raise ParameterError("no bearing: pass bearing=6307|6205|mfpt|PATH.json")
    if isinstance(bearing, BearingGeometry):
        return bearing
    if isinstance(bearing, dict):
        try:
            return BearingGeometry.from_dict(bearing)
        except (TypeError, ValueError, OverflowError) as exc:  # ParameterError is a ValueError
            name = bearing.get("name", "custom")
            raise ParameterError(f"bearing geometry {name!r}: {exc}") from None
    if isinstance(bearing, str):
        try:
            return get_bearing(bearing)
        except InputFileError:
            raise
        except (TypeError, ValueError, OverflowError) as exc:  # ParameterError is a ValueError
            raise ParameterError(f"bearing {bearing!r}: {exc}") from None
    raise ParameterError(f"bearing={bearing!r} must be a catalogue name, a .json path or a geometry")


def check_nyquist(fs: float, fault_frequencies_hz: dict[str, float], *,
                  fault: str = "outer_race") -> tuple[str, ...]:
    """Raise when the fault line of interest lies at or above Nyquist; note the other lines that do.

    Returns
    -------
    notes : tuple of str
        One note per other fault line (BPFI, 2·BSF, ...) above Nyquist: that fault type cannot be
        identified in this record.
    """
    fs = check_fs(fs)
    nyq = 0.5 * fs
    f = fault_frequencies_hz[fault]
    if f >= nyq:
        raise ParameterError(
            f"{FAULT_LABELS.get(fault, fault)} = {f:.4g} Hz is at or above Nyquist fs/2 = {nyq:.4g} Hz: "
            "the shaft speed is too high for this rate (rpm given as Hz?) — check shaft_speed_hz and fs")
    return tuple(
        f"{FAULT_LABELS.get(k, k)} = {v:.4g} Hz is above Nyquist ({nyq:.4g} Hz): "
        f"{k.replace('_', ' ')} faults cannot be identified in this record"
        for k, v in fault_frequencies_hz.items() if k != fault and v >= nyq)


def check_band_resolution(fs: float, *, fault_frequency_hz: float, n_harmonics: int = 10,
                          min_nyquist_hz: float = 2000.0, label: str = "BPFO") -> None:
    """Raise :class:`ParameterError` when the rate cannot hold a demodulation band above the fault harmonics.

    The band the impacts excite must lie above ``n_harmonics`` × the fault frequency (so the
    envelope carries them) and fs/2 must reach ``min_nyquist_hz`` (impact resonances are at kHz).
    """
    fs = check_fs(fs)
    nyq = 0.5 * fs
    need = max(n_harmonics * float(fault_frequency_hz), float(min_nyquist_hz))
    if nyq < need:
        why = (f"{n_harmonics} × {label} = {n_harmonics * fault_frequency_hz:.4g} Hz"
               if n_harmonics * fault_frequency_hz >= min_nyquist_hz else f"{min_nyquist_hz:g} Hz")
        raise ParameterError(
            f"fs = {fs:g} Hz cannot resolve the fault band: fs/2 = {nyq:.4g} Hz is below {why} (the "
            f"resonance band must lie above the fault harmonics); record at fs >= {2 * need:.0f} Hz")


# --------------------------------------------------------------------------------------------
# clipping
def clipping_near_events(clipped, event_times_s, fs, *, guard_samples: int = 3,
                         max_share: float = 0.01) -> str | None:
    """Why entry/exit timing cannot be trusted on a clipped record, or None.

    Parameters
    ----------
    clipped : (n,) bool array
        Clipped samples (see :func:`clipped_mask`).
    event_times_s : array
        Entry and exit times, s.
    fs : float
        Sampling rate, Hz.
    guard_samples : int
        An event this close to a clipped sample is untimeable.
    max_share : float
        Above this share of clipped samples the whole record is too clipped to time.
    """
    clipped = np.asarray(clipped, bool)
    if not clipped.any():
        return None
    idx = np.flatnonzero(clipped)
    ev = np.round(np.asarray(event_times_s, float) * fs).astype(int)
    near = np.abs(idx[None, :] - ev[:, None]).min(axis=1) <= guard_samples if ev.size else np.zeros(0, bool)
    if not near.any() and clipped.mean() <= max_share:
        return None
    return (f"clipped record ({100 * clipped.mean():.1f} % of samples in flat tops, {int(near.sum())} of "
            f"{ev.size} entry/exit events next to one): A/B timing near clipped samples is unreliable")


def clipped_mask(x, *, min_run: int = 3, margin_samples: int = 0) -> np.ndarray:
    """Boolean mask of samples in flat tops at the record's extremes (converter clipping).

    A flat top is a run of at least ``min_run`` consecutive samples exactly equal to the record's
    maximum or minimum — what an ADC or amplifier at its limit produces, and what a band-limited
    vibration signal does not. ``margin_samples`` widens every run on both sides, so events next to a
    clipped region can be flagged.

    Returns
    -------
    mask : ndarray of bool, shape x.shape
    """
    a = np.asarray(x, dtype=np.float64)
    if min_run < 2:
        raise ParameterError(f"min_run={min_run!r} must be >= 2 (one sample at the maximum is not a "
                             "flat top)")
    if margin_samples < 0:
        raise ParameterError(f"margin_samples={margin_samples!r} must be >= 0")
    mask = np.zeros(a.shape, dtype=bool)
    if a.size < min_run:
        return mask
    for extreme in (a.max(), a.min()):
        at = np.concatenate(([False], a == extreme, [False]))
        edges = np.flatnonzero(np.diff(at.astype(np.int8)))
        starts, stops = edges[::2], edges[1::2]
        for s, e in zip(starts, stops, strict=True):
            if e - s >= min_run:
                mask[max(0, s - margin_samples):e + margin_samples] = True
    return mask


def check_clipping(x, *, min_run: int = 3, warn: bool = True) -> tuple[np.ndarray, str | None]:
    """Find flat tops; return ``(mask, message)`` and (``warn=True``) issue a :class:`ClippingWarning`.

    ``message`` is None when the record is not clipped.
    """
    a = np.asarray(x, dtype=np.float64)
    mask = clipped_mask(a, min_run=min_run)
    n = int(mask.sum())
    if n == 0:
        return mask, None
    n_runs = int(np.count_nonzero(np.diff(np.concatenate(([0], mask.astype(np.int8)))) == 1))
    msg = (f"clipped: {n} samples ({n / a.size:.2%}) in {n_runs} flat top(s) at the extremes "
           f"(max {a.max():g}, min {a.min():g}); A/B timing near clipped samples is unreliable — "
           "lower the gain or use a larger input range")
    if warn:
        warnings.warn(msg, ClippingWarning, stacklevel=2)
    return mask, msg


# --------------------------------------------------------------------------------------------
# offset, drift, scale
@dataclass(frozen=True, kw_only=True)
class OffsetRemoval:
    """Result of :func:`remove_offset`.

    Attributes
    ----------
    signal : ndarray of float64, read-only
        The record minus its mean (and minus a linear trend when the drift was large).
    offset : float
        The mean removed, in signal units.
    drift_per_s : float
        Slope of the linear trend, signal units per second (removed only when ``drift_removed``).
    drift_removed : bool
    notes : tuple of str
    """

    signal: np.ndarray
    offset: float
    drift_per_s: float
    drift_removed: bool
    notes: tuple[str, ...]


def remove_offset(x, fs: float, *, offset_ratio: float = 1.0, drift_ratio: float = 1.0) -> OffsetRemoval:
    """Remove the mean (always) and a linear drift (when large); note either when large.

    A DC offset is "large" when ``|mean| > offset_ratio × rms`` of the fluctuation; a drift when its
    change over the record exceeds ``drift_ratio × rms``. Subtracting a mean or a straight line does
    not shift any event in time, so A/B timing is unaffected.
    """
    a = check_finite(x)
    fs = check_fs(fs)
    n = a.size
    mean = float(a.mean())
    centred = a - mean
    if n >= 3:
        i = np.arange(n, dtype=np.float64) - 0.5 * (n - 1)
        slope = float(np.dot(i, centred) / np.dot(i, i))  # per sample
    else:
        i, slope = None, 0.0
    resid = centred - slope * i if i is not None else centred
    rms = float(np.sqrt(np.mean(resid**2)))
    notes = []
    if abs(mean) > offset_ratio * rms:
        notes.append(f"large DC offset {mean:g} ({abs(mean) / rms:.3g} × the rms {rms:g}) removed"
                     if rms > 0 else f"DC offset {mean:g} removed")
    change = abs(slope) * (n - 1)
    drift_removed = i is not None and change > drift_ratio * rms
    if drift_removed:
        notes.append(f"drift of {slope * fs:g} per second ({change:g} over the record, "
                     f"{change / rms:.3g} × the rms) removed with a straight-line fit"
                     if rms > 0 else f"drift of {slope * fs:g} per second removed")
    y = resid if drift_removed else centred
    y = np.ascontiguousarray(y)
    y.setflags(write=False)
    return OffsetRemoval(signal=y, offset=mean, drift_per_s=slope * fs, drift_removed=bool(drift_removed),
                         notes=tuple(notes))


def is_integer_counts(x) -> bool:
    """True when every sample is a whole number and the record spans more than ±1 (raw ADC counts)."""
    a = np.asarray(x)
    if a.dtype.kind in "iu":
        return a.size > 0
    a = np.asarray(a, dtype=np.float64)
    return bool(a.size and np.all(a == np.round(a)) and np.max(np.abs(a)) > 1)


def integer_counts_note(x, *, scale_known: bool = False) -> str | None:
    """A note when the samples are integer counts with no scale to physical units, else None."""
    if scale_known or not is_integer_counts(x):
        return None
    return ("samples are integer counts with no scale: timing (T_AB, width) still works, "
            "amplitudes are in counts")


def remove_wander(x, fs: float, cutoff_hz: float, *, ratio: float = 1.0) -> tuple[np.ndarray, str | None]:
    """Remove the content below ``cutoff_hz`` when it is large; (signal, note or None).

    Below half the cage frequency no bearing mechanism makes vibration: what lies there is the
    sensor's or the mounting's — an ICP settling transient, cable or base motion, a DC-coupled
    channel's wander. When its rms exceeds ``ratio`` × the rms of the rest it is removed by a
    zero-phase 4th-order Butterworth high-pass (:func:`diagnostics.filters.sosfiltfilt`: no event
    shifts in time). Large, it would otherwise make the circular transforms of the later stages see a step
    where the record wraps (a 30× settling transient moved HIT-SM OR5_1200's width by 8 %). A record
    without such content is returned as it came, so its numbers do not move.
    """
    a = np.asarray(x, dtype=np.float64)
    if not 0 < cutoff_hz < 0.5 * fs or a.size <= 15:  # 15: sosfiltfilt's padding of two sections
        return a, None
    # a cheap look first (one transform, ~0.1 ms at 8192 points against ~1.2 ms for the design and
    # the filter): the filter runs only where the bins below twice the cutoff hold a quarter of the bar
    p = np.abs(_fft.rfft(a - a.mean())) ** 2
    k = min(p.size, int(np.ceil(2.0 * cutoff_hz * a.size / fs)) + 1)
    if p[1:k].sum() <= 0.25 * ratio**2 * p[k:].sum():
        return a, None
    high = sosfiltfilt(butter_sos(4, cutoff_hz, "highpass", fs), a)
    low_rms = float(np.sqrt(np.mean((a - high) ** 2)))
    rest_rms = float(np.sqrt(np.mean(high**2)))
    if not low_rms > ratio * rest_rms:
        return a, None
    y = np.ascontiguousarray(high)
    y.setflags(write=False)
    return y, (f"content below {cutoff_hz:.3g} Hz ({low_rms / rest_rms:.3g} × the rms of the rest: sensor "
               f"settling, cable or base motion) removed with a zero-phase high-pass")


# --------------------------------------------------------------------------------------------
# all together
@dataclass(frozen=True, kw_only=True)
class ValidationResult:
    """What :func:`validate_record` found.

    Attributes
    ----------
    signal : ndarray of float64, read-only
        The record ready for analysis (mean and, when large, a linear drift and the content below
        half the cage frequency removed: :func:`remove_offset`, :func:`remove_wander`).
    fs_hz, shaft_speed_hz : float
    bearing : BearingGeometry
    fault_frequencies_hz : dict of str to float
        BPFO/BPFI/2·BSF/FTF at the shaft speed.
    n_fault_periods : float
        Periods of the fault frequency of interest in the record.
    clipped : ndarray of bool, read-only
        Samples in flat tops at the extremes (see :func:`clipped_mask`).
    offset, drift_per_s : float
        DC offset removed; slope of the linear trend (removed when ``drift_removed``).
    drift_removed, integer_counts : bool
    notes : tuple of str
        Facts the report should show.
    warnings : tuple of str
        Facts that weaken the result (clipping).
    """

    signal: np.ndarray
    fs_hz: float
    shaft_speed_hz: float
    bearing: BearingGeometry
    fault_frequencies_hz: dict
    n_fault_periods: float
    clipped: np.ndarray
    offset: float
    drift_per_s: float
    drift_removed: bool
    integer_counts: bool
    notes: tuple[str, ...]
    warnings: tuple[str, ...]

    @property
    def n_clipped(self) -> int:
        """Number of clipped samples."""
        return int(self.clipped.sum())

    def to_dict(self) -> dict:
        """JSON-ready summary (no arrays)."""
        return {
            "fs_hz": self.fs_hz,
            "n_samples": int(self.signal.size),
            "shaft_speed_hz": self.shaft_speed_hz,
            "bearing": self.bearing.to_dict(),
            "fault_frequencies_hz": dict(self.fault_frequencies_hz),
            "n_fault_periods": self.n_fault_periods,
            "n_clipped": self.n_clipped,
            "offset": self.offset,
            "drift_per_s": self.drift_per_s,
            "drift_removed": self.drift_removed,
            "integer_counts": self.integer_counts,
            "notes": list(self.notes),
            "warnings": list(self.warnings),
        }


def validate_record(
    x,
    fs: float,
    *,
    shaft_speed_hz: float | None,
    bearing,
    fault: str = "outer_race",
    n_periods: float = 3.0,
    n_harmonics: int = 10,
    min_nyquist_hz: float = 2000.0,
    clip_min_run: int = 3,
    scale_known: bool = True,
    warn: bool = True,
) -> ValidationResult:
    """Run every record-level check in order; raise on the first fatal problem.

    Parameters
    ----------
    x : array_like, 1-D
        The record (not modified).
    fs : float > 0
        Sampling rate, Hz.
    shaft_speed_hz : float > 0 or None
        Shaft speed, Hz (None raises: the analysis needs it).
    bearing : str or BearingGeometry or dict or path
    fault : {"outer_race", "inner_race", "ball", "cage"}
        The fault line whose periods and band are checked (BPFO for spall sizing).
    n_periods : float, default 3
        Minimum record length in periods of that line.
    n_harmonics : int, default 10
        fs/2 must exceed this many harmonics of that line.
    min_nyquist_hz : float, default 2000
        fs/2 must reach this.
    clip_min_run : int, default 3
        Shortest flat top counted as clipping.
    scale_known : bool, default True
        False when the amplitudes have no physical scale (enables the integer-counts note).
    warn : bool, default True
        Issue a :class:`ClippingWarning` when clipped (the text is in ``warnings`` either way).

    Raises
    ------
    SignalError
        Non-finite, single sample, constant, above MAX_ABS_VALUE, shorter than ``n_periods`` fault periods.
    ParameterError
        Bad rate, missing/zero/negative speed, unknown or impossible bearing, fault line above
        Nyquist, a rate that cannot resolve the fault band.
    """
    a = check_finite(x)
    check_length(a)
    check_not_constant(a)
    fs = check_fs(fs)
    speed = check_speed(shaft_speed_hz)
    geometry = check_bearing(bearing)
    if fault not in FAULT_LABELS:
        raise ParameterError(f"fault={fault!r} must be one of {sorted(FAULT_LABELS)}")
    freqs = geometry.fault_frequencies_hz(speed)
    label = FAULT_LABELS[fault]
    notes = list(check_nyquist(fs, freqs, fault=fault))
    check_band_resolution(fs, fault_frequency_hz=freqs[fault], n_harmonics=n_harmonics,
                          min_nyquist_hz=min_nyquist_hz, label=label)
    periods = check_duration(a.size, fs, fault_frequency_hz=freqs[fault], n_periods=n_periods, label=label)
    mask, clip_msg = check_clipping(a, min_run=clip_min_run, warn=False)
    if clip_msg is not None and warn:
        warnings.warn(clip_msg, ClippingWarning, stacklevel=2)
    mask.setflags(write=False)
    removal = remove_offset(a, fs)
    notes.extend(removal.notes)
    signal, wander = remove_wander(removal.signal, fs, 0.5 * freqs["cage"])
    if wander:
        notes.append(wander)
    counts = is_integer_counts(a) and not scale_known
    note = integer_counts_note(a, scale_known=scale_known)
    if note:
        notes.append(note)
    return ValidationResult(
        signal=signal, fs_hz=fs, shaft_speed_hz=speed, bearing=geometry,
        fault_frequencies_hz=freqs, n_fault_periods=float(periods), clipped=mask, offset=removal.offset,
        drift_per_s=removal.drift_per_s, drift_removed=removal.drift_removed, integer_counts=counts,
        notes=tuple(notes), warnings=() if clip_msg is None else (clip_msg,))


def validate_recording(recording, *, shaft_speed_hz: float | None = None, bearing=None,
                       **kwargs) -> ValidationResult:
    """:func:`validate_record` on a :class:`spall_io.reading.Recording`.

    ``shaft_speed_hz``/``bearing`` override the recording's; ``scale_known`` defaults to the
    recording's (so integer counts without a scale are noted). Other keywords go to
    :func:`validate_record`.
    """
    kwargs.setdefault("scale_known", bool(recording.scale_known or recording.full_scale is not None))
    return validate_record(
        recording.signal, recording.fs_hz,
        shaft_speed_hz=recording.shaft_speed_hz if shaft_speed_hz is None else shaft_speed_hz,
        bearing=recording.bearing if bearing is None else bearing, **kwargs)

"""A structural transfer path from the outer race to the sensor: in-band modes plus a sensor resonance.

On a real machine the accelerometer does not sit on the outer race: the bearing's motion reaches it
through the housing and the structure, whose lightly damped modes (a few kHz to 20 kHz) ring after
every event, and through the sensor's own mounted resonance (25–35 kHz for a stud-mounted
accelerometer). This module models that path as a linear, causal filter applied to the outer-race
acceleration yp'' at the integration rate, before the anti-alias filter:

    H(s) = S(s) · [ g0 + Σk gk · 2ζk ωk s / (s² + 2ζk ωk s + ωk²) ]
    S(s) = ωs² / (s² + 2ζs ωs s + ωs²)

``g0`` is the direct (rigid-body, low-frequency) transmission; mode k adds a band-pass section whose
gain is exactly ``gk`` at ``ωk`` and vanishes at DC and at high frequency (its ``|gk|`` is the peak
amplification of the structure there, of the order of 1/(2ζ) for a lightly damped mode, and its
sign the mode shape's); ``S`` is the accelerometer: flat below its resonance, ``1/(2ζs)`` at it,
falling 12 dB/octave above. Each 2nd-order section is discretised by the bilinear transform
prewarped at its own natural frequency, so the resonance lies exactly where it was drawn.

:func:`draw_transfer_path` draws the path of one record from its generator within stated ranges;
the drawn values go into the record's labels (:meth:`TransferPath.to_dict`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal as sps

from spall_core.errors import ParameterError

__all__ = ["MODE_DEFAULTS", "Mode", "TransferPath", "draw_transfer_path"]

#: The ranges the random draws use (stated in the labels too).
MODE_DEFAULTS = {
    "mode_freq_hz": (2000.0, 20000.0),  # in-band modes (upper bound also capped at 0.45·fs)
    "mode_damping": (0.01, 0.05),
    "mode_gain": (3.0, 30.0),  # |gk|, log-uniform; sign ±1 at random
    "sensor_freq_hz": (25000.0, 35000.0),
    "sensor_damping": (0.02, 0.05),
    "direct_gain": 1.0,
}


@dataclass(frozen=True, kw_only=True)
class Mode:
    """One structural mode: natural frequency (Hz), damping ratio and peak gain (signed)."""

    freq_hz: float
    damping: float
    gain: float

    def __post_init__(self):
        if not (math.isfinite(self.freq_hz) and self.freq_hz > 0):
            raise ParameterError(f"mode freq_hz={self.freq_hz!r} must be > 0 Hz")
        if not (math.isfinite(self.damping) and 0 < self.damping < 1):
            raise ParameterError(
                f"mode damping={self.damping!r} must be in (0, 1) (lightly damped: 0.01–0.05)"
            )
        if not math.isfinite(self.gain):
            raise ParameterError(f"mode gain={self.gain!r} must be finite")


def _prewarp(w: float, fs: float) -> float:
    """Bilinear constant K with s = K(1 − z⁻¹)/(1 + z⁻¹) that maps ``w`` (rad/s) exactly."""
    return w / math.tan(w / (2.0 * fs))


def _bandpass_sos(f_hz: float, zeta: float, gain: float, fs: float) -> np.ndarray:
    w = 2.0 * math.pi * f_hz
    K = _prewarp(w, fs)
    b0 = gain * 2.0 * zeta * w * K
    a0 = K * K + 2.0 * zeta * w * K + w * w
    a1 = 2.0 * (w * w - K * K)
    a2 = K * K - 2.0 * zeta * w * K + w * w
    return np.array([[b0 / a0, 0.0, -b0 / a0, 1.0, a1 / a0, a2 / a0]])


def _lowpass_sos(f_hz: float, zeta: float, fs: float) -> np.ndarray:
    w = 2.0 * math.pi * f_hz
    K = _prewarp(w, fs)
    a0 = K * K + 2.0 * zeta * w * K + w * w
    a1 = 2.0 * (w * w - K * K)
    a2 = K * K - 2.0 * zeta * w * K + w * w
    b = w * w / a0
    return np.array([[b, 2.0 * b, b, 1.0, a1 / a0, a2 / a0]])


@dataclass(frozen=True, kw_only=True)
class TransferPath:
    """Outer-race acceleration → sensor signal: ``S(s)·[g0 + Σ modes]`` (module docstring).

    Parameters
    ----------
    modes : tuple of Mode
        In-band structural modes (may be empty).
    direct_gain : float
        g0, the low-frequency transmission (1 = the outer race's own acceleration).
    sensor_freq_hz : float > 0 or None
        Mounted resonance of the accelerometer, Hz (None: an ideal sensor).
    sensor_damping : float in (0, 1)
    """

    modes: tuple[Mode, ...]
    direct_gain: float = 1.0
    sensor_freq_hz: float | None = 30000.0
    sensor_damping: float = 0.03

    def __post_init__(self):
        object.__setattr__(self, "modes", tuple(self.modes))
        if self.sensor_freq_hz is not None and not (
            math.isfinite(self.sensor_freq_hz) and self.sensor_freq_hz > 0
        ):
            raise ParameterError(f"sensor_freq_hz={self.sensor_freq_hz!r} must be > 0 Hz (or None)")
        if not 0 < self.sensor_damping < 1:
            raise ParameterError(f"sensor_damping={self.sensor_damping!r} must be in (0, 1)")

    def _check_rate(self, fs: float) -> None:
        top = max([m.freq_hz for m in self.modes] + [self.sensor_freq_hz or 0.0])
        if top >= 0.25 * fs:
            raise ParameterError(
                f"transfer path: a resonance at {top:g} Hz needs an integration rate above 4× it "
                f"(got {fs:g} Hz); raise oversample"
            )

    def apply(self, x, fs_hz: float) -> np.ndarray:
        """Filter ``x`` (outer-race acceleration at rate ``fs_hz``, starting from rest) causally."""
        fs = float(fs_hz)
        self._check_rate(fs)
        x = np.asarray(x, dtype=np.float64)
        y = self.direct_gain * x
        for m in self.modes:
            y = y + sps.sosfilt(_bandpass_sos(m.freq_hz, m.damping, m.gain, fs), x)
        if self.sensor_freq_hz is not None:
            y = sps.sosfilt(_lowpass_sos(self.sensor_freq_hz, self.sensor_damping, fs), y)
        return y

    def frequency_response(self, f_hz, fs_hz: float) -> np.ndarray:
        """Complex response of the discretised path at the frequencies ``f_hz`` (rate ``fs_hz``)."""
        fs = float(fs_hz)
        f = np.asarray(f_hz, dtype=float)
        h = np.full(f.shape, self.direct_gain, dtype=complex)
        for m in self.modes:
            h = h + sps.sosfreqz(_bandpass_sos(m.freq_hz, m.damping, m.gain, fs), worN=f, fs=fs)[1]
        if self.sensor_freq_hz is not None:
            h = h * sps.sosfreqz(_lowpass_sos(self.sensor_freq_hz, self.sensor_damping, fs), worN=f, fs=fs)[1]
        return h

    def to_dict(self) -> dict:
        return {
            "model": "S(s)*[g0 + sum_k g_k*2*zeta_k*w_k*s/(s^2+2*zeta_k*w_k*s+w_k^2)], "
            "S = w_s^2/(s^2+2*zeta_s*w_s*s+w_s^2); bilinear, prewarped; "
            "applied to yp'' before the anti-alias filter",
            "direct_gain": self.direct_gain,
            "modes": [{"freq_hz": m.freq_hz, "damping": m.damping, "gain": m.gain} for m in self.modes],
            "sensor_freq_hz": self.sensor_freq_hz,
            "sensor_damping": self.sensor_damping,
        }


def draw_transfer_path(rng, *, fs: float, n_modes: int, ranges=None) -> TransferPath:
    """Draw one record's transfer path.

    Mode frequencies are log-uniform in ``[f_lo, min(f_hi, 0.45·fs)]`` (in band of the output
    rate ``fs`` (Hz)), damping uniform, ``|gain|`` log-uniform with a random sign; the sensor resonance
    and damping uniform (all ranges in :data:`MODE_DEFAULTS`, overridable by ``ranges``).
    """
    rng = np.random.default_rng(rng)
    r = dict(MODE_DEFAULTS)
    if ranges:
        unknown = sorted(set(ranges) - set(r))
        if unknown:
            raise ParameterError(f"unknown transfer-path range(s) {unknown}; valid: {sorted(r)}")
        r.update(ranges)
    if not isinstance(n_modes, int | np.integer) or isinstance(n_modes, bool) or not 0 <= n_modes <= 20:
        raise ParameterError(f"n_modes={n_modes!r} must be an integer in [0, 20]")
    f_lo, f_hi = r["mode_freq_hz"]
    f_hi = min(f_hi, 0.45 * float(fs))
    if n_modes and f_hi <= f_lo:
        raise ParameterError(
            f"fs={fs:g}: no in-band room for modes above {f_lo:g} Hz (0.45·fs = {0.45 * fs:g} Hz)"
        )
    modes = []
    for _ in range(int(n_modes)):
        f = math.exp(rng.uniform(math.log(f_lo), math.log(f_hi)))
        z = rng.uniform(*r["mode_damping"])
        g = math.exp(rng.uniform(*np.log(r["mode_gain"]))) * (1.0 if rng.random() < 0.5 else -1.0)
        modes.append(Mode(freq_hz=float(f), damping=float(z), gain=float(g)))
    modes.sort(key=lambda m: m.freq_hz)
    return TransferPath(
        modes=tuple(modes),
        direct_gain=float(r["direct_gain"]),
        sensor_freq_hz=float(rng.uniform(*r["sensor_freq_hz"])),
        sensor_damping=float(rng.uniform(*r["sensor_damping"])),
    )

"""The recipe parameter table: every simulator parameter a dataset recipe may set, with its recipe unit,
default, range and meaning (:data:`PARAMETERS`). :mod:`spall.recipe` parses recipes against it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["PARAMETERS"]


@dataclass(frozen=True, kw_only=True)
class _Param:
    """One recipe parameter: its recipe unit, default, range and the simulator keyword."""

    name: str
    kind: str  # "float" | "int" | "bearing" | "snr"
    units: str
    default: object
    description: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def range_text(self) -> str:
        lo = "(" if self.low_open else "["
        hi = ")" if self.high_open else "]"
        return f"{lo}{self.low:g}, {self.high:g}{hi}"


PARAMETERS: dict[str, _Param] = {
    p.name: p
    for p in (
        _Param(
            name="bearing",
            kind="bearing",
            units="",
            default="6307",
            description="catalogue name (6307, 6205, mfpt) or a geometry .json path (relative to the recipe)",
        ),
        _Param(
            name="width_mm",
            kind="float",
            units="mm",
            default=None,
            low=0.0,
            high=1e3,
            low_open=False,
            description="defect width along the rolling direction (< the ball diameter; 0 = healthy bearing)",
        ),
        _Param(
            name="depth_um",
            kind="float",
            units="um",
            default=50.0,
            low=0.0,
            high=1000.0,
            low_open=True,
            description="defect depth cd",
        ),
        _Param(
            name="defect_position_deg",
            kind="float",
            units="deg",
            default=90.0,
            low=0.0,
            high=360.0,
            high_open=True,
            description="angular position of the defect's leading edge (90 = load-zone centre)",
        ),
        _Param(
            name="cage_angle0_deg",
            kind="float",
            units="deg",
            default=180.0,
            low=0.0,
            high=360.0,
            high_open=True,
            description="initial cage angle φ0",
        ),
        _Param(
            name="rpm",
            kind="float",
            units="rpm",
            default=1500.0,
            low=0.0,
            high=60000.0,
            low_open=True,
            description="shaft speed",
        ),
        _Param(
            name="load_n",
            kind="float",
            units="N",
            default=1000.0,
            low=0.0,
            high=1e6,
            low_open=True,
            description="radial load Fr",
        ),
        _Param(
            name="resonance_hz",
            kind="float",
            units="Hz",
            default=15000.0,
            low=0.0,
            high=1e6,
            low_open=True,
            description="resonator (sensor/structure) natural frequency",
        ),
        _Param(
            name="snr_db",
            kind="snr",
            units="dB",
            default=math.inf,
            low=-60.0,
            high=200.0,
            description='signal-to-noise ratio of the output record; inf (or "none") = noise-free',
        ),
        _Param(
            name="slip",
            kind="float",
            units="1",
            default=0.0,
            low=0.0,
            high=0.1,
            description="cage slip (relative per-passage timing jitter)",
        ),
        _Param(
            name="speed_drift",
            kind="float",
            units="1",
            default=0.0,
            low=-0.5,
            high=0.5,
            low_open=True,
            high_open=True,
            description="relative slow speed drift over the record",
        ),
        _Param(
            name="fs_hz",
            kind="float",
            units="Hz",
            default=15360.0,
            low=0.0,
            high=1e7,
            low_open=True,
            description="output sampling rate",
        ),
        _Param(
            name="n_samples",
            kind="int",
            units="1",
            default=8192,
            low=16,
            high=10_000_000,
            description="output record length in samples",
        ),
        _Param(
            name="oversample",
            kind="int",
            units="1",
            default=32,
            low=1,
            high=1024,
            description="internal integration rate = oversample × fs_hz",
        ),
        # the realistic path (simulator.realistic); omitted from the fingerprint at their defaults
        _Param(
            name="realistic",
            kind="int",
            units="1",
            default=0,
            low=0,
            high=1,
            description="0 = the paper's model; 1 = realistic (finite ball, transfer path, event labels)",
        ),
        _Param(
            name="ball_path",
            kind="int",
            units="1",
            default=1,
            low=0,
            high=1,
            description="realistic only: 1 = finite ball in the spall, 0 = the paper's rectangular depth",
        ),
        _Param(
            name="ball_inertia",
            kind="int",
            units="1",
            default=1,
            low=0,
            high=1,
            description="realistic only: 1 = the ball's radial inertia in the spall (exit impact), 0 = none",
        ),
        _Param(
            name="n_modes",
            kind="int",
            units="1",
            default=3,
            low=0,
            high=20,
            description="realistic only: in-band structural modes of the random transfer path (0 = none)",
        ),
        _Param(
            name="speed_fluctuation",
            kind="float",
            units="1",
            default=0.0,
            low=0.0,
            high=0.1,
            description="realistic path only: RMS relative slow random speed fluctuation (0.2–2 Hz)",
        ),
        _Param(
            name="dry_contact",
            kind="int",
            units="1",
            default=0,
            low=0,
            high=1,
            description="1 = the paper's dry Hertz onset (Eq. 8); 0 = Hertz with the EHL film's smooth onset",
        ),
    )
}
#: parameters added after the first recipes (the realistic path, the contact law): left out of a
#: recipe's fingerprint while fixed at their default, so the fingerprints of the older recipes do not
#: change (records of an older spall version are refused on resume by the version check instead)
_LATER_KEYS = ("realistic", "ball_path", "ball_inertia", "n_modes", "speed_fluctuation", "dry_contact")
_PARAM_ORDER = tuple(PARAMETERS)

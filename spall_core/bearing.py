"""Bearing geometry and kinematics — the one home of fault frequencies and width ↔ angle ↔ time.

A leaf module (numpy only) used by both :mod:`simulator` and :mod:`diagnostics`. Everything is
SI: metres, radians, seconds, hertz. Catalogue units (mm, degrees) enter only through
:meth:`BearingGeometry.from_catalog_mm`.

Kinematics (rolling without slip, stationary outer race; Cui et al. 2016, Eq. 3 and 12–13):

    FTF  = fr/2 · (1 − d/Dp·cos α)               cage frequency, ωc = 2π·FTF
    BPFO = nb · FTF                               outer-race fault frequency
    BPFI = nb/2 · fr · (1 + d/Dp·cos α)
    BSF  = Dp/(2d) · fr · (1 − (d/Dp·cos α)²)     ball spin (CWRU tabulates 2·BSF)

Defect extent (Cui et al. 2016, Eq. 11 and 13), with D = Dp + d the outer-raceway diameter:

    Δφd = 2·asin(L / D),   L = D·sin(Δφd / 2),   T_AB = Δφd / ωc
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from spall_core.errors import InputFileError, ParameterError

__all__ = [
    "CATALOG",
    "BearingGeometry",
    "angle_to_width",
    "cage_speed_from_bpfo",
    "get_bearing",
    "t_ab_to_width",
    "width_to_angle",
    "width_to_t_ab",
]


@dataclass(frozen=True, kw_only=True)
class BearingGeometry:
    """Geometry of a rolling-element bearing, SI units.

    Parameters
    ----------
    name : str
        Catalogue name.
    n_balls : int >= 3
        Number of rolling elements, nb.
    ball_diameter_m : float > 0
        Rolling-element diameter d (Db in Cui et al.), m.
    pitch_diameter_m : float > ball_diameter_m
        Pitch diameter Dp, m.
    contact_angle_rad : float in [0, π/2)
        Contact angle α, rad.
    """

    name: str
    n_balls: int
    ball_diameter_m: float
    pitch_diameter_m: float
    contact_angle_rad: float = 0.0

    def __post_init__(self):
        if not isinstance(self.n_balls, int | np.integer) or self.n_balls < 3:
            raise ParameterError(f"n_balls={self.n_balls!r} must be an integer >= 3")
        for field in ("ball_diameter_m", "pitch_diameter_m"):
            value = getattr(self, field)
            if not (isinstance(value, int | float | np.floating) and math.isfinite(value) and value > 0):
                raise ParameterError(f"{field}={value!r} must be a positive finite number of metres")
        if self.pitch_diameter_m > 0.5 or self.ball_diameter_m > 0.2:
            raise ParameterError(
                f"pitch_diameter_m={self.pitch_diameter_m:g}, ball_diameter_m={self.ball_diameter_m:g}: "
                "values this large look like millimetres, not metres — "
                "use BearingGeometry.from_catalog_mm or divide by 1000"
            )
        if self.ball_diameter_m >= self.pitch_diameter_m:
            raise ParameterError(
                f"ball_diameter_m={self.ball_diameter_m:g} must be < pitch_diameter_m="
                f"{self.pitch_diameter_m:g}"
            )
        # balls must fit around the pitch circle
        if self.n_balls * self.ball_diameter_m >= math.pi * self.pitch_diameter_m:
            raise ParameterError(
                f"{self.n_balls} balls of {self.ball_diameter_m * 1e3:g} mm do not fit on a pitch "
                f"circle of {self.pitch_diameter_m * 1e3:g} mm"
            )
        a = self.contact_angle_rad
        if not (math.isfinite(a) and 0.0 <= a < math.pi / 2):
            raise ParameterError(
                f"contact_angle_rad={a!r} must be in [0, π/2) rad — degrees? use from_catalog_mm"
            )

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_catalog_mm(
        cls,
        name: str,
        *,
        n_balls: int,
        ball_diameter_mm: float,
        pitch_diameter_mm: float,
        contact_angle_deg: float = 0.0,
    ) -> BearingGeometry:
        """Build from catalogue units (mm, degrees).

        Values in the wrong unit are caught with the fix: a pitch diameter below 1 mm (no such
        bearing exists — metres given as millimetres?) and a contact angle outside [0, 90) degrees.
        """
        for field, value in (("ball_diameter_mm", ball_diameter_mm), ("pitch_diameter_mm", pitch_diameter_mm),
                             ("contact_angle_deg", contact_angle_deg)):
            if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
                raise ParameterError(f"{field}={value!r} must be a number")
        if 0 < pitch_diameter_mm < 1.0:
            raise ParameterError(
                f"pitch_diameter_mm={pitch_diameter_mm:g}, ball_diameter_mm={ball_diameter_mm:g}: values "
                "this small look like metres, not millimetres — multiply by 1000 or use the *_m keys"
            )
        if not (math.isfinite(contact_angle_deg) and 0.0 <= contact_angle_deg < 90.0):
            raise ParameterError(f"contact_angle_deg={contact_angle_deg!r} must be in [0, 90) degrees")
        return cls(
            name=name,
            n_balls=int(n_balls),
            ball_diameter_m=float(ball_diameter_mm) * 1e-3,
            pitch_diameter_m=float(pitch_diameter_mm) * 1e-3,
            contact_angle_rad=math.radians(float(contact_angle_deg)),
        )

    @classmethod
    def from_dict(cls, data: dict) -> BearingGeometry:
        """Build from a mapping with SI keys (as written by :meth:`to_dict`).

        Also accepts catalogue keys ``ball_diameter_mm``, ``pitch_diameter_mm``,
        ``contact_angle_deg``. Unknown keys are an error.
        """
        data = dict(data)
        si = {"name", "n_balls", "ball_diameter_m", "pitch_diameter_m", "contact_angle_rad"}
        mm = {"name", "n_balls", "ball_diameter_mm", "pitch_diameter_mm", "contact_angle_deg"}
        keys = set(data)
        if keys <= si and {"n_balls", "ball_diameter_m", "pitch_diameter_m"} <= keys:
            data.setdefault("name", "custom")
            return cls(**data)
        if keys <= mm and {"n_balls", "ball_diameter_mm", "pitch_diameter_mm"} <= keys:
            name = data.pop("name", "custom")
            return cls.from_catalog_mm(name, **data)
        raise ParameterError(
            f"bearing geometry keys {sorted(keys)} not understood; give n_balls, ball_diameter_m, "
            "pitch_diameter_m[, contact_angle_rad, name] (SI) or the *_mm / contact_angle_deg forms"
        )

    @classmethod
    def from_json(cls, path) -> BearingGeometry:
        """Read a geometry JSON file (see :meth:`from_dict` for the keys)."""
        path = Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputFileError("bearing file not found", path=path) from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputFileError(f"not a readable JSON bearing geometry ({exc})", path=path) from None
        if not isinstance(data, dict):
            raise InputFileError("bearing JSON must be an object", path=path)
        try:
            return cls.from_dict(data)
        except (ParameterError, TypeError) as exc:
            raise InputFileError(str(exc), path=path) from None

    def to_dict(self) -> dict:
        """JSON-ready mapping (SI units)."""
        return asdict(self)

    # -- kinematics ---------------------------------------------------------------------
    @property
    def outer_race_diameter_m(self) -> float:
        """Outer-raceway diameter D = Dp + d, m (Cui et al. Eq. 11)."""
        return self.pitch_diameter_m + self.ball_diameter_m

    @property
    def _ratio(self) -> float:
        return self.ball_diameter_m / self.pitch_diameter_m * math.cos(self.contact_angle_rad)

    def ftf_hz(self, shaft_speed_hz):
        """Fundamental train (cage) frequency, Hz."""
        return 0.5 * np.asarray(shaft_speed_hz, dtype=float)[()] * (1.0 - self._ratio)

    def bpfo_hz(self, shaft_speed_hz):
        """Ball-pass frequency, outer race, Hz."""
        return self.n_balls * self.ftf_hz(shaft_speed_hz)

    def bpfi_hz(self, shaft_speed_hz):
        """Ball-pass frequency, inner race, Hz."""
        return 0.5 * self.n_balls * np.asarray(shaft_speed_hz, dtype=float)[()] * (1.0 + self._ratio)

    def bsf_hz(self, shaft_speed_hz):
        """Ball spin frequency, Hz (a ball defect strikes at 2·BSF)."""
        fr = np.asarray(shaft_speed_hz, dtype=float)[()]
        return self.pitch_diameter_m / (2.0 * self.ball_diameter_m) * fr * (1.0 - self._ratio**2)

    def fault_frequencies_hz(self, shaft_speed_hz: float) -> dict[str, float]:
        """``{"outer_race": BPFO, "inner_race": BPFI, "ball": 2·BSF, "cage": FTF}`` in Hz.

        A ball defect hits both races once per spin revolution, so its envelope line is at 2·BSF.
        """
        return {
            "outer_race": float(self.bpfo_hz(shaft_speed_hz)),
            "inner_race": float(self.bpfi_hz(shaft_speed_hz)),
            "ball": float(2.0 * self.bsf_hz(shaft_speed_hz)),
            "cage": float(self.ftf_hz(shaft_speed_hz)),
        }

    def cage_speed_rad_s(self, shaft_speed_hz):
        """Cage angular speed ωc = 2π·FTF, rad/s (Cui et al. Eq. 3)."""
        return 2.0 * math.pi * self.ftf_hz(shaft_speed_hz)


def _geometry(bearing) -> BearingGeometry:
    return get_bearing(bearing) if isinstance(bearing, str) else bearing


def width_to_angle(width_m, bearing):
    """Defect angular extent Δφd = 2·asin(L/D), rad (Cui et al. Eq. 11).

    Parameters
    ----------
    width_m : float or array, 0 <= L < ball diameter
        Defect width along the rolling direction, m.
    bearing : BearingGeometry or str
    """
    g = _geometry(bearing)
    width = np.asarray(width_m, dtype=float)
    if np.any(~np.isfinite(width)) or np.any(width < 0):
        raise ParameterError(f"width_m={width_m!r} must be finite and >= 0")
    if np.any(width >= g.ball_diameter_m):
        raise ParameterError(
            f"width_m={width_m!r} must be smaller than the ball diameter "
            f"{g.ball_diameter_m:g} m of bearing {g.name} (a wider defect is not a spall the ball "
            "rolls over)"
        )
    return (2.0 * np.arcsin(width / g.outer_race_diameter_m))[()]


def angle_to_width(angle_rad, bearing):
    """Defect width L = D·sin(Δφd/2), m (Cui et al. Eq. 11)."""
    g = _geometry(bearing)
    return (g.outer_race_diameter_m * np.sin(0.5 * np.asarray(angle_rad, dtype=float)))[()]


def width_to_t_ab(width_m, bearing, shaft_speed_hz):
    """Entry-to-exit time T_AB = Δφd/ωc, s (Cui et al. Eq. 13)."""
    g = _geometry(bearing)
    return width_to_angle(width_m, g) / g.cage_speed_rad_s(shaft_speed_hz)


def t_ab_to_width(t_ab_s, bearing, cage_speed_rad_s):
    """Width from an A→B interval: L = D·sin(ωc·T_AB/2), m."""
    g = _geometry(bearing)
    return angle_to_width(np.asarray(cage_speed_rad_s, dtype=float) * np.asarray(t_ab_s, dtype=float), g)


def cage_speed_from_bpfo(bpfo_hz, bearing):
    """Cage speed from a measured outer-race fault frequency: ωc = 2π·BPFO/nb, rad/s.

    Using the measured line instead of the nominal shaft speed removes speed error and
    cage slip from the width.
    """
    g = _geometry(bearing)
    return 2.0 * math.pi * np.asarray(bpfo_hz, dtype=float)[()] / g.n_balls


#: Built-in bearings. Geometry sources: 6307 — Cui et al. (2016) Table 1, with the
#: outer-raceway D = Dp + Db = 71.5 mm that reproduces Table 2; SKF 6205-2RS — CWRU bearing
#: page (inches); MFPT NICE — MFPT data set documentation (inches).
CATALOG: dict[str, BearingGeometry] = {
    "6307": BearingGeometry.from_catalog_mm(
        "6307", n_balls=8, ball_diameter_mm=14.0, pitch_diameter_mm=57.5
    ),
    "6205": BearingGeometry.from_catalog_mm(
        "6205", n_balls=9, ball_diameter_mm=0.3126 * 25.4, pitch_diameter_mm=1.537 * 25.4
    ),
    "mfpt": BearingGeometry.from_catalog_mm(
        "mfpt", n_balls=8, ball_diameter_mm=0.235 * 25.4, pitch_diameter_mm=1.245 * 25.4
    ),
}
_ALIASES = {"skf6205": "6205", "6205-2rs": "6205", "cwru": "6205", "nice": "mfpt"}


def get_bearing(name_or_path) -> BearingGeometry:
    """Look up a catalogue bearing by name (case-insensitive) or read a geometry JSON file.

    Raises
    ------
    ParameterError
        Unknown name (the message lists the catalogue).
    InputFileError
        A ``.json`` path that cannot be read or holds an impossible geometry.
    """
    if isinstance(name_or_path, BearingGeometry):
        return name_or_path
    text = str(name_or_path)
    if text.lower().endswith(".json"):
        return BearingGeometry.from_json(text)
    key = _ALIASES.get(text.lower(), text.lower())
    try:
        return CATALOG[key]
    except KeyError:
        valid = ", ".join(sorted(CATALOG) + sorted(_ALIASES))
        raise ParameterError(
            f"unknown bearing {text!r}; choose one of {valid} or give a geometry .json file"
        ) from None

"""Parameters of the 5-DOF outer-race-defect model (Cui et al. 2016, Table 1, bearing 6307).

Every value is SI. The paper leaves four values out; the defaults below are the ones fixed in the
project's model specification (``shared/spec/model.md``):

=================  ==========  =================================================================
field              default     why
=================  ==========  =================================================================
load_n             1000 N      radial load Fr; amplitude scales with it, A/B timing does not
depth_m            50 µm       defect depth cd; above the ~10 µm static deformation at 1 kN, so
                               a ball in the defect unloads completely and the A/B steps are full
defect_position_rad π/2        defect starts at the load-zone centre (+y along the load)
cage_angle0_rad    π           initial cage angle φ0 (the paper's Eq. 12 set-up)
=================  ==========  =================================================================

Shaft stiffness: the printed ``ks = 4.241e4 N/m`` is kept, so the load goes through the bearing
(the shaft spring carries ~3 N of the 1 kN). Other implementations use a stiff ``ks ≈ 7.4e7 N/m``,
which carries most of Fr and needs Fr > ks·c for any ball contact. The A→B timing, the quantity the
toolkit measures, does not depend on ks; override ``ks_n_m`` to study the other choice.

The resonator (``mr``, ``kr``, ``cr``) is given by its natural frequency and damping ratio:
``kr = mr·(2π·resonance_hz)²``, ``cr = 2·ζ·sqrt(kr·mr)``; the defaults reproduce Table 1's
kr = 8.8826e9 N/m and cr = 9424.8 N s/m (15.000 kHz, ζ = 0.05).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from spall_core.errors import ParameterError

__all__ = ["ModelParameters"]

_POSITIVE = (
    "ms_kg",
    "mp_kg",
    "mr_kg",
    "ks_n_m",
    "kp_n_m",
    "kb_n_m1_5",
    "resonance_hz",
    "load_n",
)
_NON_NEGATIVE = ("cs_n_s_m", "cp_n_s_m", "clearance_m", "depth_m", "resonator_damping_ratio")


@dataclass(frozen=True, kw_only=True)
class ModelParameters:
    """Masses, stiffnesses, damping, load and defect of the 5-DOF model (Cui et al. 2016, Eq. 1–11).

    Parameters
    ----------
    ms_kg : float > 0
        Shaft/inner-race mass ms, kg (Table 1: 1.2638).
    mp_kg : float > 0
        Pedestal/outer-race mass mp, kg (Table 1: 12.638).
    mr_kg : float > 0
        Unit resonator mass mr, kg (Table 1: 1).
    ks_n_m : float > 0
        Shaft stiffness ks, N/m (Table 1 as printed: 4.241e4; see the module notes).
    cs_n_s_m : float >= 0
        Shaft damping cs, N s/m (Table 1: 1376.8).
    kp_n_m : float > 0
        Pedestal stiffness kp, N/m (Table 1: 15.1056e6).
    cp_n_s_m : float >= 0
        Pedestal damping cp, N s/m (Table 1: 2210.7, ζ = 0.080).
    kb_n_m1_5 : float > 0
        Hertzian ball contact stiffness kb, N/m^1.5 (Table 1: 1.8978e10).
    clearance_m : float >= 0
        Radial clearance c, m (Table 1: 5 µm).
    resonance_hz : float > 0
        Resonator natural frequency, Hz (Table 1: kr/mr gives 15.000 kHz).
    resonator_damping_ratio : float in [0, 1)
        Resonator damping ratio ζr (Table 1: cr gives 0.05).
    load_n : float > 0
        Radial load Fr along +y, N (not in the paper; 1000).
    depth_m : float >= 0
        Defect depth cd, m (not in the paper; 50 µm).
    defect_position_rad : float in [0, 2π)
        Angle φd where the defect starts, rad (not in the paper; π/2 = load-zone centre).
    cage_angle0_rad : float
        Cage angle φ0 at t = 0 of the integration, rad (not in the paper; π).
    """

    ms_kg: float = 1.2638
    mp_kg: float = 12.638
    mr_kg: float = 1.0
    ks_n_m: float = 4.241e4
    cs_n_s_m: float = 1376.8
    kp_n_m: float = 15.1056e6
    cp_n_s_m: float = 2210.7
    kb_n_m1_5: float = 1.8978e10
    clearance_m: float = 5e-6
    resonance_hz: float = 15000.0
    resonator_damping_ratio: float = 0.05
    load_n: float = 1000.0
    depth_m: float = 50e-6
    defect_position_rad: float = math.pi / 2
    cage_angle0_rad: float = math.pi

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                try:
                    value = float(value)  # numpy scalars
                except (TypeError, ValueError):
                    raise ParameterError(
                        f"The {f.name!r} model parameter must be a real number. Got {value!r} instead."
                    ) from None
            if not math.isfinite(value):
                raise ParameterError(f"The {f.name!r} model parameter must be finite. Got {value!r} instead.")
            object.__setattr__(self, f.name, float(value))
        for name in _POSITIVE:
            if getattr(self, name) <= 0:
                raise ParameterError(
                    f"The {name!r} model parameter must be > 0. Got {getattr(self, name)!r} instead."
                )
        for name in _NON_NEGATIVE:
            if getattr(self, name) < 0:
                raise ParameterError(
                    f"The {name!r} model parameter must be >= 0. Got {getattr(self, name)!r} instead."
                )
        if self.resonator_damping_ratio >= 1:
            raise ParameterError(
                f"resonator_damping_ratio={self.resonator_damping_ratio!r} must be < 1 (an underdamped "
                "resonator; Table 1 gives 0.05)"
            )
        if self.depth_m > 1e-3:
            raise ParameterError(
                f"depth_m={self.depth_m!r} m is deeper than 1 mm — micrometres? (Table-1 rig default 50e-6 m)"
            )
        if self.clearance_m > 1e-3:
            raise ParameterError(
                f"clearance_m={self.clearance_m!r} m is larger than 1 mm — micrometres? (Table 1: 5e-6 m)"
            )
        if not 0.0 <= self.defect_position_rad < 2 * math.pi:
            raise ParameterError(
                f"defect_position_rad={self.defect_position_rad!r} must be in [0, 2π) rad — degrees? "
                "use math.radians (the load-zone centre is π/2)"
            )

    # -- derived values -----------------------------------------------------------------
    @property
    def kr_n_m(self) -> float:
        """Resonator stiffness kr = mr·(2π·f)², N/m (Table 1: 8.8826e9)."""
        return self.mr_kg * (2.0 * math.pi * self.resonance_hz) ** 2

    @property
    def cr_n_s_m(self) -> float:
        """Resonator damping cr = 2·ζr·sqrt(kr·mr), N s/m (Table 1: 9424.8)."""
        return 2.0 * self.resonator_damping_ratio * math.sqrt(self.kr_n_m * self.mr_kg)

    def replace(self, **changes) -> ModelParameters:
        """A copy with some fields changed (validated again)."""
        valid = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - valid)
        if unknown:
            raise ParameterError(f"unknown model parameter(s) {unknown}; valid names: {sorted(valid)}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """JSON-ready mapping of every field, plus the derived ``kr_n_m`` and ``cr_n_s_m``."""
        out = dataclasses.asdict(self)
        out["kr_n_m"] = self.kr_n_m
        out["cr_n_s_m"] = self.cr_n_s_m
        return out

    @classmethod
    def from_dict(cls, data: dict) -> ModelParameters:
        """Inverse of :meth:`to_dict` (the derived keys are checked, then ignored)."""
        data = dict(data)
        kr = data.pop("kr_n_m", None)
        cr = data.pop("cr_n_s_m", None)
        valid = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - valid)
        if unknown:
            raise ParameterError(f"unknown model parameter(s) {unknown}; valid names: {sorted(valid)}")
        params = cls(**data)
        for name, value in (("kr_n_m", kr), ("cr_n_s_m", cr)):
            if value is not None and not math.isclose(value, getattr(params, name), rel_tol=1e-9):
                raise ParameterError(
                    f"{name}={value!r} disagrees with resonance_hz/mr_kg/resonator_damping_ratio "
                    f"(gives {getattr(params, name)!r}); give the resonator by frequency and damping ratio"
                )
        return params

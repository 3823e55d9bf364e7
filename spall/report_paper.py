"""The paper's Tables 2 and 3, verbatim, and our reproduction of Table 2.

Source: L. Cui, Y. Zhang, F. Zhang, J. Zhang, S. Lee, "Vibration response mechanism of faulty
outer race rolling element bearings for quantitative analysis", J. Sound Vib. 364 (2016) 67–76.
The printed values are kept exactly as printed (including the 0.5 mm misprint of Table 3); the
notes on them are in ``shared/spec/model.md`` and are restated in the report.

Table 2 is reproduced here from the simulator alone: a noise-free record at a high raw rate
(983,040 Hz, ``oversample=1``) for each width, in which :func:`simulator.verify.detect_passages`
finds the kinks of yb'' at entry (A) and exit (B) and C, the first maximum after A.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from spall_core.bearing import get_bearing

__all__ = [
    "PAPER_IMPLIED_RPM",
    "PAPER_TABLE2",
    "PAPER_TABLE3",
    "RIG_FS_HZ",
    "RIG_N_SAMPLES",
    "RIG_RPM",
    "Table2Row",
    "paper_implied_rpm",
    "reproduce_table2",
]

#: The rig's motor speed (Cui et al. 2016, Sect. 4).
RIG_RPM = 1500.0
#: The rig's sampling rate and record length (Cui et al. 2016, Sect. 4: 15,360 Hz, 8192 points).
RIG_FS_HZ = 15360.0
RIG_N_SAMPLES = 8192

#: Table 2 of Cui et al. (2016), as printed: L (mm), theory (s), AB simulated (s), AB error %,
#: BC simulated (s), BC error %.
PAPER_TABLE2: tuple[dict, ...] = tuple(
    {"width_mm": w, "theory_s": th, "ab_s": ab, "ab_error_pct": abe, "bc_s": bc, "bc_error_pct": bce}
    for w, th, ab, abe, bc, bce in (
        (0.2, 0.0000944, 0.0000942, 0.212, 0.001119, 1085.0),
        (0.4, 0.000189, 0.000188, 0.529, 0.001001, 429.0),
        (0.5, 0.000236, 0.000235, 0.423, 0.001030, 336.0),
        (2.0, 0.000944, 0.000942, 0.212, 0.001855, 96.6),
        (3.5, 0.001652, 0.001649, 0.181, 0.000824, 50.1),
        (5.0, 0.002360, 0.002356, 0.169, 0.001531, 35.1),
    )
)

#: Table 3 of Cui et al. (2016), as printed: L (mm), simulation (s), experiment (s), error %.
#: The 0.5 mm simulation value is 1.25× the column's own law L·3π/20000 s/mm and contradicts
#: Table 2 (0.000235 s): almost certainly a misprint, kept as printed and flagged in the report.
PAPER_TABLE3: tuple[dict, ...] = tuple(
    {"width_mm": w, "simulation_s": s, "experiment_s": e, "error_pct": err}
    for w, s, e, err in (
        (0.5, 0.00029452, None, None),
        (2.0, 0.00094248, 0.00097656, 3.6),
        (3.5, 0.00164935, 0.00175781, 6.5),
        (5.0, 0.00235622, 0.00208333, 11.0),
    )
)

#: The speed the paper's Table 2 theory column and its To = 13.254 ms imply, rpm
#: (:func:`paper_implied_rpm` gives 1495.97 from the six theory values).
PAPER_IMPLIED_RPM = 1495.97

#: Fault period printed in the paper (Eq. 12), s: To = 13.254 ms (fo = 75.45 Hz).
PAPER_FAULT_PERIOD_S = 13.254e-3


def paper_implied_rpm(bearing="6307") -> float:
    """Shaft speed implied by the paper's fault period To = 13.254 ms (Eq. 12), rpm.

    To = 2π/(nb·ωc) gives ωc = 59.257 rad/s, i.e. 1495.97 rpm for the 6307 — 0.27 % below the
    rig's 1500 rpm. The Table 2 theory column (small-angle 2L/D/ωc) uses the same ωc: its six
    printed values agree with it to their last printed digit.
    """
    g = get_bearing(bearing)
    wc = 2.0 * math.pi / (g.n_balls * PAPER_FAULT_PERIOD_S)
    return 60.0 * wc / g.cage_speed_rad_s(1.0)


@dataclass(frozen=True, kw_only=True)
class Table2Row:
    """One reproduced row of Table 2.

    Attributes
    ----------
    width_mm : float
    rpm : float
    theory_small_angle_s : float
        2L/D/ωc — the form of the paper's theory column.
    theory_exact_s : float
        Δφd/ωc with Δφd = 2·asin(L/D) (Eq. 11, 13) — the simulator's ground truth.
    ab_s : float
        Median A→B interval found in the simulated yb'' (kink detector), s.
    ab_spread_s : float
        Range of the per-passage A→B intervals, s.
    ab_error_pct : float
        (ab_s − theory_exact_s) / theory_exact_s · 100 (signed).
    bc_s : float
        Median |B − C| with C the first maximum of yb'' after A, s.
    bc_error_pct : float
        (bc_s − theory_exact_s) / theory_exact_s · 100 (signed).
    n_passages : int
        Passages found and used.
    paper : dict
        The paper's row (:data:`PAPER_TABLE2`).
    """

    width_mm: float
    rpm: float
    theory_small_angle_s: float
    theory_exact_s: float
    ab_s: float
    ab_spread_s: float
    ab_error_pct: float
    bc_s: float
    bc_error_pct: float
    n_passages: int
    paper: dict

    @property
    def theory_vs_paper_pct(self) -> float:
        """Our small-angle theory against the paper's printed theory value, %."""
        if "theory_s" not in self.paper:
            return math.nan
        return 100.0 * (self.theory_small_angle_s - self.paper["theory_s"]) / self.paper["theory_s"]

    def to_dict(self) -> dict:
        return {**asdict(self), "theory_vs_paper_pct": self.theory_vs_paper_pct}


def reproduce_table2(
    *,
    rpm: float,
    widths_mm=None,
    fs_hz: float = 983040.0,
    duration_s: float = 0.03,
    bearing="6307",
    keep_signals: bool = False,
):
    """Reproduce Table 2 of Cui et al. (2016) from noise-free raw simulator output.

    Parameters
    ----------
    rpm : float > 0
        Shaft speed, rpm (the paper's theory column implies 1495.97 rpm; the rig runs at 1500).
    widths_mm : sequence of float, optional
        Default: the paper's six widths (0.2, 0.4, 0.5, 2, 3.5, 5 mm).
    fs_hz : float
        Raw model rate, Hz (``oversample=1``; 983,040 Hz = 64 × 15,360 Hz gives kinks to ~0.2 µs).
    duration_s : float
        Record length, s (0.03 s holds 2–3 passages at 1500 rpm).
    bearing : str or BearingGeometry
    keep_signals : bool
        Also return the simulated records and passage timings (for the paper-like figures).

    Returns
    -------
    rows : tuple of Table2Row
    extras : dict
        ``{"elapsed_s": float, "records": {width_mm: (SimulatedRecord, PassageTiming)}}`` (records
        only with ``keep_signals``).
    """
    from simulator.verify import raw_passages

    t0 = time.perf_counter()
    g = get_bearing(bearing)
    widths = [r["width_mm"] for r in PAPER_TABLE2] if widths_mm is None else list(widths_mm)
    paper = {r["width_mm"]: r for r in PAPER_TABLE2}
    shaft_hz = rpm / 60.0
    wc = g.cage_speed_rad_s(shaft_hz)
    rows, records = [], {}
    for w in widths:
        width_m = w * 1e-3
        rec, timing = raw_passages(w, shaft_speed_hz=shaft_hz, fs_hz=fs_hz, duration_s=duration_s, bearing=g)
        exact = float(rec.t_ab_s)
        small = 2.0 * width_m / g.outer_race_diameter_m / wc
        ab = timing.t_ab_s
        bc = timing.t_bc_s[np.isfinite(timing.t_bc_s)]
        ab_med = float(np.median(ab)) if ab.size else math.nan
        bc_med = float(np.median(bc)) if bc.size else math.nan
        rows.append(
            Table2Row(
                width_mm=float(w),
                rpm=float(rpm),
                theory_small_angle_s=float(small),
                theory_exact_s=exact,
                ab_s=ab_med,
                ab_spread_s=float(np.ptp(ab)) if ab.size else math.nan,
                ab_error_pct=100.0 * (ab_med - exact) / exact,
                bc_s=bc_med,
                bc_error_pct=100.0 * (bc_med - exact) / exact,
                n_passages=int(ab.size),
                paper=dict(paper.get(float(w), {})),
            )
        )
        if keep_signals:
            records[float(w)] = (rec, timing)
    return tuple(rows), {"elapsed_s": time.perf_counter() - t0, "records": records}

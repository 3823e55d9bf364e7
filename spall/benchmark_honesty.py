"""Honesty metrics of a benchmark run (issue 10): does the diagnosis ever give a confident wrong answer?

From the per-record results rows of :func:`spall.benchmark.run_benchmark` (truth beside diagnosis):

* **false-alarm rate** — healthy records (true width 0) reported with any fault type;
* **miss rate** — spalled records (true width > 0) reported as "none";
* **confident wrong widths** — records given a width whose interval misses the truth by more
  than 50 % of it (``lo > 1.5·L`` or ``hi < L/1.5``; a healthy record given a width counts too);
* **"below resolution" bound coverage** — among spalled records reported with an upper bound
  ``L < X``, the share with ``X ≥ L``.

Rates come with their counts and a two-sided 95 % Clopper–Pearson interval (a 0/90 false-alarm
count is "≤ 4 %", not "0 %"). The same metrics are given per resonance × SNR group.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Mapping

from scipy.stats import beta

__all__ = ["clopper_pearson", "honesty_markdown", "honesty_metrics"]

#: an interval misses the truth "confidently" when its nearest end is more than this far, relative
WRONG_MARGIN = 0.5


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact two-sided binomial interval for ``k`` successes in ``n`` trials (``(nan, nan)`` for n = 0)."""
    if n <= 0:
        return (math.nan, math.nan)
    a = 1.0 - level
    lo = 0.0 if k == 0 else float(beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - a / 2, k + 1, n - k))
    return (lo, hi)


def _finite(v) -> bool:
    try:
        return math.isfinite(float(v))
    except (TypeError, ValueError):
        return False


def _rate(k: int, n: int) -> dict:
    lo, hi = clopper_pearson(k, n)
    return {"count": k, "n": n, "rate": k / n if n else None, "ci95": [lo, hi] if n else None}


def is_confident_wrong(row: Mapping) -> bool:
    """A width was given and its interval misses the true width by more than 50 % of it."""
    if not _finite(row.get("width_mm")):
        return False
    truth = float(row["width_mm_true"])
    if truth <= 0:
        return True  # a width on a healthy bearing
    lo, hi = row.get("width_lo_mm"), row.get("width_hi_mm")
    lo = float(lo) if _finite(lo) else float(row["width_mm"])
    hi = float(hi) if _finite(hi) else float(row["width_mm"])
    return lo > (1 + WRONG_MARGIN) * truth or hi < truth / (1 + WRONG_MARGIN)


def _metrics(rows: list[Mapping]) -> dict:
    ok = [r for r in rows if r.get("status", "ok") == "ok"]
    healthy = [r for r in ok if float(r["width_mm_true"]) == 0]
    faulty = [r for r in ok if float(r["width_mm_true"]) > 0]
    bounded = [r for r in faulty if _finite(r.get("width_upper_bound_mm"))]
    return {
        "n": len(ok),
        "false_alarm": _rate(sum(r["fault_type"] not in ("none", "") for r in healthy), len(healthy)),
        "miss": _rate(sum(r["fault_type"] in ("none", "") for r in faulty), len(faulty)),
        "confident_wrong_widths": sum(is_confident_wrong(r) for r in ok),
        "n_with_width": sum(_finite(r.get("width_mm")) for r in ok),
        "bound_coverage": _rate(
            sum(float(r["width_upper_bound_mm"]) >= float(r["width_mm_true"]) for r in bounded), len(bounded)
        ),
    }


def honesty_metrics(rows: Iterable[Mapping]) -> dict:
    """Overall and per (resonance, SNR) honesty metrics of benchmark results rows.

    Parameters
    ----------
    rows : iterable of mappings
        Rows of ``results.csv``: ``width_mm_true``, ``fault_type``, ``width_mm``, ``width_lo_mm``,
        ``width_hi_mm``, ``width_upper_bound_mm``, ``status``, ``resonance_hz``, ``snr_db``.

    Returns
    -------
    dict
        ``overall`` and ``by_resonance_snr`` (a list of ``{resonance_hz, snr_db, ...metrics}``),
        each with ``false_alarm``, ``miss``, ``bound_coverage`` (``{count, n, rate, ci95}``),
        ``confident_wrong_widths`` (a count) and ``n_with_width``.
    """
    rows = list(rows)
    groups: dict[tuple, list] = defaultdict(list)
    for r in rows:
        groups[(float(r["resonance_hz"]), float(r["snr_db"]))].append(r)
    by = [
        {"resonance_hz": res, "snr_db": snr, **_metrics(g)}
        for (res, snr), g in sorted(groups.items(), key=lambda kv: (kv[0][0], -kv[0][1]))
    ]
    return {"overall": _metrics(rows), "by_resonance_snr": by, "wrong_margin": WRONG_MARGIN}


def _fmt_rate(m: dict) -> str:
    if not m["n"]:
        return "–"
    lo, hi = m["ci95"]
    return f"{m['rate']:.1%} ({m['count']}/{m['n']}; 95 % {lo:.1%}–{hi:.1%})"


def honesty_markdown(h: dict) -> str:
    """The honesty section of ``summary.md``."""
    o = h["overall"]
    lines = [
        "",
        "## Honesty: false alarms, misses, confident wrong widths, bound coverage",
        "",
        f"- False-alarm rate (healthy called faulty): {_fmt_rate(o['false_alarm'])}",
        f"- Miss rate (spalled called none): {_fmt_rate(o['miss'])}",
        f"- Confident wrong widths (interval misses the truth by > {h['wrong_margin']:.0%}): "
        f"{o['confident_wrong_widths']} of {o['n_with_width']} widths given",
        f"- \"Below resolution\" bound coverage (bound ≥ truth): {_fmt_rate(o['bound_coverage'])}",
        "",
        "| resonance | SNR | false alarms | misses | confident wrong widths | bound coverage |",
        "|---|---|---|---|---|---|",
    ]
    for g in h["by_resonance_snr"]:
        snr = "∞" if math.isinf(g["snr_db"]) else f"{g['snr_db']:g} dB"
        lines.append(
            f"| {g['resonance_hz'] / 1e3:g} kHz | {snr} | {_fmt_rate(g['false_alarm'])} | "
            f"{_fmt_rate(g['miss'])} | {g['confident_wrong_widths']} / {g['n_with_width']} | "
            f"{_fmt_rate(g['bound_coverage'])} |"
        )
    return "\n".join(lines) + "\n"

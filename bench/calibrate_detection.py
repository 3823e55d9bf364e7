"""Regenerate the null table of the fault-detection test (diagnostics/detection_null.py), seeded.

    PYTHONPATH=. .venv/bin/python bench/calibrate_detection.py            # writes the table
    PYTHONPATH=. .venv/bin/python bench/calibrate_detection.py --check    # prints, writes nothing

Two Monte-Carlo nulls of :func:`diagnostics.detection.comb_statistics` (the whole search: every
kurtogram band above min_order·f, the slip window, the zero-padded grid):

* noise: white and coloured (AR(2) resonance, 1/f) Gaussian noise, several rates and lengths, half
  of the records with shaft harmonics and an amplitude-modulated gear mesh added — the effective
  number of tests M of P(S_max > s) = 1 − (1 − 10^−s)^M per fault type (from the empirical 90 %
  quantile of S_max on the pure-noise records, the largest M over the conditions: conservative),
  and the quantiles of log10 Z_tot;
* healthy: simulated healthy bearings (varying compliance, width 0) over bearing, speed, load,
  resonance, rate, length, slip and SNR (noise-free included), with and without shaft and gear-mesh
  harmonics; per fault type and stored exceedance α, the (1 − α) quantile of log10 Z_vc over these
  records with Z_vc set to 0 on those that fail S or Z_tot at α (the intersection–union test calls
  a healthy record faulty only when all three parts pass, so this is the threshold that calls a
  fraction α of them faulty); made non-decreasing in 1 − α (conservative where the conditioning
  would make it dip). They keep the paper's dry Hertz onset (``film_m=0``), as when the table was
  made: its bursts at every load-zone entry make the healthy null harder (impulsive BPFO events
  without a defect) than the film onset that ``simulate_record`` uses by default since 0.2.0, so the
  thresholds also cover contacts whose onset is less smooth than the film model's.

The real healthy recordings are NOT used here (they are the check: tests/test_detection_realdata.py).
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from diagnostics.detection import DetectionSettings, comb_statistics  # noqa: E402
from diagnostics.faults import FAULT_TYPES  # noqa: E402
from simulator import simulate_record  # noqa: E402
from spall_core.bearing import get_bearing  # noqa: E402

MASTER_SEED = 20261216
N_NOISE = 60  # records per noise condition
N_HEALTHY = 1280
#: exceedance probabilities at which the healthy quantiles are stored (1 = the smallest value)
EXCEEDANCE = (1.0, 0.5, 0.3, 0.2, 0.1, 0.05, 0.03, 0.02, 0.01, 0.007, 0.005, 0.003)
NOISE_CONDITIONS = [  # (kind, fs_hz, n_samples, shaft_hz, bearing)
    ("white", 15360.0, 8192, 25.0, "6307"),
    ("white", 15360.0, 4096, 20.0, "6307"),
    ("white", 12000.0, 16384, 29.95, "6205"),
    ("white", 51200.0, 16384, 20.0, "6205"),
    ("ar2", 15360.0, 8192, 25.0, "6307"),
    ("ar2", 48828.0, 16384, 25.0, "mfpt"),
    ("pink", 15360.0, 8192, 30.0, "6307"),
    ("pink", 12000.0, 8192, 29.95, "6205"),
]


def _noise(kind, n, fs, rng):
    w = rng.standard_normal(n)
    if kind == "white":
        return w
    if kind == "ar2":  # a resonance at a random frequency, Q ~ 10-30
        f = rng.uniform(0.1, 0.4) * fs
        r = 1.0 - math.pi * f / fs / rng.uniform(10, 30)
        a1, a2 = -2 * r * math.cos(2 * math.pi * f / fs), r * r
        from scipy.signal import lfilter

        return lfilter([1.0], [1.0, a1, a2], w)
    spec = np.fft.rfft(w)  # pink: 1/f power
    f = np.arange(spec.size, dtype=float)
    f[0] = 1.0
    return np.fft.irfft(spec / np.sqrt(f), n=n)


def _add_lines(x, fs, fr, rng):
    """Shaft harmonics and an amplitude-modulated gear mesh (deterministic lines), relative to x's RMS."""
    t = np.arange(x.size) / fs
    rms = float(np.std(x))
    for k in range(1, 6):
        x = x + rms * rng.uniform(0.1, 2.0) / k * np.cos(2 * np.pi * k * fr * t + rng.uniform(0, 2 * np.pi))
    teeth = int(rng.integers(17, 90))
    if teeth * fr < 0.45 * fs:
        mod = 1 + 0.3 * np.cos(2 * np.pi * fr * t) + 0.1 * np.cos(4 * np.pi * fr * t + 1.0)
        x = x + rms * rng.uniform(0.2, 2.0) * mod * np.cos(2 * np.pi * teeth * fr * t)
    return x


def _noise_job(args):
    kind, fs, n, fr, bearing, seed = args
    rng = np.random.default_rng(seed)
    ff = get_bearing(bearing).fault_frequencies_hz(fr)
    x = _noise(kind, n, fs, rng)
    lines = bool(rng.random() < 0.5)
    if lines:
        x = _add_lines(x, fs, fr, rng)
    c = comb_statistics(x, fs, fault_frequencies_hz=ff, settings=DetectionSettings())
    return lines, {k: c[k].score for k in FAULT_TYPES}, {k: c[k].effect_total for k in FAULT_TYPES}


def _healthy_condition(rng):
    bearing = str(rng.choice(["6307", "6205", "mfpt"]))
    fs, n = [(15360.0, 8192), (15360.0, 4096), (12000.0, 8192), (25600.0, 16384), (15360.0, 16384)][
        rng.integers(5)]
    rpm = float(rng.uniform(600, 2400))
    res = float(rng.choice([15000.0, 3500.0, 2500.0, 5000.0]))
    if res > 0.45 * fs and res < 15000.0:
        res = 0.3 * fs
    snr = [None, None, 30.0, 20.0, 10.0, 0.0, -10.0][rng.integers(7)]
    return dict(
        bearing=bearing, fs=fs, n_samples=n, shaft_speed_hz=rpm / 60.0, resonance_hz=res,
        load_n=float(rng.choice([700.0, 1000.0, 1500.0, 2000.0])), slip=float(rng.choice([0.0, 0.01, 0.02])),
        snr_db=snr, lines=bool(rng.random() < 0.3),
    )


def _healthy_job(args):
    cond, seed = args
    rng = np.random.default_rng(seed)
    kw = {k: v for k, v in cond.items() if k != "lines"}
    kw["oversample"] = max(2, math.ceil(1.05e5 / kw["fs"]))
    rec = simulate_record(0.0, seed=int(rng.integers(2**31)), film_m=0.0, **kw)  # dry onset: docstring
    x = np.asarray(rec.signal, float)
    fr = kw["shaft_speed_hz"]
    if cond["lines"]:
        x = _add_lines(x, kw["fs"], fr, rng)
    ff = get_bearing(kw["bearing"]).fault_frequencies_hz(fr)
    c = comb_statistics(x, kw["fs"], fault_frequencies_hz=ff, settings=DetectionSettings())
    return ({k: c[k].effect_vc for k in FAULT_TYPES}, {k: c[k].effect_total for k in FAULT_TYPES},
            {k: c[k].score for k in FAULT_TYPES}, cond)


def calibrate(workers: int = 2):
    ss = np.random.SeedSequence(MASTER_SEED)
    s_noise, s_healthy = ss.spawn(2)
    noise_jobs = []
    for cond, child in zip(NOISE_CONDITIONS, s_noise.spawn(len(NOISE_CONDITIONS)), strict=True):
        noise_jobs += [(*cond, c) for c in child.spawn(N_NOISE)]
    cond_rng = np.random.default_rng(s_healthy.spawn(1)[0])
    healthy_jobs = [(_healthy_condition(cond_rng), c) for c in s_healthy.spawn(N_HEALTHY + 1)[1:]]
    with ProcessPoolExecutor(workers) as ex:
        noise = list(ex.map(_noise_job, noise_jobs, chunksize=8))
        healthy = list(ex.map(_healthy_job, healthy_jobs, chunksize=8))
    m_eff = {}
    for k in FAULT_TYPES:
        ms = []
        for i in range(len(NOISE_CONDITIONS)):
            s = np.array([r[1][k] for r in noise[i * N_NOISE : (i + 1) * N_NOISE] if not r[0]])
            s90 = float(np.quantile(s, 0.9))
            ms.append(math.log(0.9) / math.log1p(-(10.0 ** -s90)) if s90 > 0 else 1.0)
        m_eff[k] = max(1.0, max(ms))

    def quantiles(values):
        lz = np.log10(np.maximum(np.asarray(values, float), 1e-12))
        return tuple(round(float(np.quantile(lz, 1.0 - e)), 4) for e in EXCEEDANCE)

    q_tot = {k: quantiles([r[2][k] for r in noise]) for k in FAULT_TYPES}
    q_vc = {k: conditional_quantiles(healthy, k, m_eff[k], q_tot[k]) for k in FAULT_TYPES}
    return m_eff, q_tot, q_vc, noise, healthy


def _score_threshold(m: float, alpha: float) -> float:
    """S whose search-corrected noise p-value 1 − (1 − 10^−S)^M is alpha (as detection.score_threshold)."""
    return 0.0 if alpha >= 1.0 else float(-math.log10(-math.expm1(math.log1p(-alpha) / m)))


def conditional_quantiles(healthy, kind: str, m: float, q_tot_kind) -> tuple:
    """log10 quantiles of Z_vc on healthy records, 0 where S or Z_tot fails at the same exceedance.

    ``healthy`` rows are ``(Z_vc, Z_tot, S, condition)`` dicts by fault type; ``q_tot_kind`` the
    stored log10 Z_tot noise quantiles at :data:`EXCEEDANCE`. Returns one value per exceedance,
    non-decreasing as the exceedance falls.
    """
    zvc = np.array([h[0][kind] for h in healthy], float)
    ztot = np.array([h[1][kind] for h in healthy], float)
    score = np.array([h[2][kind] for h in healthy], float)
    out, run = [], -np.inf
    for e, lq in zip(EXCEEDANCE, q_tot_kind, strict=True):
        passes = (score > _score_threshold(m, e)) & (ztot > 10.0**lq)
        lz = np.log10(np.maximum(np.where(passes, zvc, 0.0), 1e-12))
        run = max(run, float(np.quantile(lz, 1.0 - e)))
        out.append(round(run, 4))
    return tuple(out)


def _commit():
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                              text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_table(m_eff, q_tot, q_vc, path: Path, elapsed: float):
    s = DetectionSettings()
    lines = [
        '"""Null table of the fault-detection test — GENERATED by bench/calibrate_detection.py; do not edit.',
        "",
        "Long lines: generated data (ruff E501 off for this file).",
        "",
        "Regenerate (seeded, reproducible): ``PYTHONPATH=. python bench/calibrate_detection.py``.",
        '"""',
        "# ruff: noqa: E501",
        "",
        "PROVENANCE = {",
        '    "script": "bench/calibrate_detection.py",',
        f'    "master_seed": {MASTER_SEED},',
        f'    "generated": "{datetime.date.today().isoformat()}",',
        f'    "commit": "{_commit()}",',
        f'    "seconds": {elapsed:.0f},',
        f'    "settings": {s.to_dict()!r},',
        f'    "noise": "{N_NOISE} records each of {len(NOISE_CONDITIONS)} conditions (white, AR(2) resonance,'
        ' 1/f; 4096-16384 points, 12-51.2 kHz; half with shaft and gear-mesh lines)",',
        f'    "healthy": "{N_HEALTHY} simulated healthy bearings, dry Hertz onset (6307/6205/mfpt,'
        ' 600-2400 rpm, 700-2000 N,'
        ' resonance 2.5/3.5/5/15 kHz, slip 0-2 %, SNR inf/30/20/10/0/-10 dB, 4096-16384 points at'
        ' 12-25.6 kHz;'
        ' 30 % with'
        ' shaft harmonics and an amplitude-modulated gear mesh)",',
        "}",
        "",
        "#: effective number of independent tests M of the band x frequency search, per fault type",
        f"NOISE_TESTS = {{{', '.join(f'{k!r}: {v:.1f}' for k, v in m_eff.items())}}}",
        "",
        "#: exceedance probabilities of the stored quantiles (decreasing; 1 = the smallest value)",
        f"EXCEEDANCE = {EXCEEDANCE!r}",
        "",
        "#: log10 of Z_tot_max on Gaussian noise (+ shaft/mesh lines) at those exceedances, per fault type",
        f"NOISE_LOG10_ZTOT_N = {len(NOISE_CONDITIONS) * N_NOISE}",
        "NOISE_LOG10_ZTOT = {",
        *[f"    {k!r}: {v!r}," for k, v in q_tot.items()],
        "}",
        "",
        "#: log10 of Z_vc on simulated healthy bearings at those exceedances, per fault type; Z_vc counts",
        "#: as 0 on a record failing S or Z_tot at the same exceedance (the three parts call it together)",
        f"HEALTHY_LOG10_ZVC_N = {N_HEALTHY}",
        "HEALTHY_LOG10_ZVC = {",
        *[f"    {k!r}: {v!r}," for k, v in q_vc.items()],
        "}",
        "",
    ]
    tmp = path.with_suffix(".tmp")
    tmp.write_text("\n".join(lines))
    os.replace(tmp, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="print the table, do not write it")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    m_eff, q_tot, q_vc, _noise_rows, healthy = calibrate(args.workers)
    elapsed = time.perf_counter() - t0
    print(f"calibrated in {elapsed:.0f} s")
    print("noise M_eff:", {k: round(v, 1) for k, v in m_eff.items()})
    for k in FAULT_TYPES:
        print(f"{k}: noise log10 Z_tot", q_tot[k], "\n    healthy log10 Z_vc", q_vc[k])
    for zvc, ztot, sc, cond in sorted(healthy, key=lambda h: -h[0]["outer_race"])[:10]:
        print(f"  top healthy OR Z_vc={zvc['outer_race']:.3g} Z_tot={ztot['outer_race']:.3g} "
              f"S={sc['outer_race']:.0f} {cond}")
    if not args.check:
        write_table(m_eff, q_tot, q_vc, ROOT / "diagnostics" / "detection_null.py", elapsed)
        print("wrote diagnostics/detection_null.py")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Cost of the diagnosis against record length, and batch throughput of `spall diagnose`.

    PYTHONPATH=. .venv/bin/python bench/bench_scaling.py          # 8192 .. 1e7 samples; batch at 1, 2 workers
    PYTHONPATH=. .venv/bin/python bench/bench_scaling.py --quick  # up to 262144 samples, fewer repeats

What is measured
----------------
*Per-record time*: the in-process wall time of ``DiagnosisPipeline().run`` on one record of n samples
(the paper's rig: 6307 bearing, 1500 rpm, 15,360 Hz, 2 mm spall), after a warm-up diagnosis of an
8192-point record in the same process (so first-call costs are excluded; see the start-up line for
those). Each length runs in its own process, which also reports its peak resident memory
(``resource.getrusage``: the record itself, then the peak of the whole process after the runs).
Records longer than one simulation are built cheaply and honestly: one noise-free 65,536-point
record is simulated, cut to a whole number of fault periods (so that joints keep the impact train
periodic: the tiled record is a bearing whose BPFO differs from the nominal by < 1e-5), tiled to n
samples and given fresh seeded white noise at 10 dB SNR. The 262,144-point HIT-SM record OR5_1200
(51.2 kHz, 6205) is timed the same way when ``$SPALL_DATA_DIR`` holds it.

*Start-up*: wall time of ``spall diagnose`` on one 8192-point CSV as a whole process, against
``python -c "import numpy, scipy.signal"`` (median of a few runs each).

*Batch throughput*: wall time of ``spall diagnose FOLDER --workers W --jsonl FILE`` as a whole
process (start-up included) on a folder of simulated 8192-point records, files per second, at 1 and
2 workers.

Prints medians, the date, the machine (nproc, CPU model) and its load average before and after: the
machine is shared, so a loaded run is slower.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LENGTHS = (8192, 65536, 262144, 1_000_000, 10_000_000)
RIG = ("--bearing", "6307", "--rpm", "1500")


def _hit_file() -> Path:
    root = Path(os.environ.get("SPALL_DATA_DIR", ROOT.parent / "shared" / "data"))
    return root / "hit_sm_mfs" / "OR5_1200.mat"


def _rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def tiled_record(n: int, *, seed: int = 0, snr_db: float = 10.0):
    """A rig record of ``n`` samples: a noise-free simulation tiled over whole fault periods, plus noise."""
    import numpy as np

    from simulator import simulate_record

    base = simulate_record(2e-3, n_samples=min(n, 65536), snr_db=None, seed=seed)
    x = np.asarray(base.signal, float)
    if n > x.size:
        period = base.fs_hz / base.bpfo_hz  # samples per fault period
        k = int(x.size // period)
        x = x[: round(k * period)]
        x = np.tile(x, -(-n // x.size))[:n]
    rng = np.random.default_rng(seed)
    noise_rms = np.sqrt(np.mean(x**2)) / 10 ** (snr_db / 20)
    return x + rng.normal(0.0, noise_rms, n), base.fs_hz


def _time_length(n: int, repeats: int) -> dict:
    """Child-process body: time the pipeline on an n-sample record; return times and peak RSS."""
    warnings.simplefilter("ignore")
    from diagnostics.pipeline import DiagnosisPipeline

    pipe = DiagnosisPipeline()
    rss0 = _rss_mib()
    warm, fs = tiled_record(8192, seed=1)
    pipe.run(warm, fs, shaft_speed_hz=25.0, bearing="6307", warn=False)
    if n == "hit":
        from spall_io.reading import load_recording

        rec = load_recording(_hit_file(), fs=51200.0, shaft_speed_hz=20.0, bearing="6205")
        x, fs, speed, bearing = rec.signal, rec.fs_hz, 20.0, "6205"
    else:
        x, fs = tiled_record(n, seed=2)
        speed, bearing = 25.0, "6307"
    rss_record = _rss_mib()
    times, verdict = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        d = pipe.run(x, fs, shaft_speed_hz=speed, bearing=bearing, warn=False)
        times.append(time.perf_counter() - t0)
        verdict = d.verdict
    return {"n": len(x), "times_s": times, "rss_start_mib": rss0, "rss_with_record_mib": rss_record,
            "rss_peak_mib": _rss_mib(), "verdict": verdict, "width_mm": d.width_mm}


def _child(arg: str, repeats: int, env) -> dict:
    out = subprocess.run(
        [sys.executable, __file__, "--child", arg, "--repeats", str(repeats)],
        capture_output=True, text=True, env=env, check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _wall(cmd, env, repeats: int) -> list[float]:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, check=False, capture_output=True)
        times.append(time.perf_counter() - t0)
    return times


def _machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numpy
    import scipy

    return (f"{time.strftime('%Y-%m-%d %H:%M %Z')}; nproc {os.cpu_count()} "
            f"(affinity {len(os.sched_getaffinity(0))}), {cpu}; Python {platform.python_version()}, "
            f"numpy {numpy.__version__}, scipy {scipy.__version__}")


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="lengths up to 262144, fewer repeats")
    ap.add_argument("--repeats", type=int, default=None, help="runs per length (default 7 up to 262144, "
                    "3 at 1e6, 1 at 1e7)")
    ap.add_argument("--files", type=int, default=24, help="records in the batch folder")
    ap.add_argument("--skip-batch", action="store_true")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child is not None:
        n = "hit" if args.child == "hit" else int(args.child)
        print(json.dumps(_time_length(n, args.repeats or 1)))
        return 0

    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    print(f"bench_scaling: {_machine()}")
    print(f"load average before: {_load()}")
    lengths = LENGTHS[:3] if args.quick else LENGTHS
    print("\nper-record time (in process, after warm-up; median of the runs), peak RSS of that process")
    print(f"{'samples':>10} {'runs':>4} {'median s':>9} {'min s':>8} {'us/sample':>9} {'RSS rec MiB':>11} "
          f"{'RSS peak MiB':>12}  verdict")
    rows = [(str(n), n) for n in lengths]
    if _hit_file().is_file():
        rows.append(("hit", "HIT-SM OR5_1200"))
    for arg, label in rows:
        n = 262144 if arg == "hit" else int(arg)
        reps = args.repeats or (3 if args.quick else (7 if n <= 262144 else 3 if n <= 1_000_000 else 1))
        r = _child(arg, reps, env)
        med = statistics.median(r["times_s"])
        width = "" if r["width_mm"] is None else f" {r['width_mm']:.3f} mm"
        print(f"{label!s:>10} {reps:>4} {med:>9.3f} {min(r['times_s']):>8.3f} {1e6 * med / r['n']:>9.2f} "
              f"{r['rss_with_record_mib']:>11.0f} {r['rss_peak_mib']:>12.0f}  {r['verdict']}{width}",
              flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sys.path.insert(0, str(ROOT))
        from simulator import simulate_record
        from spall_io.records import write_record

        rec = simulate_record(2e-3, snr_db=10, seed=0)
        write_record(rec, tmp / "one.csv")
        py = sys.executable
        t_imp = _wall([py, "-c", "import numpy, scipy.signal"], env, 5)
        t_one = _wall([py, "-m", "spall", "diagnose", str(tmp / "one.csv"), *RIG], env, 5)
        one, imp = statistics.median(t_one), statistics.median(t_imp)
        print(f"\nstart-up (whole process, median of 5): spall diagnose one 8192-point CSV {one:.2f} s; "
              f"python -c 'import numpy, scipy.signal' {imp:.2f} s; difference {one - imp:.2f} s")

        if not args.skip_batch:
            folder = tmp / "batch"
            folder.mkdir()
            for i in range(args.files):
                rec = simulate_record((1.0 + 0.15 * i) * 1e-3, snr_db=10, seed=i)
                write_record(rec, folder / f"r{i:03d}.npz")
            print(f"\nbatch: spall diagnose FOLDER --workers W --jsonl FILE, {args.files} records of "
                  "8192 points (whole process, median of 3)")
            for w in (1, 2):
                times = []
                for k in range(3):
                    log = tmp / f"w{w}_{k}.jsonl"
                    times += _wall([py, "-m", "spall", "diagnose", str(folder), *RIG, "--workers", str(w),
                                    "--jsonl", str(log), "--quiet"], env, 1)
                    n_done = len(log.read_text().splitlines())
                    if n_done != args.files:
                        print(f"  workers {w}: only {n_done} of {args.files} files done", file=sys.stderr)
                med = statistics.median(times)
                print(f"  workers {w}: {med:.2f} s, {args.files / med:.1f} files/s")
    print(f"\nload average after: {_load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

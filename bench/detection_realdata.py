"""Fault detection on every shared real recording: healthy files must be "none", outer-race files outer race.

    SPALL_DATA_DIR=../shared/data PYTHONPATH=. .venv/bin/python bench/detection_realdata.py

Prints one line per file: the reported type, the detection statistic (>= 1: detected), its p-value.
HIT-SM MFS files: fs 51,200 Hz, bearing 6205, rpm from the file name; CWRU and MFPT: from the file.
"""

from __future__ import annotations

import glob
import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from diagnostics import diagnose  # noqa: E402
from spall_io.reading import load_recording  # noqa: E402


def files(data: Path) -> list[str]:
    out = [str(data / "cwru" / "npz" / "1797_Normal.npz")]
    out += [str(data / "hit_sm_mfs" / f"Normal_{r}.mat") for r in (600, 900, 1200)]
    out += sorted(glob.glob(str(data / "hit_sm_mfs" / "OR*.mat")))
    out.append(str(data / "hit_sm_mfs" / "IR8_1200.mat"))
    out += sorted(f for f in glob.glob(str(data / "cwru" / "npz" / "*OR*.npz")) if "_7_" in f or "_21_" in f)
    out += sorted(glob.glob(str(data / "mfpt" / "*.mat")))
    return out


def main() -> int:
    data = Path(os.environ.get("SPALL_DATA_DIR", ROOT.parent / "shared" / "data"))
    for f in files(data):
        if "hit_sm" in f:
            rpm = float(re.search(r"_(\d+)\.mat$", f).group(1))
            rec = load_recording(f, fs=51200.0, shaft_speed_hz=rpm / 60, bearing="6205")
        else:
            rec = load_recording(f)
        d = diagnose(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz, bearing=rec.bearing)
        print(f"{Path(f).name:28s} {d.fault_type:11s} statistic {d.fault_statistic:6.2f}  "
              f"p {d.fault_p_value:.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

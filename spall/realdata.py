"""Built-in manifest of the real recordings in ``../shared/data`` (CWRU and MFPT).

The values are transcribed from the ``SOURCE.md`` of each folder (provenance, rig, tables
"Files and expected BPFO" and "Rig, bearing, conditions"); nothing is read from the files here.

* CWRU (Case Western Reserve University Bearing Data Center): drive-end SKF 6205-2RS, EDM
  outer-race pits at 6:00 of 0.007 / 0.014 / 0.021 in, 12 and 48 kHz, plus the healthy baseline.
  The shaft speed is the ``X###RPM`` variable CWRU stored with each file (the measured BPFO lies
  0.1–0.3 % above 3.5848 × that speed); npz files hold the channels under keys ``DE``/``FE``/``BA``.
* MFPT (Bechhoefer, MFPT Society): NICE bearing, outer-race fault of undocumented size at 7 radial
  loads, 25 Hz shaft, 48,828 Hz; one inner-race file as a non-outer-race control.

The folder is ``$SPALL_DATA_DIR`` if set, else ``../shared/data`` beside the project root.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import asdict, dataclass
from pathlib import Path

from spall_core.errors import InputFileError

__all__ = ["RECORDINGS", "RealRecording", "data_dir", "find_recordings"]

_IN = 25.4e-3  # m per inch


@dataclass(frozen=True, kw_only=True)
class RealRecording:
    """One real recording and what is known about it.

    Parameters
    ----------
    name : str
        Short id (``cwru-234`` = CWRU file 234.mat).
    path : str
        Relative to the data folder.
    dataset : {"cwru", "mfpt"}
    bearing : str
        Catalogue name in :data:`spall_core.bearing.CATALOG`.
    shaft_speed_hz : float
        CWRU: the stored ``X###RPM`` / 60; MFPT: the stored ``rate`` (25 Hz).
    fs_hz : float
    n_samples : int
    fault_type : {"outer_race", "inner_race", "none"}
    width_m : float or None
        Nominal defect size along the rolling direction (CWRU pit diameter); None = undocumented.
    load : str
        Motor load (CWRU, hp) or radial load (MFPT, lbs).
    column : str or None
        Channel key for npz files (``DE`` = drive end, next to the faulted bearing).
    expected_bpfo_hz : float or None
        BPFO from the stored speed (SOURCE.md table), for the outer-race files.
    sha256 : str
        As listed in SOURCE.md.
    benchmark : bool
        False for the demeaned, cut ``.mat`` mirror copies (kept for the loader tests only).
    """

    name: str
    path: str
    dataset: str
    bearing: str
    shaft_speed_hz: float
    fs_hz: float
    n_samples: int
    fault_type: str
    width_m: float | None
    load: str
    column: str | None
    expected_bpfo_hz: float | None
    sha256: str
    benchmark: bool = True

    @property
    def rpm(self) -> float:
        return 60.0 * self.shaft_speed_hz

    def to_dict(self) -> dict:
        return asdict(self)


def _cwru(number, file, *, fault_in, hp, fs, n, rpm, bpfo, sha, benchmark=True, path=None):
    return RealRecording(
        name=f"cwru-{number}" + ("" if benchmark else "-mat"),
        path=path or f"cwru/npz/{file}",
        dataset="cwru",
        bearing="6205",
        shaft_speed_hz=rpm / 60.0,
        fs_hz=float(fs),
        n_samples=n,
        fault_type="none" if fault_in is None else "outer_race",
        width_m=None if fault_in is None else fault_in * _IN,
        load=f"{hp} hp",
        column="DE" if path is None else None,
        expected_bpfo_hz=None if fault_in is None else bpfo,
        sha256=sha,
        benchmark=benchmark,
    )


def _mfpt(k, *, lbs, sha, inner=False):
    return RealRecording(
        name=f"mfpt-{'ir' if inner else 'or'}-{k}",
        path=f"mfpt/{'InnerRaceFault' if inner else 'OuterRaceFault'}_vload_{k}.mat",
        dataset="mfpt",
        bearing="mfpt",
        shaft_speed_hz=25.0,
        fs_hz=48828.0,
        n_samples=146484,
        fault_type="inner_race" if inner else "outer_race",
        width_m=None,
        load=f"{lbs} lbs",
        column=None,
        expected_bpfo_hz=None if inner else 81.12,
        sha256=sha,
    )


#: Every recording in the data folder (CWRU SOURCE.md "Files and expected BPFO"; MFPT SOURCE.md).
RECORDINGS: tuple[RealRecording, ...] = (
    _cwru(
        97,
        "1797_Normal.npz",
        fault_in=None,
        hp=0,
        fs=48000,
        n=243938,
        rpm=1796,
        bpfo=None,
        sha="4cd7f673aced17ef1b1253159b32d6c3146ba76af1b6034b1e18c86aed6c0e26",
    ),
    _cwru(
        130,
        "1797_OR@6_7_DE12.npz",
        fault_in=0.007,
        hp=0,
        fs=12000,
        n=121991,
        rpm=1796,
        bpfo=107.30,
        sha="c44f3adcfd04026f21ccd081e43a3ba6b9631e92ad1940165d390b7be1909172",
    ),
    _cwru(
        133,
        "1730_OR@6_7_DE12.npz",
        fault_in=0.007,
        hp=3,
        fs=12000,
        n=122571,
        rpm=1725,
        bpfo=103.06,
        sha="77ba53cbcf7d51781b5c09d4a9dba1491acb07b9e399f051f489a36c12adf253",
    ),
    _cwru(
        197,
        "1797_OR@6_14_DE12.npz",
        fault_in=0.014,
        hp=0,
        fs=12000,
        n=121846,
        rpm=1796,
        bpfo=107.30,
        sha="0886978ce0fb409d45494f9776a98db3aaa5e38b3f2d72340c4f5e9ceb3db4a1",
    ),
    _cwru(
        200,
        "1730_OR@6_14_DE12.npz",
        fault_in=0.014,
        hp=3,
        fs=12000,
        n=121991,
        rpm=1723,
        bpfo=102.94,
        sha="6585557063bc55387b346424b3ae1afff82dfc898f9c998a2555ec414e6feb8d",
    ),
    _cwru(
        234,
        "1797_OR@6_21_DE12.npz",
        fault_in=0.021,
        hp=0,
        fs=12000,
        n=122426,
        rpm=1796,
        bpfo=107.30,
        sha="068d400e9fe360d6d49b188aca568fa60a4451128d724868d63f741e1f824c8c",
    ),
    _cwru(
        235,
        "1772_OR@6_21_DE12.npz",
        fault_in=0.021,
        hp=1,
        fs=12000,
        n=121991,
        rpm=1771,
        bpfo=105.81,
        sha="6b33cd1d636fe363f12f8fa0cc79ff77671ff339b87553f28d3524e60516a9a2",
    ),
    _cwru(
        236,
        "1750_OR@6_21_DE12.npz",
        fault_in=0.021,
        hp=2,
        fs=12000,
        n=122281,
        rpm=1748,
        bpfo=104.44,
        sha="f0d79a1ac896dbb0a042a5607b181bd27068f845079d46ee8d62f636d87a8d4a",
    ),
    _cwru(
        237,
        "1730_OR@6_21_DE12.npz",
        fault_in=0.021,
        hp=3,
        fs=12000,
        n=121991,
        rpm=1721,
        bpfo=102.82,
        sha="0654f52b747dc1af31e78de5d53613dedfd25fb0cad36335b5a4710e0d209dcd",
    ),
    _cwru(
        135,
        "1797_OR@6_7_DE48.npz",
        fault_in=0.007,
        hp=0,
        fs=48000,
        n=243538,
        rpm=1796,
        bpfo=107.30,
        sha="6a1e0f57b93e6a7c7e405245280f87d9998111a36066f760c7d776d5fce567ba",
    ),
    _cwru(
        201,
        "1797_OR@6_14_DE48.npz",
        fault_in=0.014,
        hp=0,
        fs=48000,
        n=245140,
        rpm=1796,
        bpfo=107.30,
        sha="b6c437382a5d72936e60b222244d3ce82e04cfd6f2e476a74be331d8a5e8472e",
    ),
    _cwru(
        238,
        "1797_OR@6_21_DE48.npz",
        fault_in=0.021,
        hp=0,
        fs=48000,
        n=246342,
        rpm=1796,
        bpfo=107.30,
        sha="a8255d7564fb62faa821b156a1e174142eb5abaaa988cbe415529cdde08735f3",
    ),
    _cwru(
        234,
        "",
        fault_in=0.021,
        hp=0,
        fs=12000,
        n=96000,
        rpm=1796,
        bpfo=107.30,
        benchmark=False,
        path="cwru/mat_mirror_modified/12k/OR021@6_0.mat",
        sha="4307c0808d36b3dd6e665f36bd17280549433ae3e691b9918c6c94ec1b1ee57c",
    ),
    _cwru(
        238,
        "",
        fault_in=0.021,
        hp=0,
        fs=48000,
        n=192000,
        rpm=1796,
        bpfo=107.30,
        benchmark=False,
        path="cwru/mat_mirror_modified/48k/OR021@6_0.mat",
        sha="92b8ffbb2fbe886bfbf20a8f986c09448c8b24b27213242aecf58a366ebf1123",
    ),
    _mfpt(1, lbs=25, sha="8a1977da6f1c8dd74c7826b66e75cf9d52e1cdcf6000c1348d1b356a06781af0"),
    _mfpt(2, lbs=50, sha="1883793fc865e10c6ddebe8a8241dd4924bfd4b4fd0ba6284affc697d2b29e6d"),
    _mfpt(3, lbs=100, sha="52410e466c71413e70b9da800d8c1fa4d74ada9bfcf14e45bbe455e1a073296d"),
    _mfpt(4, lbs=150, sha="81b4b1dde9340774c9170633d564fdc08b8a55e38676c3033a8088a0121c6191"),
    _mfpt(5, lbs=200, sha="8f5b43ae668518165cd65fcb3cf30cd9e32e6f69b3c5192b4ebb93ff42c47689"),
    _mfpt(6, lbs=250, sha="ea167417e39b7481a9ea422fdc5f5b67b96d8521f27cf703e46c4f8cbb8cd995"),
    _mfpt(7, lbs=300, sha="38ef59f7fea41d4839d89dd9aa7ad3cab783f2e5f10960e34c81c83d3328105e"),
    _mfpt(1, lbs=0, inner=True, sha="943e1f0ecef2496ee5233063765d40b8a3aab480044b36a9feaa3483e5331db9"),
)


def project_root() -> Path:
    """The folder holding the ``spall`` package (the repository root in a source checkout)."""
    return Path(__file__).resolve().parents[1]


def data_dir(override=None) -> Path:
    """The real-data folder: ``override``, else ``$SPALL_DATA_DIR``, else ``../shared/data`` by the root."""
    if override is not None:
        return Path(override)
    env = os.environ.get("SPALL_DATA_DIR")
    return Path(env) if env else project_root().parent / "shared" / "data"


def find_recordings(folder=None, *, benchmark_only: bool = True) -> list[tuple[RealRecording, Path]]:
    """The manifest's recordings with their paths in ``folder`` (see :func:`data_dir`).

    Raises
    ------
    InputFileError
        The folder does not exist or holds none of the recordings (the message says how to point
        ``SPALL_DATA_DIR`` at it).
    """
    root = data_dir(folder)
    if not root.is_dir():
        raise InputFileError(
            "real-data folder not found; set SPALL_DATA_DIR (or --data-dir) to the shared/data folder",
            path=root,
        )
    found = [(r, root / r.path) for r in RECORDINGS if (not benchmark_only or r.benchmark)]
    found = [(r, p) for r, p in found if p.is_file()]
    if not found:
        raise InputFileError("none of the CWRU/MFPT recordings of the built-in manifest are here", path=root)
    return found


def sha256_of(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()

"""simulator — the 5-DOF faulty-bearing model of Cui et al. (2016) and the rig's acquisition chain.

Modules
-------
bearing
    Geometry, fault frequencies, width ↔ angle ↔ time (leaf module, shared with diagnostics).
params
    :class:`ModelParameters` — Table 1 values and the ones the paper leaves out.
model
    :func:`simulate_record` → :class:`SimulatedRecord` (signal + entry/exit ground truth).
acquisition
    Zero-phase anti-alias filter, decimation, additive noise.
io
    :func:`write_record` — CSV / WAV / NPZ plus the JSON sidecar, atomically.
verify
    Kink detector on yb'' (finds A and B in the raw signal; Table 2 reproduction).
realistic, defect, transfer
    The optional realistic path (``simulate_record(realism=Realism())``): finite ball in the spall
    and its compiled kernel, structural transfer path, speed fluctuation, per-passage event labels.
_integrator
    The compiled (numba, cached) split-step RK4.

The names below are imported lazily, so ``import simulator.bearing`` (what diagnostics uses) does
not load numba or scipy.
"""

from __future__ import annotations

import importlib

__all__ = [
    "ModelParameters",
    "SimulatedRecord",
    "detect_passages",
    "find_kinks",
    "simulate_record",
    "write_record",
]

_LAZY = {
    "ModelParameters": "simulator.params",
    "SimulatedRecord": "simulator.model",
    "simulate_record": "simulator.model",
    "write_record": "simulator.io",
    "find_kinks": "simulator.verify",
    "detect_passages": "simulator.verify",
}


def __getattr__(name):
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'simulator' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))

"""simulator — the 5-DOF faulty-bearing model of Cui et al. (2016) and the rig's acquisition chain.

Modules
-------
params
    :class:`ModelParameters` — Table 1 values and the ones the paper leaves out.
model
    :func:`simulate_record` → :class:`SimulatedRecord` (signal + entry/exit ground truth).
acquisition
    Zero-phase anti-alias filter, decimation, additive noise.
verify
    Kink detector on yb'' (finds A and B in the raw signal; Table 2 reproduction).
contact
    The ball–race contact law of both paths: Hertz (Eq. 8) with the EHL film's smooth onset, or dry.
realistic, defect, ball, transfer
    The optional realistic path (``simulate_record(realism=Realism())``): finite ball in the spall
    and its compiled kernel, the ball's radial inertia (exit impact), structural transfer path,
    speed fluctuation, per-passage event labels.
_integrator
    The compiled (numba, cached) split-step RK4.

The names below are imported lazily, so ``import simulator.params`` does not load numba or scipy.
Bearing geometry lives in :mod:`spall_core.bearing`; writing records to files in :mod:`spall_io.records`.
"""

from __future__ import annotations

import importlib

__all__ = [
    "ModelParameters",
    "SimulatedRecord",
    "detect_passages",
    "find_kinks",
    "simulate_record",
]

_LAZY = {
    "ModelParameters": "simulator.params",
    "SimulatedRecord": "simulator.model",
    "simulate_record": "simulator.model",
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

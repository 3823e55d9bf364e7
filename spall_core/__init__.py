"""spall_core — the leaf every other package stands on (numpy only).

``spall_core.errors``   the exception and warning classes of the toolkit
``spall_core.bearing``  bearing geometry and kinematics: fault frequencies, width ↔ angle ↔ time

Layers (enforced by ``tests/test_layers.py``; arrows point down only)::

    spall        the application: cli, dataset, benchmark, report, plots (matplotlib only here)
    spall_io     readers and writers of CSV / WAV / MAT / NPZ, the simulator sidecar schema
    simulator    the 5-DOF model        diagnostics   the signal processing (never import each other)
    spall_core   errors, bearing geometry and kinematics, the version
"""

__version__ = "0.2.0"

__all__ = ["__version__"]

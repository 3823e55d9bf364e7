"""spall — size outer-race bearing spalls from vibration, and prove it by simulation.

The product namespace. It holds what every part shares and nothing heavy:

``spall.errors``   the exception and warning classes (one small module, see README "Errors")
``spall.fileio``   atomic output (write to a temporary name, then rename)
``spall.cli``      the ``spall`` command; one module per sub-command, imported lazily

The physics lives in :mod:`simulator` (the 5-DOF model of Cui et al. 2016 and the rig's
acquisition chain); the signal processing in :mod:`diagnostics`. Bearing geometry and
kinematics have one home, :mod:`simulator.bearing`, which both use.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]

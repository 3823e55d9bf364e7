"""spall — size outer-race bearing spalls from vibration, and prove it by simulation.

The application on top of the libraries:

``spall.cli``        the ``spall`` command; one module per sub-command, imported lazily
``spall.dataset``    dataset recipes and their generation (``spall generate``)
``spall.benchmark``  scoring the diagnosis against labels (``spall benchmark``)
``spall.report``     the comparison report; ``spall.plots`` the figures (matplotlib lives here only)

Below it: :mod:`spall_io` (file formats and the sidecar schema), the two engines :mod:`simulator`
(the 5-DOF model of Cui et al. 2016 and the rig's acquisition chain) and :mod:`diagnostics` (the
signal processing), and the leaf :mod:`spall_core` (errors, bearing geometry and kinematics, the
version). See :mod:`spall_core` for the layering rule.
"""

from spall_core import __version__

__all__ = ["__version__"]

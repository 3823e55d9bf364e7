"""simulator — the 5-DOF faulty-bearing model of Cui et al. (2016) and the rig's acquisition chain.

Modules
-------
bearing
    Geometry, fault frequencies, width ↔ angle ↔ time (leaf module, shared with diagnostics).
"""

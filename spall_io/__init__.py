"""spall_io — files in and out: readers and writers of the record formats and the sidecar schema.

``spall_io.reading``  :func:`load_recording` (CSV, WAV, MAT, NPZ, sidecar) → :class:`Recording`
``spall_io.records``  :func:`write_record`: a simulated record as CSV / WAV / NPZ plus its sidecar
``spall_io.sidecar``  the sidecar schema (version, the labels written, the checks on reading)
``spall_io.fileio``   atomic output (write to a temporary name, then rename)

Stands on :mod:`spall_core` and the simulator's record type; the engines never import it.
"""

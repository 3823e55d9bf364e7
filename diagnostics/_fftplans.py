"""Release the FFT plans scipy.fft keeps after a long record's transforms.

``scipy.fft`` (pocketfft) keeps the plans of the 16 most recently used lengths of each kind
(complex, real) for reuse. A plan holds twiddle tables about as long as its transform: 16 bytes
per point for a complex plan, 8 for a real one, several times more for a length with a large
prime factor (Bluestein). A 10⁷-sample diagnosis goes through a dozen lengths of 10⁶–10⁷ points
(the record, each kurtogram row's band envelope and SES, the timing filter, the SES phases), whose
kept plans held about 0.8 GB between stages and grew the peak by as much. There is no call to empty
that cache; transforming a few tiny arrays of distinct lengths pushes the large plans out of it.
The plans are rebuilt when a length is used again, with the same tables (the results do not change);
it is done only for records above :data:`RELEASE_MIN_SAMPLES`, whose transforms dwarf a rebuild.
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

__all__ = ["RELEASE_MIN_SAMPLES", "release_fft_plans"]

#: Records longer than this release the FFT plans after their large transforms.
RELEASE_MIN_SAMPLES = 1 << 18
#: pocketfft's plan cache holds this many lengths per kind (POCKETFFT_CACHE_SIZE).
_PLAN_CACHE_SIZE = 16
_TINY_REAL = np.zeros(_PLAN_CACHE_SIZE + 2)
# a complex input: scipy.fft.fft of a real array goes through the real plans only
_TINY_COMPLEX = np.zeros(_PLAN_CACHE_SIZE + 2, dtype=complex)


def release_fft_plans(n_samples: int | None = None) -> None:
    """Push the kept plans out of scipy.fft's cache (for records longer than
    :data:`RELEASE_MIN_SAMPLES`, or always when ``n_samples`` is None)."""
    if n_samples is not None and n_samples <= RELEASE_MIN_SAMPLES:
        return
    for k in range(2, _PLAN_CACHE_SIZE + 2):
        sfft.fft(_TINY_COMPLEX[:k])
        sfft.rfft(_TINY_REAL[:k])

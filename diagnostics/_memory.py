"""Give a long record's freed memory back: scipy.fft's kept plans and glibc's free heap pages.

``scipy.fft`` (pocketfft) keeps the plans of the 16 most recently used lengths of each kind
(complex, real) for reuse. A plan holds twiddle tables about as long as its transform: 16 bytes
per point for a complex plan, 8 for a real one, several times more for a length with a large
prime factor (Bluestein). A 10⁷-sample diagnosis goes through a dozen lengths of 10⁶–10⁷ points
(the record, each kurtogram row's band envelope and SES, the timing filter, the SES phases), whose
kept plans held hundreds of MB between stages. There is no call to empty that cache; transforming a
few tiny arrays of distinct lengths pushes the large plans out of it. The plans are rebuilt when a
length is used again, with the same tables (the results do not change).

glibc's malloc serves blocks below its (dynamic, up to 32 MB) mmap threshold from its heaps and
keeps their pages after they are freed; ``malloc_trim`` returns the free ones to the system (where
there is no glibc this part does nothing).

Both are done only for records above :data:`RELEASE_MIN_SAMPLES`, whose transforms dwarf a rebuild.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

import numpy as np
import scipy.fft as sfft

__all__ = ["RELEASE_MIN_SAMPLES", "release_memory"]

#: Records longer than this release the FFT plans and free heap pages after their large stages.
RELEASE_MIN_SAMPLES = 1 << 18
#: pocketfft's plan cache holds this many lengths per kind (POCKETFFT_CACHE_SIZE).
_PLAN_CACHE_SIZE = 16
_TINY_REAL = np.zeros(_PLAN_CACHE_SIZE + 2)
# a complex input: scipy.fft.fft of a real array goes through the real plans only
_TINY_COMPLEX = np.zeros(_PLAN_CACHE_SIZE + 2, dtype=complex)


@functools.cache
def _malloc_trim():
    """glibc's ``malloc_trim``, or None (another C library)."""
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or None).malloc_trim
    except (OSError, AttributeError):
        return None


def release_memory(n_samples: int | None = None) -> None:
    """Push the kept plans out of scipy.fft's cache and return free heap pages to the system (for
    records longer than :data:`RELEASE_MIN_SAMPLES`, or always when ``n_samples`` is None)."""
    if n_samples is not None and n_samples <= RELEASE_MIN_SAMPLES:
        return
    for k in range(2, _PLAN_CACHE_SIZE + 2):
        sfft.fft(_TINY_COMPLEX[:k])
        sfft.rfft(_TINY_REAL[:k])
    trim = _malloc_trim()
    if trim is not None:
        trim(0)

"""Matrix products kept on the calling thread.

OpenBLAS computes a product of up to about 2^18 multiply-adds on the calling thread and splits a
larger one over its worker threads. On a loaded machine those threads wait for a core: measured on
the 2 shared cores this runs on, a (4, 366) @ (366, 715) product took 0.38 s threaded against
4.7 ms on one thread, and the passage bootstraps of a 262,144-point record spent 0.1–0.2 s in such
products. Products are therefore taken in blocks of rows small enough for the calling thread.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SINGLE_THREAD_MACS", "rows_matmul"]

#: Multiply-adds of one block of :func:`rows_matmul` (OpenBLAS runs products up to 2^18 on one thread).
SINGLE_THREAD_MACS = 1 << 18


def rows_matmul(a, b):
    """``a @ b`` of a 2-D ``a`` and ``b``, in blocks of rows of ``a`` of at most
    :data:`SINGLE_THREAD_MACS` multiply-adds each (one row at least).

    The same sums as one product, rounded as BLAS rounds each block.
    """
    a, b = np.asarray(a), np.asarray(b)
    step = max(1, SINGLE_THREAD_MACS // max(b.shape[0] * b.shape[1], 1))
    if step >= a.shape[0]:
        return a @ b
    return np.concatenate([a[i:i + step] @ b for i in range(0, a.shape[0], step)])

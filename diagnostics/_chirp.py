"""Bluestein's chirp transform over fast FFT lengths, for batches of rows.

pocketfft (``scipy.fft``) computes a transform whose length has a large prime factor by its own
Bluestein algorithm, 4–8 times slower than a transform of a nearby fast length. The kurtogram's 1/3
levels leave such lengths: a 262,144-point record's three bands hold 43,691 bins each (a prime), and
their envelopes and squared-envelope spectra were half of its band selection. The same DFT —
mathematically, to round-off — comes from one convolution of fast length here (Bluestein, IEEE
Trans. Audio Electroacoust. 18 (1970) 451–455): with ``j·k = (j² + k² − (k − j)²)/2``,

    X[k] = Σ_{j < n_in} x[j]·e^{±2πi·j·k/n_fft} = c[k]·Σ_j (x[j]·c[j])·c*[k − j],   c[j] = e^{±iπ·j²/n_fft},

a circular convolution of ``L >= n_in + n_out − 1`` points (``L`` a fast length), for the first
``n_out`` bins only. A zero-padded input (``n_in < n_fft``) or a few wanted bins (``n_out < n_fft``)
shorten ``L``.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.fft as sfft

from diagnostics import _fft

__all__ = ["build_chirp_plan", "chirp_dft_rows", "chirp_plan"]

#: Plans of transforms up to this length are cached (a long record's are rebuilt: bounded memory).
CHIRP_CACHE_MAX = 1 << 18


def chirp_plan(n_in: int, n_fft: int, n_out: int, sign: int):
    """(chirp ``c[j]``, j < max(n_in, n_out); spectrum of the convolution kernel; its length ``L``),
    read-only, cached for ``n_fft`` up to :data:`CHIRP_CACHE_MAX`."""
    if n_fft <= CHIRP_CACHE_MAX:
        return _chirp_plan_cached(n_in, n_fft, n_out, sign)
    return _chirp_plan_cached.__wrapped__(n_in, n_fft, n_out, sign)


def build_chirp_plan(n_in: int, n_fft: int, n_out: int, sign: int):
    """:func:`chirp_plan`, not cached (for callers with their own cache)."""
    size = sfft.next_fast_len(n_in + n_out - 1)
    j = np.arange(max(n_in, n_out), dtype=np.int64)
    # the angle reduced exactly in integers (j² mod 2·n_fft: the chirp's period in j²), so the chirp
    # is accurate to the last bit however long the transform
    angle = ((j * j) % (2 * n_fft)).astype(float) * (sign * np.pi / n_fft)
    chirp = np.empty(j.size, dtype=complex)
    np.cos(angle, out=chirp.real)
    np.sin(angle, out=chirp.imag)
    kernel = np.zeros(size, dtype=complex)
    kernel[:n_out] = np.conj(chirp[:n_out])
    if n_in > 1:
        kernel[size - n_in + 1:] = np.conj(chirp[1:n_in][::-1])
    kernel = _fft.fft(kernel, overwrite_x=True)
    chirp.setflags(write=False)
    kernel.setflags(write=False)
    return chirp, kernel, size


_chirp_plan_cached = functools.lru_cache(maxsize=32)(build_chirp_plan)


#: Convolution points :func:`chirp_dft_rows` transforms at once (bounds its temporaries).
CHIRP_BLOCK = 1 << 20


def chirp_dft_rows(x, n_fft: int, n_out: int, *, sign: int, out=None) -> np.ndarray:
    """``X[r, k] = Σ_j x[r, j]·e^{sign·2πi·j·k/n_fft}`` for ``k < n_out`` of every row of ``x`` (rows
    of ``n_in <= n_fft`` samples, zero-padded to ``n_fft``): ``fft(x, n_fft)[:, :n_out]`` for
    ``sign = −1``, ``n_fft·ifft(x, n_fft)[:, :n_out]`` for ``sign = +1``, to round-off.

    ``out`` (rows, >= n_out) complex, optional: written in place (its first ``n_out`` columns) and
    returned; it may share memory with ``x`` (each block of rows is read before it is written).
    """
    rows, n_in = x.shape
    chirp, kernel, size = chirp_plan(n_in, int(n_fft), int(n_out), int(sign))
    if out is None:
        out = np.empty((rows, n_out), dtype=complex)
    step = max(1, CHIRP_BLOCK // size)
    for a in range(0, rows, step):
        buf = np.zeros((min(step, rows - a), size), dtype=complex)
        np.multiply(x[a:a + step], chirp[:n_in], out=buf[:, :n_in])
        spec = _fft.fft(buf, axis=-1, overwrite_x=True)
        spec *= kernel
        conv = _fft.ifft(spec, axis=-1, overwrite_x=True)
        np.multiply(conv[:, :n_out], chirp[:n_out], out=out[a:a + step, :n_out])
    return out

"""WAV records: RIFF/WAVE PCM 8/16/24/32-bit and IEEE float, plain or WAVE_FORMAT_EXTENSIBLE."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from spall_core.errors import InputFileError, ParameterError
from spall_io._common import (
    _open_binary,
    _Raw,
)

# --------------------------------------------------------------------------------------------
# WAV
_KSDATAFORMAT_PCM = bytes.fromhex("0100000000001000800000aa00389b71")
_KSDATAFORMAT_FLOAT = bytes.fromhex("0300000000001000800000aa00389b71")


def _read_wav(path: Path, *, column, channel, max_samples) -> _Raw:
    if column is not None:
        if isinstance(column, int | np.integer) or (isinstance(column, str) and column.isdigit()):
            if channel is not None and int(column) != channel:
                raise ParameterError(f"column={column!r} and channel={channel} disagree; use channel")
            channel = int(column)
        else:
            raise ParameterError(f"column={column!r}: WAV channels are chosen by index (channel=N)")
    size = path.stat().st_size
    with _open_binary(path) as fh:
        riff = fh.read(12)
        if len(riff) < 12 or riff[:4] not in (b"RIFF", b"RIFX") or riff[8:12] != b"WAVE":
            if riff[:4] == b"RF64":
                raise InputFileError("RF64 (>4 GiB) WAV is not supported; split the recording", path=path)
            raise InputFileError("not a RIFF/WAVE file (bad header); is the extension right?", path=path)
        if riff[:4] == b"RIFX":
            raise InputFileError("big-endian RIFX WAV is not supported; convert to standard WAV",
                                 path=path)
        fmt = None
        pos = 12
        while True:
            hdr = fh.read(8)
            if len(hdr) < 8:
                if fmt is None:
                    raise InputFileError("truncated WAV: no 'fmt ' chunk before the end of the file",
                                         path=path)
                raise InputFileError("truncated WAV: no 'data' chunk (the file ends after the header)",
                                     path=path)
            cid, clen = hdr[:4], int.from_bytes(hdr[4:], "little")
            pos += 8
            if cid == b"fmt ":
                if clen < 16 or clen > 4096:
                    raise InputFileError(f"invalid WAV 'fmt ' chunk of {clen} bytes", path=path)
                body = fh.read(clen)
                if len(body) < clen:
                    raise InputFileError("truncated WAV: the 'fmt ' chunk is cut off", path=path)
                fmt = _wav_format(body, path)
                if clen % 2:
                    fh.read(1)
                pos += clen + clen % 2
            elif cid == b"data":
                if fmt is None:
                    raise InputFileError("invalid WAV: 'data' chunk before the 'fmt ' chunk", path=path)
                remaining = size - pos
                if clen > remaining:
                    raise InputFileError(
                        f"truncated WAV: the header promises {clen} bytes of samples but only "
                        f"{remaining} follow; the recording was cut off (re-export or repair it)", path=path)
                break
            else:
                if clen > size - pos:
                    raise InputFileError(f"truncated WAV: chunk {cid!r} runs past the end of the file",
                                         path=path)
                fh.seek(clen + clen % 2, os.SEEK_CUR)
                pos += clen + clen % 2
        kind, bits, n_ch, rate, block = fmt
        if clen == 0:
            raise InputFileError("WAV holds no samples (empty 'data' chunk)", path=path)
        if clen % block:
            raise InputFileError(f"truncated WAV: {clen} data bytes is not a whole number of "
                                 f"{block}-byte frames", path=path)
        n_frames = clen // block
        if n_frames > max_samples:
            raise InputFileError(f"{n_frames} samples per channel, above the {max_samples} limit; split the "
                                 "recording", path=path)
        if n_ch > 1 and channel is None:
            raise InputFileError(f"WAV has {n_ch} channels; choose one with channel=0..{n_ch - 1}",
                                 path=path)
        if channel is not None and not -n_ch <= channel < n_ch:
            raise ParameterError(f"channel={channel} out of range: the WAV has {n_ch} channel(s) "
                                 f"(0..{n_ch - 1})")
        raw_bytes = fh.read(clen)
    ch = 0 if channel is None else channel % n_ch
    width = bits // 8
    frames = np.frombuffer(raw_bytes, dtype=np.uint8).reshape(n_frames, block)[:, ch * width:(ch + 1) * width]
    info = [f"WAV {'PCM' if kind == 'pcm' else 'IEEE float'} {bits}-bit, {n_ch} channel(s), "
            f"header rate {rate} Hz"]
    if kind == "float":
        x = np.ascontiguousarray(frames).view("<f4" if bits == 32 else "<f8").reshape(-1).astype(np.float64)
        full_scale, sample_format = None, f"float{bits}"
    else:
        if bits == 8:
            x = (frames[:, 0].astype(np.float64) - 128.0) / 128.0
        elif bits == 24:
            b = frames.astype(np.int32)
            v = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
            v = np.where(v >= 1 << 23, v - (1 << 24), v)
            x = v.astype(np.float64) / float(1 << 23)
        else:
            dt = {16: "<i2", 32: "<i4"}[bits]
            x = np.ascontiguousarray(frames).view(dt).reshape(-1).astype(np.float64) / float(1 << (bits - 1))
        full_scale, sample_format = 1.0, f"pcm{bits}"
        info.append("PCM normalised to full scale ±1; physical units unknown (amplitudes are relative, "
                    "timing is unaffected)")
    return _Raw(signal=x, channel=ch, format="wav", fs=[(float(rate), "WAV header")],
                full_scale=full_scale, sample_format=sample_format, info=info)


def _wav_format(body: bytes, path: Path):
    tag = int.from_bytes(body[0:2], "little")
    n_ch = int.from_bytes(body[2:4], "little")
    rate = int.from_bytes(body[4:8], "little")
    block = int.from_bytes(body[12:14], "little")
    bits = int.from_bytes(body[14:16], "little")
    if tag == 0xFFFE:
        if len(body) < 40:
            raise InputFileError("invalid WAVE_FORMAT_EXTENSIBLE header (too short)", path=path)
        guid = body[24:40]
        tag = 1 if guid == _KSDATAFORMAT_PCM else 3 if guid == _KSDATAFORMAT_FLOAT else -1
    if tag == 1 and bits in (8, 16, 24, 32):
        kind = "pcm"
    elif tag == 3 and bits in (32, 64):
        kind = "float"
    else:
        raise InputFileError(f"unsupported WAV encoding (format tag {tag}, {bits} bits); spall reads PCM "
                             "8/16/24/32-bit and IEEE float 32/64-bit", path=path)
    if n_ch < 1:
        raise InputFileError("invalid WAV header: 0 channels", path=path)
    if rate < 1:
        raise InputFileError("invalid WAV header: sampling rate 0 Hz", path=path)
    if block != n_ch * bits // 8:
        raise InputFileError(f"invalid WAV header: block align {block} != {n_ch} channels × {bits // 8} "
                             "bytes", path=path)
    return kind, bits, n_ch, rate, block

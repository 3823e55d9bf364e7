"""CSV records: header, delimiter and decimal comma detected, a time column found, streamed in chunks."""

from __future__ import annotations

import codecs
import itertools
import re
from pathlib import Path

import numpy as np

from spall_core.errors import InputFileError, ParameterError
from spall_io._common import (
    _open_binary,
    _Raw,
)

_CSV_CHUNK_LINES = 1 << 16
_SNIFF_LINES = 50


# --------------------------------------------------------------------------------------------
# CSV
_TIME_NAMES = {"t": 1.0, "time": 1.0, "times": 1.0, "sec": 1.0, "secs": 1.0, "second": 1.0,
               "seconds": 1.0, "ts": 1.0, "tsec": 1.0, "timesec": 1.0, "timeseconds": 1.0,
               "tms": 1e-3, "timems": 1e-3, "timemsec": 1e-3, "ms": 1e-3, "tus": 1e-6, "timeus": 1e-6}
_INDEX_NAMES = {"n", "i", "idx", "index", "sample", "samples", "sampleindex", "samplenumber", "k"}
_DECIMAL_COMMA = re.compile(r"^\s*[+-]?\d*,\d+([eE][+-]?\d+)?\s*$")
_UNIT_SUFFIX = {"m_s2": "m/s^2", "ms2": "m/s^2", "mps2": "m/s^2", "g": "g", "v": "V", "mv": "mV",
                "mm_s": "mm/s", "um": "µm"}


def _time_scale(name: str) -> float | None:
    """Seconds per unit when ``name`` looks like a time column (``time_s``, ``Time [ms]``), else None."""
    key = re.sub(r"[^a-z]", "", name.lower().replace("µ", "u"))
    if key.endswith("s") and key[:-1] in ("time", "t"):
        key = key[:-1]
    return _TIME_NAMES.get(key)


def _units_from_name(name: str) -> str | None:
    m = re.search(r"[\[(]\s*([^\])]+?)\s*[\])]\s*$", name)
    if m:
        return m.group(1)
    low = name.lower()
    for suffix, units in _UNIT_SUFFIX.items():
        if low.endswith("_" + suffix):
            return units
    return None


def _decode_probe(path: Path) -> str:
    """Pick the text encoding from the first 64 KiB; binary data is an error."""
    with _open_binary(path) as fh:
        head = fh.read(65536)
    if head.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        return "utf-16"
    if head.startswith(codecs.BOM_UTF8):
        return "utf-8-sig"
    if b"\x00" in head:
        raise InputFileError("binary data, not a text CSV (NUL bytes); is it a .wav/.npz/.mat file "
                             "with the wrong extension?", path=path)
    # text has (almost) no control bytes besides tab/CR/LF, whatever its encoding
    controls = sum(b < 32 and b not in (9, 10, 12, 13) for b in head)
    if controls > 0.01 * len(head):
        raise InputFileError("binary data, not a text CSV (control bytes); check the file type", path=path)
    try:
        head.decode("utf-8")
        return "utf-8"
    except UnicodeDecodeError as exc:
        if exc.start >= len(head) - 3:  # a multi-byte character cut by the probe window
            return "utf-8"
    return "latin-1"


def _iter_lines(path: Path, encoding: str):
    """(line_number, text) for non-blank, non-comment lines; undecodable text is an error."""
    try:
        with open(path, encoding=encoding, newline=None) as fh:
            for lineno, line in enumerate(fh, start=1):
                s = line.strip()
                if s and not s.startswith("#"):
                    yield lineno, s
    except UnicodeDecodeError as exc:
        raise _DecodeError(f"cannot decode the text as {encoding} ({exc.reason}); save it as UTF-8",
                           path=path) from None
    except OSError as exc:
        raise InputFileError(f"cannot read ({exc.strerror or exc})", path=path) from None


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _split(line: str, delim: str | None) -> list[str]:
    if delim is None:
        return [line]
    if delim == " ":
        return line.split()
    parts = line.split(delim)
    if len(parts) > 1 and parts[-1].strip() == "":
        parts = parts[:-1]  # a trailing delimiter does not make a column
    return parts


_INTEGER = re.compile(r"^\s*[+-]?\d+\s*$")


def _integer_pairs(rows: list[list[str]]) -> bool:
    """Whether every comma-split row is two integer fields (or one decimal-comma number)."""
    return bool(rows) and all(len(r) == 2 and all(_INTEGER.match(f) for f in r) for r in rows)


def _decimal_comma_column(rows: list[list[str]]) -> bool:
    """Whether headerless comma-split rows of two integer fields are one column of decimal-comma
    numbers ("0,0123", "-0,5"): two integer columns do not write a fraction's leading zeros or "-0"."""
    return _integer_pairs(rows) and any(
        r[0].strip() in ("-0", "+0") or (len(r[1].strip()) > 1 and r[1].strip()[0] == "0") for r in rows)


def _decimal_comma_hint(delim, names, data_head) -> str:
    """A hint for two headerless integer columns, which may be one column written with decimal commas."""
    rows = [_split(line, ",") for _, line in data_head[:20]]
    if delim != "," or names is not None or not _integer_pairs(rows):
        return ""
    return ("; or, if it is one column of numbers written with decimal commas, add a header line "
            "(e.g. 'signal') or re-export it with decimal points")


def _sniff(lines: list[tuple[int, str]], path: Path):
    """Decide header, delimiter and decimal comma from the first lines."""
    first_fields = {d: _split(lines[0][1], d) for d in ("\t", ";", ",", " ")}
    # a header line is one whose fields are not all numbers under every delimiter
    def numeric(fields, dc):
        return all(_is_number(f.replace(",", ".") if dc else f) for f in fields)

    has_header = not any(numeric(f, d != ",") for d, f in first_fields.items())
    data = lines[1:] if has_header else lines
    if not data:
        raise InputFileError("header only: no data rows after the header line", path=path, line=lines[0][0])
    best = None
    header_line = lines[0][1] if has_header else None
    for rank, delim in enumerate(("\t", ";", ",", " ", None)):
        rows = [_split(s, delim) for _, s in data]
        n = len(rows[0])
        # most rows must share the first row's field count; a ragged row is reported later by line
        if (delim is not None and n < 2) or 2 * sum(len(r) == n for r in rows) < len(rows):
            continue
        dc = delim != "," and any(_DECIMAL_COMMA.match(f) for r in rows[:5] for f in r)
        numeric = [sum(_is_number(f.replace(",", ".") if dc else f) for f in r) for r in rows]
        all_numeric = sum(k == n for k in numeric) / len(rows)
        # a header splits into as many fields as the data (this settles "1,5" = one decimal-comma column)
        header_ok = header_line is None or len(_split(header_line, delim)) == n
        score = (all_numeric > 0, header_ok, all_numeric, sum(numeric) / len(rows), n, -rank)
        if best is None or score > best[0]:
            best = (score, delim, dc)
    if best is None or best[0][3] == 0:
        delim = None
        dc = bool(_DECIMAL_COMMA.match(data[0][1]))
    else:
        _, delim, dc = best
    if delim == "," and not has_header and _decimal_comma_column([_split(s, ",") for _, s in data]):
        delim, dc = None, True
    return has_header, delim, dc


def _parse_chunk(values: list[str], linenos: list[int], *, dc: bool, path, colname):
    if dc:
        values = [v.replace(",", ".") for v in values]
    try:
        return np.array(values, dtype=np.float64)
    except ValueError:
        pass
    # slow path: find the offending line (numpy and float() differ on rare spellings like "1_0")
    out = np.empty(len(values), dtype=np.float64)
    for k, (v, ln) in enumerate(zip(values, linenos, strict=True)):
        try:
            out[k] = float(v)
        except ValueError:
            shown = v.strip() or "(empty field)"
            raise InputFileError(f"text in numeric column {colname!r}: {shown[:40]!r}", path=path,
                                 line=ln) from None
    return out


class _DecodeError(InputFileError):
    """Text that stopped decoding after the probe window (retried as latin-1)."""


def _read_csv(path: Path, *, column, channel, max_samples) -> _Raw:
    encoding = _decode_probe(path)
    try:
        return _read_csv_as(path, encoding, column=column, channel=channel, max_samples=max_samples)
    except _DecodeError:
        if encoding != "utf-8":
            raise
    # valid UTF-8 at the start, not further on: latin-1 decodes any byte, and the parser then
    # reports any text that is not a number with its line
    raw = _read_csv_as(path, "latin-1", column=column, channel=channel, max_samples=max_samples)
    raw.info.append("text is not UTF-8 throughout; read as latin-1")
    return raw


def _read_csv_as(path: Path, encoding: str, *, column, channel, max_samples) -> _Raw:
    if column is None and channel is not None:
        column = int(channel)
    lines_iter = _iter_lines(path, encoding)
    head: list[tuple[int, str]] = []
    for item in lines_iter:
        head.append(item)
        if len(head) >= _SNIFF_LINES:
            break
    lines_iter.close()
    if not head:
        raise InputFileError("no data: the file holds only blank or comment lines", path=path)
    has_header, delim, dc = _sniff(head, path)
    info = []
    if encoding not in ("utf-8", "utf-8-sig"):
        info.append(f"text decoded as {encoding}")
    if has_header:
        names = [f.strip().strip('"').strip("'") for f in _split(head[0][1], delim)]
        header_line = head[0][0]
        data_head = head[1:]
    else:
        names, header_line, data_head = None, None, head
    n_fields = len(_split(data_head[0][1], delim))
    delim_name = {None: "none (one column)", "\t": "tab", ";": "semicolon", ",": "comma",
                  " ": "whitespace"}[delim]
    if names is not None and len(names) != n_fields:
        raise InputFileError(
            f"the header has {len(names)} field(s) but the first data row has {n_fields} (delimiter "
            f"{delim_name}); do the header and the data use different delimiters?", path=path,
            line=header_line)
    first_row = _split(data_head[0][1], delim)
    numeric_cols = [i for i, f in enumerate(first_row) if _is_number(f.replace(",", ".") if dc else f)]
    if not numeric_cols and names is not None and n_fields > 1:
        raise InputFileError(
            f"text where numbers are expected: {data_head[0][1][:60]!r} (spall reads one header line; "
            "remove extra header or unit lines)", path=path, line=data_head[0][0])
    if not numeric_cols:
        raise InputFileError(
            f"no numeric column in the first data row {data_head[0][1][:60]!r}: wrong delimiter? "
            "(spall detects comma, semicolon, tab and whitespace)", path=path, line=data_head[0][0])
    labels = names if names is not None else [str(i) for i in range(n_fields)]

    def resolve(col):
        # a header name wins over reading "1" as an index (the CLI passes --column as text)
        if isinstance(col, str) and (not col.lstrip("-").isdigit() or (names is not None and col in names)):
            if names is None:
                raise ParameterError(f"column={col!r}: the file has no header; give a 0-based index "
                                     f"0..{n_fields - 1}")
            matches = [i for i, nm in enumerate(names) if nm == col] or \
                      [i for i, nm in enumerate(names) if nm.lower() == col.lower()]
            if not matches:
                raise ParameterError(f"column {col!r} not found; the columns are {names}")
            return matches[0]
        idx = int(col)
        if not -n_fields <= idx < n_fields:
            raise ParameterError(f"column index {idx} out of range: the file has {n_fields} columns "
                                 f"(0..{n_fields - 1}) {labels}")
        return idx % n_fields

    # time column: by name, else (first column) by values
    time_idx, time_scale, time_by_name = None, 1.0, False
    if names is not None:
        for i, nm in enumerate(names):
            scale = _time_scale(nm)
            if scale is not None:
                time_idx, time_scale, time_by_name = i, scale, True
                break
    sig_idx = None if column is None else resolve(column)
    if sig_idx is not None and sig_idx == time_idx:
        raise ParameterError(f"column {labels[sig_idx]!r} is the time column; choose a signal column")
    if time_by_name and time_idx not in numeric_cols:
        raise InputFileError(f"time column {labels[time_idx]!r} is not numeric", path=path,
                             line=data_head[0][0])
    index_cols = {i for i, nm in enumerate(names or []) if re.sub(r"[^a-z]", "", nm.lower()) in _INDEX_NAMES}
    candidates = [i for i in numeric_cols if i != time_idx and i not in index_cols]
    tentative = False  # signal column chosen on the assumption that column 0 is time
    if sig_idx is not None:
        if sig_idx not in numeric_cols:
            raise InputFileError(f"column {labels[sig_idx]!r} holds text "
                                 f"({first_row[sig_idx].strip()[:40]!r}), not samples", path=path,
                                 line=data_head[0][0])
    else:
        preferred = [i for i in candidates if names is not None and names[i] == "acceleration_m_s2"]
        if preferred:
            sig_idx = preferred[0]
        elif len(candidates) == 1:
            sig_idx = candidates[0]
        elif len(candidates) == 2 and candidates[0] == 0 and time_idx is None:
            sig_idx, tentative = candidates[1], True
        elif not candidates:
            text_cols = [i for i in range(n_fields) if i not in numeric_cols]
            if text_cols:  # say which column is text rather than that none is numeric
                i = text_cols[0]
                raise InputFileError(f"text in numeric column {labels[i]!r}: "
                                     f"{first_row[i].strip()[:40] or '(empty field)'!r}; the only numeric "
                                     "column is the time/index column", path=path, line=data_head[0][0])
            raise InputFileError("no numeric signal column besides the time/index columns", path=path)
        else:
            raise InputFileError(f"several signal columns {[labels[i] for i in candidates]}; pick one "
                                 "with column=NAME|INDEX" + _decimal_comma_hint(delim, names, data_head),
                                 path=path)
    probe_time = time_idx is None and sig_idx != 0 and 0 in numeric_cols and 0 not in index_cols
    parse = {sig_idx}
    if time_idx is not None:
        parse.add(time_idx)
    if probe_time:
        parse.add(0)

    # stream the selected columns
    cols = sorted(parse)
    data = _stream_columns(path, encoding, skip_through=data_head[0][0] - 1, delim=delim, n_fields=n_fields,
                           cols=cols, dc=dc, labels=labels, delim_name=delim_name, max_samples=max_samples)
    first_data_line = data_head[0][0]

    # time column checks (named: errors; an unnamed first column: a probe)
    fs_list = []
    if probe_time:
        problem, _ = _time_problem(data[0])
        if problem is None:
            time_idx = 0
        elif tentative:
            raise InputFileError(
                f"several signal columns {[labels[i] for i in candidates]} (column {labels[0]!r} is not "
                f"a time column: it {problem[0]}); pick one with column=NAME|INDEX"
                + _decimal_comma_hint(delim, names, data_head), path=path)
    if time_idx is not None:
        with np.errstate(over="ignore"):
            t = data[time_idx] * time_scale
        problem, fs_t = _time_problem(t)
        if problem is not None:
            msg, row = problem
            raise InputFileError(f"time column {labels[time_idx]!r} {msg}; fix the time column or "
                                 "drop it and pass fs_hz", path=path,
                                 line=_row_line(path, encoding, first_data_line, row))
        fs_list.append((fs_t, f"time column {labels[time_idx]!r}"))
        info.append(f"time column {labels[time_idx]!r}"
                    + (f" (in units of {time_scale:g} s)" if time_scale != 1.0 else "")
                    + ("" if time_by_name else " recognised by its uniform increasing values"))
    x = data[sig_idx]
    if delim is not None:
        info.append(f"delimiter {delim_name}" + (", decimal commas" if dc else "")
                    + (", header line" if has_header else ", no header"))
    elif dc:
        info.append("one column of decimal-comma numbers"
                    + (", header line" if has_header else ", no header"))
    name = names[sig_idx] if names is not None else sig_idx
    return _Raw(signal=x, channel=name, format="csv", fs=fs_list,
                units=_units_from_name(names[sig_idx]) if names is not None else None,
                sample_format="text", time_column=_time_label(time_idx, names), info=info)


def _stream_columns(path, encoding, *, skip_through, delim, n_fields, cols, dc, labels, delim_name,
                    max_samples) -> dict[int, np.ndarray]:
    """Parse columns ``cols`` of every data line after line ``skip_through``, a chunk of lines at a time.

    Only the output arrays grow with the file; the text is held one chunk at a time.
    """
    chunks: dict[int, list[np.ndarray]] = {i: [] for i in cols}
    n_rows = 0
    base = 1  # file line number of raw[0]
    try:
        with open(path, encoding=encoding, newline=None) as fh:
            while raw := list(itertools.islice(fh, _CSV_CHUNK_LINES)):
                stripped = [line.strip() for line in raw]
                keep = [k for k, t in enumerate(stripped) if t and t[0] != "#" and base + k > skip_through]
                if delim is None:
                    fields = [[stripped[k]] for k in keep]
                elif delim == " ":
                    fields = [stripped[k].split() for k in keep]
                else:
                    fields = [stripped[k].split(delim) for k in keep]
                lengths = list(map(len, fields))
                if lengths.count(n_fields) != len(lengths):
                    for j, f in enumerate(fields):
                        if len(f) == n_fields + 1 and delim not in (None, " ") and f[-1].strip() == "":
                            f.pop()  # a trailing delimiter does not make a column
                        elif len(f) != n_fields:
                            raise InputFileError(f"ragged row: {len(f)} field(s), expected {n_fields} "
                                                 f"(delimiter {delim_name})", path=path, line=base + keep[j])
                n_rows += len(fields)
                if n_rows > max_samples:
                    raise InputFileError(f"more than {max_samples} rows (limit); split the file into shorter "
                                         "records", path=path)
                for i in cols:
                    chunks[i].append(_parse_chunk([f[i] for f in fields], [base + k for k in keep], dc=dc,
                                                  path=path, colname=labels[i]))
                base += len(raw)
    except UnicodeDecodeError as exc:
        raise _DecodeError(f"cannot decode the text as {encoding} ({exc.reason}); save it as UTF-8",
                           path=path) from None
    except OSError as exc:
        raise InputFileError(f"cannot read ({exc.strerror or exc})", path=path) from None
    return {i: np.concatenate(chunks[i]) if chunks[i] else np.empty(0) for i in cols}


def _time_label(time_idx, names):
    if time_idx is None:
        return None
    return names[time_idx] if names is not None else time_idx


def _time_problem(t: np.ndarray):
    """((message, row) or None, fs_hz) for a candidate time column."""
    with np.errstate(all="ignore"):  # absurd values overflow; they fail the checks below
        return _time_problem_checked(t)


def _time_problem_checked(t: np.ndarray):
    if t.size < 2:
        return ("has a single value: fs cannot be derived from it", 0), None
    if np.all(np.isfinite(t)) and np.max(np.abs(t)) > 1e150:
        return (f"holds values up to {np.max(np.abs(t)):.3g}: not a time in seconds", 0), None
    if not np.all(np.isfinite(t)):
        row = int(np.flatnonzero(~np.isfinite(t))[0])
        return ("holds NaN/Inf", row), None
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        return (f"is not increasing ({t[bad[0]]:g} then {t[bad[0] + 1]:g})", int(bad[0]) + 1), None
    step = (t[-1] - t[0]) / (t.size - 1)
    if step >= 1.0:
        return (f"has a step of {step:g} s (>= 1 s): a sample index, not a time in seconds", 1), None
    # a local gap/duplicate, or a cumulative drift of more than one sample against a uniform grid;
    # the tolerance allows the rounding of printed times
    local = np.flatnonzero(np.abs(dt - step) > 0.5 * step)
    if local.size:
        i = int(local[0])
        return (f"is not uniform: step {dt[i]:g} s at this row vs the mean {step:g} s", i + 1), None
    drift = t - (t[0] + step * np.arange(t.size))
    far = np.flatnonzero(np.abs(drift) > step)
    if far.size:
        i = int(far[0])
        return (f"is not uniform: drifts {drift[i] / step:+.2f} samples from a uniform grid", i), None
    # least-squares step: averages the rounding of printed times instead of trusting two endpoints
    i = np.arange(t.size, dtype=np.float64) - 0.5 * (t.size - 1)
    step_ls = float(np.dot(i, t - t.mean()) / np.dot(i, i))
    return None, 1.0 / step_ls


def _row_line(path: Path, encoding: str, first_line: int, row: int) -> int | None:
    """File line number of data row ``row`` (0-based); re-reads the file only on an error path."""
    for k, (lineno, _) in enumerate(item for item in _iter_lines(path, encoding) if item[0] >= first_line):
        if k == row:
            return lineno
    return None

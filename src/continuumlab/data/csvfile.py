"""A user's measurements from a CSV file: parsed by ``pandas.read_csv``, strictly checked.

Every problem raises one :class:`~continuumlab.errors.DatasetError` that names
the file, the line as the user sees it in an editor (the header is line 1 when
nothing precedes it) and the column: empty or binary file, rows with another
number of fields than the header, unnamed, duplicated or missing columns, text
in a number column (only ASCII decimal numbers count: not ``1_000``, not other
scripts' digits; :mod:`~continuumlab.data.numbers`), NaN, infinite or too large
values, fractions or values beyond int64 in whole-number columns, flags that
are not true/false. A value is quoted at most 40 characters long. UTF-8 (with
or without BOM) and UTF-16 (with a BOM, or ASCII-range text without) are read.
Nothing is dropped or coerced silently; ``drop_invalid=True`` drops the bad
rows and says which.
"""

from __future__ import annotations

import csv
import io
import logging
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from continuumlab.data.columns import (
    BOOL_COLUMNS,
    EXTRA_FLOAT_COLUMNS,
    INT_COLUMNS,
    POSE_COLUMNS,
    few,
)
from continuumlab.data.grouping import ORDER_COLUMNS
from continuumlab.data.numbers import parse_number_texts, shorten
from continuumlab.errors import DatasetError
from continuumlab.validation import FALSE_WORDS, TRUE_WORDS

log = logging.getLogger(__name__)

#: Control characters a text CSV never holds (tab, line feed and carriage return are fine).
_CONTROL_CHARACTERS = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f]")


@dataclass(frozen=True)
class CsvColumns:
    """The checked columns of a CSV file.

    Attributes
    ----------
    frame : DataFrame
        Model inputs and outputs (renamed to the dataset's names) and the
        bookkeeping columns the file has, one row per valid data row.
    dropped_lines : list of int
        Lines of the rows dropped with ``drop_invalid`` (empty otherwise).
    ignored : list of str
        Columns of the file that the dataset does not use.
    """

    frame: pd.DataFrame
    dropped_lines: list[int]
    ignored: list[str]


def read_columns(
    p: Path,
    in_map: Mapping[str, str],
    out_map: Mapping[str, str],
    *,
    drop_invalid: bool,
    carry: Sequence[str] = (),
) -> CsvColumns:
    """Read and check the input, output and bookkeeping columns of ``p``.

    Parameters
    ----------
    p : Path
        The CSV file (with a header line).
    in_map, out_map : mapping of str to str
        File column -> dataset column, for the inputs (deg) and outputs (mm).
    drop_invalid : bool
        Drop rows with bad values (and log how many) instead of raising.
    carry : sequence of str
        Further columns the caller needs (a grouping or recording-order column),
        kept as text; ``timestamp`` is always kept when the file has it.

    Raises
    ------
    DatasetError
        See the module docstring.
    """
    header, cells, lines = _read_csv_table(p)
    where = {name: j for j, name in enumerate(header)}
    missing = [c for c in (*in_map, *out_map) if c not in where]
    if missing:
        raise DatasetError(
            f"{p}: missing column(s) {', '.join(map(shorten, missing))}; "
            f"the header has {_names(header)}"
        )
    numeric = [*in_map, *out_map]
    optional = [c for c in (*INT_COLUMNS, *EXTRA_FLOAT_COLUMNS, *POSE_COLUMNS) if c in where]
    flags = [c for c in BOOL_COLUMNS if c in where]
    absent = [c for c in carry if c not in where]
    if absent:
        raise DatasetError(
            f"{p}: no column(s) {', '.join(map(shorten, absent))} (named by --groups or --order); "
            f"the header has {_names(header)}"
        )
    checked_set = {*numeric, *optional, *flags}
    texts_kept = [c for c in dict.fromkeys([*carry, *ORDER_COLUMNS]) if c in where]
    texts_kept = [c for c in texts_kept if c not in checked_set]
    ignored = [c for c in header if c not in checked_set and c not in texts_kept]

    # Every cell of every checked column, parsed at once; kinds[i, j] says what is wrong
    # with row i, column j ("" when nothing), in the order the message lists columns.
    checked = [*numeric, *optional, *flags]
    kinds = np.full((len(cells), len(checked)), "", dtype=object)
    values: dict[str, Any] = {}
    for j, c in enumerate(checked):
        texts = cells[where[c]]
        if c in flags:
            values[c], kinds[:, j] = _parse_flags(texts.str.strip())
        else:
            values[c], kinds[:, j] = _parse_numbers(texts, whole=c in INT_COLUMNS)
    bad_row = (kinds != "").any(axis=1)
    bad: list[tuple[int, str, str, str]] = []  # line, column, text, kind
    for i in map(int, np.flatnonzero(bad_row)):
        for j in map(int, np.flatnonzero(kinds[i] != "")):
            c = checked[j]
            bad.append((int(lines[i]), c, str(cells[where[c]].iat[i]).strip(), kinds[i, j]))
    keep = ~bad_row
    values = {c: v[keep] for c, v in values.items()}

    dropped = 0
    if bad:
        bad_lines = sorted({b[0] for b in bad})
        if not drop_invalid:
            raise DatasetError(_describe_bad(p, bad, bad_lines))
        dropped = len(bad_lines)
        # asked for explicitly, and recorded in meta["dropped_invalid"]: info, not a warning
        log.info("%s: dropped %d invalid row(s) (lines %s)", p, dropped, few(bad_lines))

    frame = pd.DataFrame({c: values[c] for c in checked})
    for c in texts_kept:
        frame[c] = cells[where[c]].str.strip().to_numpy()[keep]
    rename = {**in_map, **out_map}
    frame = frame.rename(columns=rename)
    dropped_lines = sorted({b[0] for b in bad}) if dropped else []
    return CsvColumns(frame, dropped_lines, ignored)


def _read_csv_table(p: Path) -> tuple[list[str], pd.DataFrame, NDArray[np.int64]]:
    """Header, the data rows as text cells (``pandas.read_csv``) and each row's line number.

    Structural checks first, each with its line as an editor shows it (the
    header is line 1 when nothing precedes it): empty or binary file, rows with
    another number of fields than the header, unnamed or duplicated columns, no
    data rows. Blank lines (only separators and spaces) are not data.
    """
    text = _csv_text(p)
    fields, first_lines, blank = _record_structure(p, text)
    records = np.flatnonzero(~blank)
    if len(records) == 0:
        raise DatasetError(f"{p}: the file is empty (expected a header line and data rows)")
    n_header, header_line = int(fields[records[0]]), int(first_lines[records[0]])
    ragged = records[fields[records] != n_header]
    if len(ragged):
        r = ragged[0]
        raise DatasetError(
            f"{p}: line {first_lines[r]} has {fields[r]} field(s) but the header "
            f"(line {header_line}) has {n_header}"
        )
    first = int(records[0])
    try:
        # From the header on (the lines before it are blank): pandas takes the width
        # of the table from its first line.
        table = pd.read_csv(
            io.StringIO(text, newline=""),
            header=None,
            skiprows=header_line - 1,
            dtype=object,  # Python strings: parsed below with float(), the rule of the checks
            keep_default_na=False,
            skip_blank_lines=False,
            engine="c",
        )
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:  # a quoting error
        message = " ".join(str(exc).split())
        raise DatasetError(f"{p}: malformed CSV ({message})") from None
    if len(table) != len(fields) - first:  # pandas and the structure scan disagree
        raise DatasetError(f"{p}: malformed CSV (unbalanced quotes or line breaks in a field)")
    header = [str(h).strip() for h in table.iloc[0]]
    empty = [j + 1 for j, h in enumerate(header) if not h]
    if empty:
        raise DatasetError(f"{p}: header (line {header_line}) has unnamed column(s) {empty}")
    seen: dict[str, int] = {}
    dups = []
    for h in header:
        seen[h] = seen.get(h, 0) + 1
        if seen[h] == 2:
            dups.append(h)
    if dups:
        raise DatasetError(f"{p}: duplicated column(s) {_names(dups)} in the header")
    data = records[1:]
    if not len(data):
        raise DatasetError(f"{p}: only a header line, no data rows")
    cells = table.iloc[data - first].reset_index(drop=True)
    return header, cells, first_lines[data]


def _csv_text(p: Path) -> str:
    """The file as text: UTF-8 (with or without BOM) or UTF-16 (BOM or ASCII-range text).

    Refuses a missing, unreadable, empty, binary or otherwise encoded file.
    """
    if p.is_dir():
        raise DatasetError(f"{p} is a folder; give a .csv file")
    if not p.exists():
        raise DatasetError(f"{p}: no such file")
    if not p.is_file():
        raise DatasetError(f"{p}: not a regular file (a device, pipe or socket); give a .csv file")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise DatasetError(f"{p}: cannot read the file ({exc.strerror or exc})") from None
    if not raw.strip():
        raise DatasetError(f"{p}: the file is empty (expected a header line and data rows)")
    utf16 = _utf16_codec(raw)
    if utf16:
        try:
            text = raw.decode(utf16)
        except UnicodeDecodeError:
            raise DatasetError(
                f"{p}: UTF-16: save as UTF-8 (the file does not decode as UTF-16 text)"
            ) from None
        log.info("%s: read as UTF-16 text", p)
        if "\x00" in text:
            raise DatasetError(f"{p}: binary content (NUL character in UTF-16 text)")
    else:
        nul = raw.find(b"\x00")
        if nul >= 0:
            raise DatasetError(
                f"{p}: binary content (NUL byte at offset {nul}); expected a text CSV"
            )
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            line = raw[: exc.start].count(b"\n") + 1
            raise DatasetError(
                f"{p}: not UTF-8 text (undecodable byte at line {line}); expected a text CSV "
                "(save it as UTF-8)"
            ) from None
    bad_chars = len(_CONTROL_CHARACTERS.findall(text))
    if bad_chars:
        raise DatasetError(f"{p}: binary content ({bad_chars} control characters); expected CSV")
    return text


def _utf16_codec(raw: bytes) -> str | None:
    """ "utf-16" (BOM), "utf-16-le"/"utf-16-be" (no BOM) or None when ``raw`` is not UTF-16.

    Without a BOM, UTF-16 text of a CSV's characters (digits, letters, separators:
    all below U+0100) has a NUL in every other byte and in no other: that pattern,
    over the whole file, is what tells it from binary content.
    """
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff") and raw[:3] != b"\xef\xbb\xbf":
        return "utf-16"
    if len(raw) < 4 or len(raw) % 2:
        return None
    even, odd = raw[0::2], raw[1::2]
    if odd.count(0) == len(odd) and even.count(0) == 0:
        return "utf-16-le"
    if even.count(0) == len(even) and odd.count(0) == 0:
        return "utf-16-be"
    return None


def _record_structure(
    p: Path, text: str
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
    """Fields of every record, the line it starts on, and whether it is blank.

    Records as ``read_csv`` sees them: without quotes a record is a line; with
    quotes (a field may then hold a comma or a line break) the standard
    library's tokenizer says where each record starts. Either way the counts are
    those of the raw records, so a short row is told from a row with empty
    fields. A blank record holds only separators and spaces.
    """
    if '"' not in text:
        # One pass over the bytes: line breaks, separators and other characters per line.
        flat = text.replace("\r\n", "\n").replace("\r", "\n")
        if not flat.endswith("\n"):
            flat += "\n"
        b = np.frombuffer(flat.encode(), dtype=np.uint8)
        ends = np.flatnonzero(b == ord("\n"))
        starts_at = np.concatenate([[0], ends[:-1] + 1])

        def per_line(positions: NDArray[np.intp]) -> NDArray[np.intp]:
            return np.searchsorted(positions, ends) - np.searchsorted(positions, starts_at)

        commas = per_line(np.flatnonzero(b == ord(",")))
        spaces = per_line(np.flatnonzero((b == ord(" ")) | (b == ord("\t"))))
        counts = commas + 1
        blank = (ends - starts_at) == commas + spaces
        return counts.astype(np.int64), np.arange(1, len(ends) + 1, dtype=np.int64), blank
    counts_list, starts, blanks = [], [], []
    reader = csv.reader(io.StringIO(text, newline=""))
    start = 1
    try:
        for row in reader:
            counts_list.append(len(row) if row else 1)
            starts.append(start)
            blanks.append(all(not f.strip() for f in row))
            start = reader.line_num + 1
    except csv.Error as exc:
        raise DatasetError(f"{p}: line {reader.line_num}: malformed CSV ({exc})") from None
    return (
        np.array(counts_list, dtype=np.int64),
        np.array(starts, dtype=np.int64),
        np.array(blanks, dtype=bool),
    )


def _parse_numbers(texts: pd.Series, *, whole: bool) -> tuple[NDArray[Any], NDArray[Any]]:
    """Cells as float64 (int64 when ``whole``) and what is wrong with each
    (:func:`continuumlab.data.numbers.parse_number_texts`: ASCII decimal numbers only)."""
    return parse_number_texts(texts.to_numpy(dtype=object), whole=whole)


def _parse_flags(texts: pd.Series) -> tuple[NDArray[np.bool_], NDArray[Any]]:
    """Cells as flags (:func:`continuumlab.validation.parse_flag`) and what is wrong with each."""
    words = texts.str.lower()
    values = words.isin(TRUE_WORDS).to_numpy(dtype=bool)
    ok = values | words.isin(FALSE_WORDS).to_numpy(dtype=bool)
    kinds = np.where(ok, "", "not true/false").astype(object)
    return values, kinds


def _names(names: Sequence[str], n: int = 12) -> str:
    """A header's names for a message: each shortened, at most ``n`` of them."""
    shown = ", ".join(map(shorten, names[:n]))
    return shown + (f" and {len(names) - n} more" if len(names) > n else "")


def _describe_bad(p: Path, bad: list[tuple[int, str, str, str]], bad_lines: list[int]) -> str:
    line, col, text, kind = bad[0]
    what = f"{shorten(text)} is {kind}" if text else f"{kind} value"
    first = f"line {line}, column {col!r}: {what}"
    more = ""
    if len(bad_lines) > 1:
        more = f" ({len(bad_lines)} bad rows in all: lines {few(bad_lines)})"
    return f"{p}: {first}{more}; fix the file or pass --drop-invalid / drop_invalid=True"

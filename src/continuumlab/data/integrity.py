"""A dataset's Parquet file, written so that damage is found: page checksums and a content hash.

A flipped bit in a data page of an uncompressed float column is still a valid
float: without a check the file loads with changed values and nothing says so.
:func:`write_parquet` therefore writes

* Parquet page checksums (CRC-32 of every data page, ``write_page_checksum``),
  verified by :func:`read_parquet` (``page_checksum_verification``), and
* a SHA-256 of the table's content -- every column's name, kind and values in
  file order, and the schema metadata (continuumlab's and pandas') -- under
  :data:`HASH_KEY` of the schema metadata, recomputed from what was read and
  compared.

Either mismatch raises :class:`~continuumlab.errors.DatasetError` naming the
file and saying it is damaged. Files written before the hash existed load as
they are; their status says the content was not verified
(:data:`NOT_VERIFIED`). The metadata is untrusted input too: it is parsed with
a nesting and size limit and every field the dataset reads is type-checked
(:func:`parquet_info`).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from continuumlab.data.numbers import shorten
from continuumlab.errors import DatasetError
from continuumlab.io import MAX_JSON_DEPTH, JSONDocumentError, load_json_text

#: Key of the continuumlab metadata inside the Parquet schema metadata.
PARQUET_KEY = b"continuumlab"
#: Key of the content hash (hex SHA-256) inside the Parquet schema metadata.
HASH_KEY = b"continuumlab.sha256"
#: Integrity status of a loaded file (``Dataset.meta["integrity"]``).
VERIFIED = "content hash verified"
NOT_VERIFIED = "not verified (written before content hashes)"
#: Largest continuumlab metadata accepted (bytes): collect's is a few kB.
MAX_INFO_BYTES = 16 * 2**20
#: Deepest nesting of the metadata JSON accepted (collect's is 4 levels deep).
MAX_DEPTH = MAX_JSON_DEPTH


def content_hash(frame: pd.DataFrame, metadata: dict[bytes, bytes]) -> str:
    """Hex SHA-256 of a table's columns (name, kind, values, in order) and its schema
    metadata (every key but :data:`HASH_KEY`).

    Numbers are hashed as their float64 / int64 / bool bytes, text as UTF-8
    (missing values marked): the same for the frame saved and the frame read
    back, whatever the Parquet encoding or the chunking of the read.
    """
    h = hashlib.sha256()
    h.update(b"continuumlab-dataset-v1\0")
    h.update(len(frame).to_bytes(8, "little"))
    for name in frame.columns:
        col = frame[name]
        h.update(str(name).encode("utf-8", "surrogatepass") + b"\0")
        if pd.api.types.is_bool_dtype(col.dtype):
            kind, data = b"b", col.to_numpy(dtype=bool).tobytes()
        elif pd.api.types.is_integer_dtype(col.dtype):
            kind, data = b"i", col.to_numpy(dtype=np.int64).tobytes()
        elif pd.api.types.is_float_dtype(col.dtype):
            kind, data = b"f", col.to_numpy(dtype=np.float64, na_value=np.nan).tobytes()
        else:
            kind = b"s"
            data = b"\x1f".join(
                b"\x1e" if pd.isna(x) else str(x).encode("utf-8", "surrogatepass")
                for x in col.to_list()
            )
        h.update(kind + len(data).to_bytes(8, "little"))
        h.update(data)
    for key in sorted(k for k in metadata if k != HASH_KEY):
        for part in (key, metadata[key]):
            h.update(len(part).to_bytes(8, "little") + part)
    return h.hexdigest()


def write_parquet(frame: pd.DataFrame, info: dict[str, Any], path: Path) -> None:
    """Write ``frame`` with ``info`` (JSON) and its content hash to ``path``, with page checksums.

    ``path`` is written in place: callers pass a temporary path
    (:func:`continuumlab.io.atomic_path`).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    from continuumlab.io import json_default

    raw = json.dumps(info, sort_keys=True, default=json_default).encode()
    table = pa.Table.from_pandas(frame, preserve_index=False)
    md = dict(table.schema.metadata or {})
    md[PARQUET_KEY] = raw
    # hashed from the frame as it reads back (Arrow's types), not the caller's dtypes
    md[HASH_KEY] = content_hash(table.to_pandas(), md).encode()
    pq.write_table(table.replace_schema_metadata(md), path, write_page_checksum=True)


def read_parquet(p: Path) -> tuple[pd.DataFrame, dict[str, Any], str]:
    """The frame, the checked continuumlab metadata and the integrity status of ``p``.

    Raises
    ------
    DatasetError
        Not a Parquet file, unreadable, damaged (a page checksum or the content
        hash does not match), duplicated columns, or malformed metadata.
    """
    import pyarrow.parquet as pq

    try:
        with open(p, "rb") as fh:
            head = fh.read(4)
    except OSError as exc:
        raise DatasetError(f"{p}: cannot read the file ({exc.strerror or exc})") from None
    if head != b"PAR1":
        raise DatasetError(
            f"{p}: not a Parquet file (expected a file written by 'continuumlab collect', "
            "or a .csv)"
        )
    try:
        schema = pq.read_schema(p)
        footer = pq.read_metadata(p).metadata or {}
    except Exception as exc:  # pyarrow raises several types for damaged files
        raise DatasetError(f"{p}: damaged Parquet file ({_one_line(exc)})") from None
    names = list(schema.names)
    dups = sorted({n for n in names if names.count(n) > 1})
    if dups:
        raise DatasetError(
            f"{p}: duplicated column(s) {', '.join(map(shorten, dups))} in the Parquet file; "
            "every column needs its own name"
        )
    try:
        table = pq.read_table(p, page_checksum_verification=True)
    except Exception as exc:
        raise DatasetError(
            f"{p}: damaged Parquet file ({_one_line(exc)}); collect it again or restore a copy"
        ) from None
    md = table.schema.metadata or {}
    raw = md.get(PARQUET_KEY)
    info = parquet_info(p, raw)
    try:
        frame = table.to_pandas()
    except Exception as exc:  # crafted pandas metadata or unsupported types
        raise DatasetError(f"{p}: the table cannot be read ({_one_line(exc)})") from None
    stored = md.get(HASH_KEY)
    if stored is None:
        return frame, info, NOT_VERIFIED
    # the footer keeps the metadata twice (as is, and inside the serialised Arrow
    # schema pyarrow reads): a copy that disagrees is damage the table read would hide
    copies_agree = all(footer.get(k) == v for k, v in md.items())
    if not copies_agree or content_hash(frame, dict(md)) != stored.decode("ascii", "replace"):
        raise DatasetError(
            f"{p}: damaged file: its content does not match the SHA-256 written with it "
            "(changed values or metadata); collect it again or restore a copy"
        )
    return frame, info, VERIFIED


def parquet_info(p: Path, raw: bytes | None) -> dict[str, Any]:
    """The continuumlab metadata of a Parquet file, checked ({} when it has none)."""
    if raw is None:
        return {}
    if len(raw) > MAX_INFO_BYTES:
        raise DatasetError(f"{p}: continuumlab metadata of {len(raw)} bytes; not a dataset's")
    try:
        info = load_json_text(raw, max_depth=MAX_DEPTH)
    except JSONDocumentError as exc:
        raise DatasetError(
            f"{p}: damaged continuumlab metadata in the Parquet file ({exc}); "
            "write it again with 'continuumlab collect' or Dataset.save"
        ) from None
    if not isinstance(info, dict):
        raise DatasetError(f"{p}: continuumlab metadata must be a JSON object")
    for k in ("inputs", "outputs"):
        v = info.get(k)
        if v is not None and not (
            isinstance(v, list) and v and all(isinstance(x, str) and x for x in v)
        ):
            raise DatasetError(f"{p}: continuumlab metadata {k!r} must be a list of column names")
    meta = info.get("meta", {})
    if not isinstance(meta, dict):
        raise DatasetError(f"{p}: continuumlab metadata 'meta' must be a JSON object")
    for k in ("dropped_invalid", "dropped_unusable"):
        v = meta.get(k, 0)
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2**63:
            raise DatasetError(
                f"{p}: continuumlab metadata 'meta.{k}' must be a row count, got {shorten(v)}"
            )
    for k in ("source", "grouping", "direction"):
        if k in meta and not isinstance(meta[k], str):
            raise DatasetError(f"{p}: continuumlab metadata 'meta.{k}' must be text")
    units = meta.get("units", {})
    if not isinstance(units, dict) or not all(isinstance(u, str) for u in units.values()):
        raise DatasetError(f"{p}: continuumlab metadata 'meta.units' must map columns to units")
    for k in ("order", "ignored_columns"):
        v = meta.get(k, [])
        if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
            raise DatasetError(f"{p}: continuumlab metadata 'meta.{k}' must be a list of columns")
    tol = meta.get("grouping_tolerance", {})
    if not isinstance(tol, dict) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in tol.values()
    ):
        raise DatasetError(
            f"{p}: continuumlab metadata 'meta.grouping_tolerance' must map columns to numbers"
        )
    return info


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line, at most 200 characters."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:200] + "…"

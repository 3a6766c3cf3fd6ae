"""The table of a study: a row per case, kept as a journal, written as Parquet and CSV.

Every finished case is appended at once to ``<out>/rows.jsonl`` (one JSON
object a line, flushed and synced: floats as their shortest exact text, so
they come back bit for bit), so a crash or Ctrl-C loses no finished case;
:meth:`StudyTable.write` writes ``table.parquet`` (through pyarrow) and
``table.csv`` from it, the rows in the study's order. Re-running a study
reads both back and skips the cases they hold.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

JOURNAL = "rows.jsonl"
PARQUET = "table.parquet"
CSV = "table.csv"
LOCK = ".lock"


class StudyBusy(RuntimeError):
    """Another ``hyst_study`` holds the study's folder."""


def plain(value: Any) -> Any:
    """A JSON- and Arrow-friendly copy of a metric value (numpy scalars to Python)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def _column_type(values: list[Any]) -> pa.DataType:
    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.bool_()
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.int64()
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.float64()
    return pa.string()


def to_arrow(rows: list[dict[str, Any]]) -> pa.Table:
    """The rows as an Arrow table: a column per key (first seen first), one type each.

    A column of numbers of both kinds is float64; one that mixes other kinds
    is text. A row lacking a column has a null there.
    """
    names = list(dict.fromkeys(k for r in rows for k in r))
    arrays = {}
    for name in names:
        values = [r.get(name) for r in rows]
        kind = _column_type(values)
        if kind == pa.string():
            values = [None if v is None else v if isinstance(v, str) else json.dumps(v)
                      for v in values]
        elif kind == pa.float64():
            values = [None if v is None else float(v) for v in values]
        arrays[name] = pa.array(values, type=kind)
    return pa.table(arrays)


def read_rows(path: Path) -> list[dict[str, Any]]:
    """The rows of a ``table.parquet`` (NaN stays NaN, null becomes None)."""
    return pq.read_table(path).to_pylist()


class StudyTable:
    """The rows of one study folder (a context manager holding the folder's lock).

    Parameters
    ----------
    out : Path
        The study's folder (made if missing).
    """

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.out / LOCK, "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise StudyBusy(f"{self.out}: another hyst_study is running in this folder") \
                from None
        self.rows: dict[str, dict[str, Any]] = {}
        if (self.out / PARQUET).exists():
            for r in read_rows(self.out / PARQUET):
                self.rows[r["case_id"]] = {k: v for k, v in r.items() if v is not None}
        journal = self.out / JOURNAL
        if journal.exists():
            text = journal.read_text()
            if text and not text.endswith("\n"):  # a line torn by a crash: end it
                with open(journal, "a") as fh:
                    fh.write("\n")
            for line in text.splitlines():
                try:
                    r = json.loads(line)
                except json.JSONDecodeError:  # the last line of a crash
                    continue
                self.rows[r["case_id"]] = r
        self._journal = open(self.out / JOURNAL, "a")

    def __contains__(self, case_id: str) -> bool:
        return case_id in self.rows

    def append(self, row: dict[str, Any]) -> None:
        """Keep a finished case's row (on disk before this returns)."""
        row = {k: plain(v) for k, v in row.items()}
        self.rows[row["case_id"]] = row
        self._journal.write(json.dumps(row) + "\n")
        self._journal.flush()
        os.fsync(self._journal.fileno())

    def write(self, case_ids: Iterable[str]) -> list[dict[str, Any]]:
        """Write ``table.parquet`` and ``table.csv`` of the rows of ``case_ids``, in that order.

        Returns the rows written (cases without a row are left out).
        """
        rows = [self.rows[c] for c in case_ids if c in self.rows]
        table = to_arrow(rows)
        for name, writer in ((PARQUET, pq.write_table), (CSV, pa_csv.write_csv)):
            tmp = self.out / f".{name}.tmp"
            writer(table, tmp)
            tmp.replace(self.out / name)
        return rows

    def close(self) -> None:
        """Close the journal and release the folder (idempotent)."""
        if not self._journal.closed:
            self._journal.close()
        if not self._lock.closed:
            self._lock.close()

    def __enter__(self) -> "StudyTable":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def same_rows(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> bool:
    """Rows equal value for value (NaN equals NaN; floats compared exactly)."""
    def key(v: Any) -> Any:
        return "NaN" if isinstance(v, float) and math.isnan(v) else v
    return [{k: key(v) for k, v in r.items()} for r in a] == \
        [{k: key(v) for k, v in r.items()} for r in b]


__all__ = ["CSV", "JOURNAL", "PARQUET", "StudyBusy", "StudyTable", "plain", "read_rows",
           "same_rows", "to_arrow"]

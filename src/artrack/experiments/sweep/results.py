"""A sweep's results: the rows of its run files, in canonical order, and ``results.csv``."""

from __future__ import annotations

import csv
import io
from pathlib import Path


from ...io._files import write_text_atomic
from .spec import CSV_COLUMNS, SweepSpec, _sort_key, tasks
from .store import RunStore


def read_results(spec: SweepSpec, out, sensitivity: bool = False) -> list[dict]:
    """Rows (with extras) of the grid's finished runs, in canonical order: the protocol's own runs,
    or with ``sensitivity`` the runs at the std factors (rows with a ``factor``)."""
    store = RunStore(out)
    keys = [k for k in tasks(spec) if bool(k.factor) == sensitivity]
    rows = [r for r in (store.load(k) for k in keys) if r is not None]
    return sorted(rows, key=_sort_key(spec))


def _fmt_csv(v) -> str:
    if isinstance(v, float):
        return repr(v)  # shortest round-trip form: the CSV holds the exact value
    return str(v)


def write_results_csv(spec: SweepSpec, out, rows: list[dict] | None = None) -> Path:
    """Rebuild ``out/results.csv`` from the run files (``rows``: :func:`read_results`, if already read)."""
    if rows is None:
        rows = read_results(spec, out)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in rows:
        w.writerow([_fmt_csv(r[c]) for c in CSV_COLUMNS])
    path = Path(out) / "results.csv"
    write_text_atomic(path, buf.getvalue())  # derived from the run files: no fsync needed
    return path

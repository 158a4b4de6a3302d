"""The results store: raw per-iteration rows, one file per cell, merged into ``results.csv``.

A finished cell is written at once and atomically to ``OUT/cells/`` (a temporary file renamed into
place): its arrays (``.npz``, for the figures), its replayed physics (``.physics.json``), for a proved
copy the record of what proved it (``.copy.json``), and last its rows (``.csv``), whose presence marks the
cell done. A cell file that is truncated or corrupted reads as missing, so the cell is recomputed.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from brhl_benchmarks.protocol import Cell

COLUMNS = ("entry", "scenario", "seed", "iteration", "rms_deg", "rms_all_deg", "peak_err_deg", "effort_rms_nm",
           "wall_s", "status")
"""Columns of ``results.csv`` and of every cell file."""
VALUES = COLUMNS[4:9]
"""The float columns."""


def failed_row(cell: Cell, status: str) -> dict:
    """The one row of a cell that failed: no values, and ``status = "failed: ..."``."""
    return {"entry": cell.entry, "scenario": cell.scenario, "seed": cell.seed, "iteration": 0,
            **{c: math.nan for c in VALUES}, "status": f"failed: {status}".replace("\n", " ")}


def csv_text(rows: Iterable[dict]) -> str:
    """Rows as the CSV text of :data:`COLUMNS`, floats as their ``repr`` (bit for bit)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def parse_rows(text: str) -> list[dict]:
    """Rows of a results CSV, typed."""
    rows = []
    for raw in csv.DictReader(io.StringIO(text)):
        row = {"entry": raw["entry"], "scenario": raw["scenario"], "seed": int(raw["seed"]),
               "iteration": int(raw["iteration"]), "status": raw["status"]}
        for c in VALUES:
            row[c] = float(raw[c])
        rows.append(row)
    return rows


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file renamed into place."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def cell_path(out: Path, cell: Cell, suffix: str) -> Path:
    """The file of ``cell`` in ``out/cells`` with ``suffix`` (".csv", ".npz", ".physics.json", ".copy.json")."""
    return out / "cells" / f"{cell.name}{suffix}"


def write_cell(out: Path, cell: Cell, rows: list[dict], arrays: dict, physics: dict | None = None,
               copy_of: dict | None = None) -> None:
    """Write a finished cell atomically: the arrays and physics first, then the rows (whose file marks it done).

    ``physics``: the cell's replayed physics (:mod:`brhl_benchmarks.overhead`), written as ``<cell>.physics.json``.
    ``copy_of``: for a proved copy, the record written as ``<cell>.copy.json`` before the rows; a cell that
    ran loses any such record left from before, a copy any physics record.
    """
    (out / "cells").mkdir(parents=True, exist_ok=True)
    marker = cell_path(out, cell, ".copy.json")
    if copy_of is not None:
        atomic_write(marker, json.dumps(copy_of).encode())
    else:
        marker.unlink(missing_ok=True)
    physics_file = cell_path(out, cell, ".physics.json")
    if physics:
        atomic_write(physics_file, json.dumps(physics).encode())
    else:
        physics_file.unlink(missing_ok=True)
    if arrays:
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        atomic_write(cell_path(out, cell, ".npz"), buf.getvalue())
    atomic_write(cell_path(out, cell, ".csv"), csv_text(rows).encode())


def read_cell(out: Path, cell: Cell) -> list[dict] | None:
    """A finished cell's rows, or None if it is missing, truncated or corrupted (then it is recomputed)."""
    try:
        text = cell_path(out, cell, ".csv").read_text()
        if not text.startswith(",".join(COLUMNS) + "\n") or not text.endswith("\n"):
            return None
        rows = parse_rows(text)
    except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError):
        return None
    ident = {(r["entry"], r["scenario"], r["seed"]) for r in rows}
    if ident != {(cell.entry, cell.scenario, cell.seed)}:
        return None
    failed = len(rows) == 1 and rows[0]["status"].startswith("failed")
    if not failed and [r["iteration"] for r in rows] != list(range(1, cell.iterations + 1)):
        return None
    return rows


def finished_ok(out: Path, cell: Cell) -> bool:
    """Whether ``cell`` is finished in ``out`` and did not fail (a failed cell is tried again)."""
    rows = read_cell(out, cell)
    return rows is not None and not rows[0]["status"].startswith("failed")


def read_physics(out: Path, cell: Cell) -> dict:
    """A cell's replayed physics, or {} where it has none (failed, copied, or older)."""
    try:
        return json.loads(cell_path(out, cell, ".physics.json").read_text())
    except (OSError, ValueError):
        return {}


def same_cell(out: Path, a: Cell, b: Cell) -> bool:
    """Whether two finished cells have bit-identical rows (seed and wall time aside) and arrays."""
    ra, rb = read_cell(out, a), read_cell(out, b)
    if ra is None or rb is None or any(r["status"] != "ok" and not r["status"].startswith("terminated")
                                       for r in ra + rb):
        return False
    strip = [{k: v for k, v in r.items() if k not in ("seed", "wall_s")} for r in ra], \
        [{k: v for k, v in r.items() if k not in ("seed", "wall_s")} for r in rb]
    if repr(strip[0]) != repr(strip[1]):  # repr: bit for bit, NaN equal to NaN
        return False
    with np.load(cell_path(out, a, ".npz")) as xa, np.load(cell_path(out, b, ".npz")) as xb:
        return set(xa) == set(xb) and all(np.array_equal(xa[k], xb[k]) for k in xa)


def write_copy(out: Path, cell: Cell, proof: tuple[Cell, Cell]) -> None:
    """Write ``cell`` as a copy of the first proof cell: its rows with ``cell``'s seed and no wall time, its arrays."""
    a, b = proof
    rows = [{**r, "seed": cell.seed, "wall_s": math.nan} for r in read_cell(out, a)]
    with np.load(cell_path(out, a, ".npz")) as arrays:
        write_cell(out, cell, rows, dict(arrays), copy_of={"copy_of": a.name, "proved_by": [a.name, b.name]})


def copied_cells(out: Path, cells: list[Cell]) -> int:
    """How many of ``cells`` are proved copies, this run's or a resumed run's."""
    return sum(cell_path(out, c, ".copy.json").is_file() for c in cells)


def merge(out: Path, cells: list[Cell]) -> list[dict]:
    """All rows of the protocol's cells, in report order, written to ``OUT/results.csv``."""
    rows = []
    for cell in cells:
        cell_rows = read_cell(out, cell)
        if cell_rows is None:
            raise RuntimeError(f"cell {cell.name} is missing from {out / 'cells'}")
        rows.extend(cell_rows)
    atomic_write(out / "results.csv", csv_text(rows).encode())
    return rows

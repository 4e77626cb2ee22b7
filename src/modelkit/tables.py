"""The numeric rows of a force table stored as CSV (the aerodynamic and electromagnetic FMUs' tables).

A table is comment lines (``#``, read by its own package: provenance, fingerprints) and, after
them or among them, one header line of column names and rows of finite numbers.

>>> force_table_rows("t.csv", [(3, "a,b"), (4, "1,2.5")], ("a", "b"), ValueError)
[(4, [1.0, 2.5])]
>>> force_table_rows("t.csv", [(3, "a,b"), (4, "1,x")], ("a", "b"), ValueError)
Traceback (most recent call last):
ValueError: t.csv, row 4: not a number in '1,x'
"""
from __future__ import annotations

import math
from typing import Iterable


def force_table_rows(file, lines: Iterable[tuple[int, str]], columns: tuple[str, ...], error: type[Exception]
                     ) -> list[tuple[int, list[float]]]:
    """(row number, values) of each data row of ``lines`` ((row number, text) of the lines that are
    not comments), the first of which must be the header ``columns``; anything malformed raises
    ``error`` naming ``file`` and the row."""
    rows, header_seen = [], False
    for number, line in lines:
        if not header_seen:
            if tuple(c.strip() for c in line.split(",")) != columns:
                raise error(f"{file}, row {number}: expected the columns {','.join(columns)}, got '{line}'")
            header_seen = True
            continue
        fields = line.split(",")
        if len(fields) != len(columns):
            raise error(f"{file}, row {number}: {len(fields)} fields, expected {len(columns)}: '{line}'")
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise error(f"{file}, row {number}: not a number in '{line}'") from None
        if not all(math.isfinite(v) for v in values):
            raise error(f"{file}, row {number}: not a finite number in '{line}'")
        rows.append((number, values))
    if not rows:
        raise error(f"{file}: the force table has no rows")
    return rows

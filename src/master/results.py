"""Results: the run summary and the sinks rows are streamed to.

A sink is any object with

- ``open(columns)``: called once, ``columns[0] == "time"``, then ``component.variable``;
- ``write(row)``: one tuple per accepted communication point (the start time first);
- ``close(summary)``: called once at the end, also when the run failed or was
  interrupted (``summary.complete`` is then False).

A plain callable is accepted too and is called with a ``dict`` per row.
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence


@dataclass
class Summary:
    """What a run did. ``to_dict()`` gives the JSON-ready form."""
    scenario: str
    algorithm: str
    start_time: float
    stop_time: float
    end_time: float                       # the last accepted communication point
    complete: bool = False
    steps: int = 0                        # accepted communication steps
    rejected_steps: int = 0               # attempts rolled back and retried smaller
    replayed_steps: int = 0               # accepted steps redone to roll back to a step start (checkpoint_interval > 1)
    iterations: int = 0                   # FMU step rounds, rejected attempts included
    iterations_per_step_mean: float = 0.0  # over accepted steps (1 for jacobi, gauss-seidel)
    iterations_per_step_max: int = 0
    min_step_size_used: float | None = None
    max_step_size_used: float | None = None
    rows: int = 0
    wall_time_s: float = 0.0
    initialization_time_s: float = 0.0   # of wall_time_s: up to the first step (loading, instantiating, initializing)
    time_loop_s: float = 0.0             # of wall_time_s: the steps (the rest: terminating, freeing, collecting)
    error: str | None = None
    results: Any = field(default=None, repr=False, compare=False)  # the MemorySink, if default

    def accept(self, t: float, h: float, iterations: int) -> None:
        n = self.steps
        self.iterations_per_step_mean = (self.iterations_per_step_mean * n + iterations) / (n + 1)
        if iterations > self.iterations_per_step_max:
            self.iterations_per_step_max = iterations
        self.steps = n + 1
        self.iterations += iterations
        self.end_time = t
        # (comparisons, not min/max: they are built-in calls, at every step)
        if self.min_step_size_used is None or h < self.min_step_size_used:
            self.min_step_size_used = h
        if self.max_step_size_used is None or h > self.max_step_size_used:
            self.max_step_size_used = h

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("results", None)
        d["iterations_per_step"] = {"mean": d.pop("iterations_per_step_mean"),
                                    "max": d.pop("iterations_per_step_max")}
        return d


class MemorySink:
    """Keeps every row in memory: ``columns``, ``rows``, ``column(name)``."""

    def __init__(self):
        self.columns: list[str] = []
        self.rows: list[tuple] = []
        self.summary: Summary | None = None

    def open(self, columns: Sequence[str]) -> None:
        self.columns = list(columns)

    def write(self, row: Sequence) -> None:
        self.rows.append(tuple(row))

    def close(self, summary: Summary) -> None:
        self.summary = summary

    def column(self, name: str) -> list:
        j = self.columns.index(name)
        return [row[j] for row in self.rows]

    def __len__(self):
        return len(self.rows)


class CallbackSink:
    """Calls ``callback(row_dict)`` per row."""

    def __init__(self, callback: Callable[[dict], Any]):
        self.callback = callback
        self.columns: list[str] = []

    def open(self, columns):
        self.columns = list(columns)

    def write(self, row):
        self.callback(dict(zip(self.columns, row)))

    def close(self, summary):
        pass


class CSVWriter:
    """Writes rows to a CSV file as the run goes (first column ``time``).

    ``flush_every``: rows between flushes (1: every row). ``summary_path``: where
    ``close`` writes the summary as JSON (also for a failed or interrupted run).
    """

    def __init__(self, path: str | Path, *, flush_every: int = 1,
                 summary_path: str | Path | None = None):
        if flush_every < 1:
            raise ValueError("flush_every must be >= 1")
        self.path = Path(path)
        self.flush_every = flush_every
        self.summary_path = Path(summary_path) if summary_path is not None else None
        self._file = None
        self._writer = None
        self._pending = 0
        self.rows = 0

    def open(self, columns: Sequence[str]) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file)
        self._writer.writerow(columns)
        self._file.flush()

    def write(self, row: Sequence) -> None:
        self._writer.writerow([_cell(v) for v in row])
        self.rows += 1
        self._pending += 1
        if self._pending >= self.flush_every:
            self._file.flush()
            self._pending = 0

    def close(self, summary: Summary | None = None) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        if summary is not None and self.summary_path is not None:
            self.summary_path.parent.mkdir(parents=True, exist_ok=True)
            self.summary_path.write_text(json.dumps(summary.to_dict(), indent=2) + "\n")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _cell(value):
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    return value


def as_sink(sink):
    """Accept a sink object, a callable (gets a dict per row), or None (a MemorySink)."""
    if sink is None:
        return MemorySink()
    if all(hasattr(sink, m) for m in ("open", "write", "close")):
        return sink
    if callable(sink):
        return CallbackSink(sink)
    raise TypeError(f"not a sink: {sink!r} (needs open/write/close, or be callable)")

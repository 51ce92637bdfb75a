"""Open-loop runs of the plant from an input table (validation against other tools).

Input CSV columns ``t,tau_p,tau_r,w1,w2``: each row's inputs are held from its ``t`` to the
next row's (zero-order hold); the last row's ``t`` is the end time. Output CSV: one row per
integration step with ``t``, the 16 states, the inputs as applied and ``energy``.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from coax_cli.command import InputError
from sitl.plant import STATE_NAMES, Plant, PlantOptions, resting_height
from sitl.step_limit import check_step

INPUT_COLUMNS = ("t", "tau_p", "tau_r", "w1", "w2")
OUTPUT_COLUMNS = ("t", *STATE_NAMES, "tau_p", "tau_r", "w1", "w2", "energy")


@dataclass(frozen=True)
class InputTable:
    t: np.ndarray  # (n,) s, strictly increasing
    u: np.ndarray  # (n, 4) [tau_p, tau_r, w1, w2]


def read_inputs(path: str | Path) -> InputTable:
    """Parse and check an input CSV."""
    try:
        f = open(path, newline="")
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror}") from None
    with f:
        reader = csv.reader(f)
        header = [h.strip() for h in next(reader, [])]
        if header != list(INPUT_COLUMNS):
            raise InputError(f"{path}: header must be '{','.join(INPUT_COLUMNS)}', got '{','.join(header)}'")
        rows: list[list[float]] = []
        for lineno, row in enumerate(reader, start=2):
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != len(INPUT_COLUMNS):
                raise InputError(f"{path}: row {lineno}: expected {len(INPUT_COLUMNS)} columns, got {len(row)}")
            vals = []
            for col, cell in zip(INPUT_COLUMNS, row, strict=True):
                try:
                    v = float(cell)
                except ValueError:
                    raise InputError(f"{path}: row {lineno}, column '{col}': not a number: {cell!r}") from None
                if not math.isfinite(v):
                    raise InputError(f"{path}: row {lineno}, column '{col}': not finite: {cell!r}")
                vals.append(v)
            if rows and vals[0] <= rows[-1][0]:
                raise InputError(f"{path}: row {lineno}, column 't': times must increase strictly")
            rows.append(vals)
    if len(rows) < 2:
        raise InputError(f"{path}: need at least two rows (the last row's t is the end time)")
    arr = np.array(rows)
    return InputTable(arr[:, 0], arr[:, 1:])


def parse_state(text: str, base: np.ndarray) -> np.ndarray:
    """Apply ``"z=10,phi=0.1"`` (names from the output columns) to a copy of a state."""
    x = base.copy()
    for item in filter(None, (s.strip() for s in text.split(","))):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in STATE_NAMES:
            raise InputError(f"--x0: '{item}': expected NAME=VALUE with NAME one of {' '.join(STATE_NAMES)}")
        try:
            v = float(value)
        except ValueError:
            raise InputError(f"--x0: '{item}': not a number") from None
        if not math.isfinite(v):
            raise InputError(f"--x0: '{item}': not finite")
        x[STATE_NAMES.index(name)] = v
    return x


def initial_state(plant: Plant, table: InputTable, x0: str | None) -> np.ndarray:
    """Default: at rest on the ground (without z in x0, on its lowest contact point at the
    attitude given), or at the origin without ground; rotors at the first command."""
    X = np.zeros(18)
    if plant.options.ground:
        X[2] = math.nan  # z not given
    X[:16] = parse_state(x0 or "", X[:16])
    if math.isnan(X[2]):
        X[2] = resting_height(plant.airframe, X)
    X[16:18] = np.clip(table.u[0, 2:], 0.0, plant.airframe.rotor.w_max)
    return X


def run(plant: Plant, table: InputTable, out: TextIO | None = None) -> np.ndarray:
    """Integrate over the table; write rows to ``out`` if given. Returns the final state (18,)."""
    writer = csv.writer(out) if out is not None else None
    if writer:
        writer.writerow(OUTPUT_COLUMNS)
    for k in range(len(table.t) - 1):
        cmd = table.u[k]
        t0, t_end = float(table.t[k]), float(table.t[k + 1])
        n_full = int(math.floor((t_end - t0) / plant.dt + 1e-9))
        if writer is None:
            if n_full:
                plant.step(cmd, n_full)
        else:
            for i in range(n_full):
                writer.writerow(_output_row(plant, t0 + i * plant.dt, cmd))
                plant.step(cmd)
        plant.t = t0 + n_full * plant.dt
        rest = t_end - plant.t
        if rest > 1e-12:
            if writer:
                writer.writerow(_output_row(plant, plant.t, cmd))
            plant.step(cmd, 1, dt=rest)
        plant.t = t_end
    if writer:
        writer.writerow(_output_row(plant, plant.t, table.u[-2]))  # the last row only marks the end time
    return plant.state.copy()


def _output_row(plant: Plant, t: float, cmd: np.ndarray) -> list[str]:
    """The output CSV row at time t (s) of the plant's state under cmd, as exact float reprs."""
    row = [t, *plant.state[:16], *plant.applied_inputs(cmd), plant.energy()]
    return [repr(float(v)) for v in row]


def open_loop(inputs: str | Path, airframe, options: PlantOptions, x0: str | None = None,
              out_path: str | Path | None = None) -> tuple[Plant, np.ndarray]:
    """Run an input file through a new plant; write OUT.csv if ``out_path`` is given (its
    folder is created if missing, as PX4 creates its log folder)."""
    table = read_inputs(inputs)
    plant = Plant(airframe, options)
    check_step(plant)
    plant.set_state(initial_state(plant, table, x0))
    if out_path is None:
        return plant, run(plant, table)
    out = Path(out_path)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        f = open(out, "w", newline="")
    except OSError as e:
        raise InputError(f"--out {out}: cannot write: {e.strerror or e}") from None
    with f:
        return plant, run(plant, table, f)

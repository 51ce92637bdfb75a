"""A sweep's outputs from its rows (``sweep.run_case``): DIR/results.parquet, DIR/summary.md
(per scenario: the error distributions, the success rate against each dispersion key, the worst
cases with the command that flies each alone) and the figures errors.png and success.png."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from coax_sim.sweep_spec import OK, Spec  # noqa: E402

ERRORS = ("goal_error_m", "rms_pos_err_m", "max_pos_err_m", "rms_att_err_deg")  # summarized, if present
PERCENTILES = (5, 50, 95)
WORST = 5
MAX_LEVELS = 8  # a dispersion key with more distinct values is binned in quartiles


def write_table(rows: list[dict[str, Any]], path: Path) -> Path:
    """The rows (sorted by case) as a parquet table: the union of their keys, first-seen order;
    a key a row lacks is null."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    rows = sorted(rows, key=lambda r: r["case"])
    keys = list(dict.fromkeys(k for r in rows for k in r))
    pq.write_table(pa.table({k: pa.array([r.get(k) for r in rows]) for k in keys}), path)
    return path


def _numbers(rows: list[dict], key: str) -> np.ndarray:
    return np.array([r[key] for r in rows if isinstance(r.get(key), int | float) and not isinstance(r[key], bool)],
                    dtype=float)


def levels(rows: list[dict], key: str) -> list[tuple[str, list[dict]]]:
    """The rows grouped by a dispersion key's value: one group per value, or for a numeric key
    with more than MAX_LEVELS values, its quartile bins."""
    values = [r.get(key) for r in rows]
    distinct = sorted({repr(v) for v in values})
    x = _numbers(rows, key)
    if len(distinct) <= MAX_LEVELS or len(x) != len(rows):
        by_value = [[r for r in rows if repr(r.get(key)) == d] for d in distinct]
        return [(str(g[0].get(key)), g) for g in by_value]
    edges = np.quantile(x, [0, 0.25, 0.5, 0.75, 1])
    groups: list[tuple[str, list[dict]]] = []
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        inside = [r for r in rows if lo <= r[key] < hi or i == 3 and r[key] == hi]
        groups.append((f"[{lo:.4g}, {hi:.4g}{']' if i == 3 else ')'}", inside))
    return groups


def _severity(row: dict) -> tuple[bool, float]:
    """Sort key, worst first: not ok before ok, then the larger goal error (none: worst)."""
    err = row.get("goal_error_m")
    return (row["status"] == OK, -(err if isinstance(err, int | float) else np.inf))


def summary(spec: Spec, rows: list[dict[str, Any]]) -> str:
    """DIR/summary.md's text."""
    lines = ["# Sweep summary", "", f"{len(rows)} cases; dispersion keys: {', '.join(spec.varied) or 'none'}; "
             f"seeds {spec.seeds}.", ""]
    for scenario in spec.scenarios:
        sc = [r for r in rows if r["scenario"] == scenario]
        if not sc:
            continue
        ok = sum(r["status"] == OK for r in sc)
        lines += [f"## {scenario}", "", f"{len(sc)} cases, {ok} ok ({100 * ok / len(sc):.0f} %)", ""]
        not_ok = [f"- {n} x {s}" for s, n in _counts(r["status"] for r in sc if r["status"] != OK)]
        lines += [*not_ok, ""] if not_ok else []
        lines += ["| error | cases | " + " | ".join(f"p{p}" for p in PERCENTILES) + " | max |",
                  "|---|---|" + "---|" * (len(PERCENTILES) + 1)]
        for key in ERRORS:
            x = _numbers(sc, key)
            if len(x):
                cells = " | ".join(f"{v:.4g}" for v in (*np.percentile(x, PERCENTILES), x.max()))
                lines.append(f"| {key} | {len(x)} | {cells} |")
        lines.append("")
        for key in spec.varied:
            lines += [f"Success rate against {key}:", "", f"| {key} | cases | ok |", "|---|---|---|"]
            for label, group in levels(sc, key):
                n_ok = sum(r["status"] == OK for r in group)
                lines.append(f"| {label} | {len(group)} | {100 * n_ok / len(group):.0f} % |" if group else
                             f"| {label} | 0 | - |")
            lines.append("")
        lines += [f"The {min(WORST, len(sc))} worst cases (not ok first, then the largest goal error):", ""]
        for r in sorted(sc, key=_severity)[:WORST]:
            err = r.get("goal_error_m")
            lines += [f"- case {r['case']}: {r['status']}; goal error "
                      + (f"{err:.4g} m" if isinstance(err, int | float) else "none"), "",
                      f"  `{r['command']}`", ""]
    return "\n".join(lines)


def _counts(statuses) -> list[tuple[str, int]]:
    out: dict[str, int] = {}
    for s in statuses:
        out[s] = out.get(s, 0) + 1
    return sorted(out.items())


def figures(spec: Spec, rows: list[dict[str, Any]], out: Path) -> list[Path]:
    """errors.png (the goal error's distribution per scenario) and success.png (the success rate
    against each dispersion key, per scenario)."""
    paths = []
    fig, ax = plt.subplots(figsize=(7, 4))
    for scenario in spec.scenarios:
        x = _numbers([r for r in rows if r["scenario"] == scenario], "goal_error_m")
        if len(x):
            ax.hist(x * 1e3, bins=min(30, max(5, len(x) // 5)), alpha=0.6, label=f"{scenario} ({len(x)})")
    ax.set(xlabel="goal error, mm", ylabel="cases", title="Goal error per scenario")
    if ax.get_legend_handles_labels()[0]:
        ax.legend()
    fig.tight_layout()
    paths.append(out / "errors.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    if spec.varied:
        fig, axes = plt.subplots(1, len(spec.varied), figsize=(4 * len(spec.varied), 3.5), squeeze=False)
        for ax, key in zip(axes[0], spec.varied, strict=True):
            for scenario in spec.scenarios:
                groups = levels([r for r in rows if r["scenario"] == scenario], key)
                ax.plot([g[0] for g in groups],
                        [100 * sum(r["status"] == OK for r in g[1]) / max(len(g[1]), 1) for g in groups],
                        "o-", label=scenario)
            ax.set(xlabel=key, ylabel="ok, %", ylim=(-5, 105))
            ax.tick_params(axis="x", labelrotation=45, labelsize="small")
        axes[0][0].legend()
        fig.tight_layout()
        paths.append(out / "success.png")
        fig.savefig(paths[-1], dpi=120)
        plt.close(fig)
    return paths


def write_outputs(out: Path, spec: Spec, rows: list[dict[str, Any]]) -> list[Path]:
    """results.parquet, summary.md and the figures in OUT (nothing without rows)."""
    if not rows:
        return []
    paths = [write_table(rows, out / "results.parquet")]
    paths.append(out / "summary.md")
    paths[-1].write_text(summary(spec, rows) + "\n")
    return paths + figures(spec, rows, out)

"""A sweep's SPEC (TOML, docs/sweeps.md): its cases, each a ``coax-sim fly`` invocation.

Top level: ``scenarios`` (list), ``seeds`` (list of ints, default [0]) and any other key a fly
option with underscores for ``-`` (``estimator = "ekf"``, ``hover_time = 2.0``), the same for every
case. ``[grid]``: fly options, each a list of values, crossed with each other. ``[random]``:
``samples`` (N), ``seed``, ``lhs`` (Latin hypercube, default false) and fly options, each a
distribution: ``{uniform = [a, b]}``, ``{normal = [mu, sigma]}`` or ``{choice = [v, ...]}``.
The cases: scenarios x grid x random samples x seeds, in that order (the last varies fastest).
A bad SPEC is a ``SpecError`` naming its key.
"""
from __future__ import annotations

import argparse
import functools
import itertools
import shlex
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
from scipy.stats import norm

from coax_cli.command import InputError

# fly options a case cannot take: they are the sweep's own (scenarios, seeds), or they start
# processes or write files (a case flies in process and writes nothing)
REFUSED = {"scenario": "scenarios", "seed": "seeds", "mode": None, "via": None, "instance": None,
           "speed_factor": None, "cpu": None, "out": None, "log_dir": None, "plot": None, "help": None}
RANDOM_SETTINGS = ("samples", "seed", "lhs")
DISTRIBUTIONS = ("uniform", "normal", "choice")
OK = "ok"  # a flown case's status when its scenario reached its goal


class SpecError(InputError):
    """A bad SPEC, in one line naming the key."""


@dataclass(frozen=True)
class Spec:
    scenarios: list[str]
    seeds: list[int]
    fixed: dict[str, Any] = field(default_factory=dict)  # fly option -> value, every case
    grid: dict[str, list] = field(default_factory=dict)  # fly option -> values, crossed
    random: dict[str, dict[str, list]] = field(default_factory=dict)  # fly option -> {distribution: args}
    samples: int = 0
    random_seed: int = 0
    lhs: bool = False

    @property
    def varied(self) -> list[str]:
        """The dispersion keys: the grid's, then the random table's."""
        return [*self.grid, *self.random]


@dataclass(frozen=True)
class Case:
    """One flight of a sweep: ``coax-sim fly SCENARIO --seed SEED`` with ``options``."""
    index: int
    scenario: str
    seed: int
    options: dict[str, Any]  # fly option (underscores) -> value: the fixed, grid and random ones
    varied: dict[str, Any]  # the grid and random keys' values (the results table's columns)

    def argv(self) -> list[str]:
        """The ``coax-sim fly`` arguments (without ``fly``)."""
        return [self.scenario, *option_argv("seed", self.seed),
                *(a for key, value in self.options.items() for a in option_argv(key, value))]

    def command(self) -> str:
        """The one-line shell command that flies this case alone."""
        return shlex.join(["coax-sim", "fly", *self.argv()])


def option_argv(key: str, value: Any) -> list[str]:
    """A fly option's arguments: ``true`` is the switch alone, ``false`` none, a list the option
    repeated (``fault = ["t=20:gps:off", ...]``), else ``--key-name VALUE`` (``=`` for a value that
    starts with ``-``)."""
    flag = "--" + key.replace("_", "-")
    if isinstance(value, bool):
        return [flag] if value else []
    if isinstance(value, list):
        return [a for v in value for a in option_argv(key, v)]
    text = str(value)
    return [f"{flag}={text}"] if text.startswith("-") else [flag, text]


class _Refuse(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise InputError(message)


@functools.cache
def fly_parser() -> argparse.ArgumentParser:
    """``coax-sim fly``'s own parser (built once per process), raising InputError on bad input."""
    from coax_sim.cli import build_parser
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    fly = sub.choices["fly"]
    fly.__class__ = _Refuse  # this process's own copy: its error() raises instead of exiting
    return fly


def parse_case(case: Case) -> argparse.Namespace:
    """The case's arguments as ``coax-sim fly`` parses them (InputError: bad value)."""
    return fly_parser().parse_args(case.argv())


def load_spec(path: str | Path) -> Spec:
    """Read and check a SPEC file."""
    try:
        table = tomllib.loads(Path(path).read_text())
    except OSError as e:
        raise SpecError(f"SPEC {path}: {e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise SpecError(f"SPEC {path}: {e}") from None
    return parse_spec(table)


def parse_spec(table: dict[str, Any]) -> Spec:
    """Check a SPEC's table (SpecError naming the key) and return it."""
    from coax_sim.scenarios import SCENARIOS
    table = dict(table)
    scenarios = table.pop("scenarios", None)
    if not isinstance(scenarios, list) or not scenarios or any(s not in SCENARIOS for s in scenarios):
        raise SpecError(f"scenarios: a non-empty list of {', '.join(SCENARIOS)}")
    seeds = table.pop("seeds", [0])
    if not isinstance(seeds, list) or not seeds or any(type(s) is not int for s in seeds):
        raise SpecError("seeds: a non-empty list of integers")
    grid = table.pop("grid", {})
    random = dict(table.pop("random", {}))
    if not isinstance(grid, dict) or not isinstance(random, dict):
        raise SpecError("grid, random: tables")
    settings = {k: random.pop(k) for k in RANDOM_SETTINGS if k in random}
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise SpecError(f"grid.{key}: a non-empty list of values")
    for key, dist in random.items():
        _check_distribution(f"random.{key}", dist)
    samples = settings.get("samples", 1 if random else 0)
    if type(samples) is not int or samples < 1 and random:
        raise SpecError("random.samples: a positive integer")
    if type(settings.get("seed", 0)) is not int or type(settings.get("lhs", False)) is not bool:
        raise SpecError("random.seed: an integer; random.lhs: true or false")
    spec = Spec(scenarios, seeds, table, grid, random, samples, settings.get("seed", 0), settings.get("lhs", False))
    seen: dict[str, str] = {}
    for where, keys in (("", table), ("grid.", grid), ("random.", random)):
        for key in keys:
            if key in seen:
                raise SpecError(f"{where}{key}: also given as {seen[key]}{key}")
            seen[key] = where
            _check_option(where + key, key)
    checked = set()
    for case in cases(spec):  # every value as coax-sim fly parses it
        for key, value in case.options.items():
            if (key, repr(value), case.scenario) not in checked:
                _check_value(_where(spec, key), key, value, case.scenario)
                checked.add((key, repr(value), case.scenario))
    return spec


def _where(spec: Spec, key: str) -> str:
    return f"grid.{key}" if key in spec.grid else f"random.{key}" if key in spec.random else key


def _check_option(where: str, key: str) -> None:
    if key in REFUSED:
        instead = REFUSED[key]
        raise SpecError(f"{where}: " + (f"use {instead}" if instead else "a case flies in process and writes no "
                                        "files: not a sweep option"))
    if "--" + key.replace("_", "-") not in fly_parser()._option_string_actions:
        raise SpecError(f"{where}: not a coax-sim fly option (see coax-sim fly --help; '-' written '_')")


def _check_value(where: str, key: str, value: Any, scenario: str) -> None:
    try:
        fly_parser().parse_args([scenario, *option_argv(key, value)])
    except InputError as e:
        raise SpecError(f"{where} = {value!r}: {e}") from None


def _check_distribution(where: str, dist: Any) -> None:
    if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
        raise SpecError(f"{where}: one of {{uniform = [a, b]}}, {{normal = [mu, sigma]}}, {{choice = [...]}}")
    (name, args), = dist.items()
    if not isinstance(args, list) or not args:
        raise SpecError(f"{where}: {name} takes a list")
    if name != "choice" and (len(args) != 2 or any(isinstance(a, bool) or not isinstance(a, int | float)
                                                   for a in args)):
        raise SpecError(f"{where}: {name} = [two numbers]")
    if name == "normal" and args[1] < 0 or name == "uniform" and args[1] < args[0]:
        raise SpecError(f"{where}: {name} = {args}: " + ("sigma >= 0" if name == "normal" else "a <= b"))


def random_samples(spec: Spec) -> list[dict[str, Any]]:
    """The random table's ``samples`` draws (key -> value), seeded by ``random.seed``: each key a
    uniform u in [0, 1) per sample (independent, or with ``lhs`` one per stratum [k/N, (k+1)/N),
    shuffled per key), mapped through its distribution's inverse CDF."""
    if not spec.random:
        return [{}]
    rng = np.random.default_rng(spec.random_seed)
    n = spec.samples
    columns = {}
    for key, dist in spec.random.items():
        u = (rng.permutation(n) + rng.random(n)) / n if spec.lhs else rng.random(n)
        (name, args), = dist.items()
        if name == "uniform":
            columns[key] = [float(args[0] + x * (args[1] - args[0])) for x in u]
        elif name == "normal":
            columns[key] = [float(args[0] + args[1] * norm.ppf(x)) for x in u]
        else:
            columns[key] = [args[min(int(x * len(args)), len(args) - 1)] for x in u]
    return [{key: col[i] for key, col in columns.items()} for i in range(n)]


def cases(spec: Spec) -> list[Case]:
    """The sweep's cases, in order: scenarios x grid product x random samples x seeds."""
    draws = random_samples(spec)
    combos = [dict(zip(spec.grid, values, strict=True)) for values in itertools.product(*spec.grid.values())]
    out: list[Case] = []
    for scenario, combo, draw, seed in itertools.product(spec.scenarios, combos, draws, spec.seeds):
        varied = {**combo, **draw}
        out.append(Case(len(out), scenario, seed, {**spec.fixed, **varied}, varied))
    return out

"""Command-line flags generated from a config dataclass's fields, so a flag and the field it
sets share one default (the field's): ``--no-NAME`` for a bool that defaults on, ``--NAME`` for
one that defaults off, ``--NAME VALUE`` for a number (NAME: the field's name with dashes, or
the flag's own). ``ConfigFlags.build`` turns the parsed flags back into the config, ``argv``
gives the flags that describe a config (for a program that starts another with it)."""
from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic, TypeVar

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

C = TypeVar("C", bound="DataclassInstance")


@dataclass(frozen=True)
class Flag:
    """How one field appears on the command line; ``help`` may use argparse's ``%(default)s``."""
    help: str | None = None
    choices: tuple[Any, ...] | None = None
    name: str | None = None  # the flag's name without dashes and "no-"; default: the field's


def _value_type(hint: Any) -> type:
    """``float`` of ``float`` or ``float | None``."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        [hint] = [a for a in typing.get_args(hint) if a is not type(None)]
    return hint


@dataclass(frozen=True)
class ConfigFlags(Generic[C]):
    """Flags for some fields of config dataclass ``config`` (field name -> Flag, in --help order)."""
    config: type[C]
    flags: Mapping[str, Flag]

    @classmethod
    def every(cls, config: type[C], flag: Flag = Flag()) -> ConfigFlags[C]:
        """A flag for every field, all described alike."""
        return cls(config, {f.name: flag for f in dataclasses.fields(config)})

    def _spec(self, field: str) -> tuple[str, str, type, Any]:
        """(option, dest, value type, the field's default)."""
        default = getattr(self.config(), field)
        kind = _value_type(typing.get_type_hints(self.config)[field])
        name = (self.flags[field].name or field).replace("_", "-")
        if kind is bool:
            name = f"no-{name}" if default else name
        return f"--{name}", name.replace("-", "_"), kind, default

    def add_to(self, parser: argparse.ArgumentParser, *, hidden: bool = False) -> None:
        """Add the flags; ``hidden``: not listed by --help (flags one program passes another)."""
        for field, flag in self.flags.items():
            option, dest, kind, default = self._spec(field)
            text = argparse.SUPPRESS if hidden else flag.help
            if kind is bool:
                parser.add_argument(option, dest=dest, action="store_true", help=text)
            else:
                parser.add_argument(option, dest=dest, type=kind, default=default, choices=flag.choices, help=text)

    def build(self, args: argparse.Namespace, base: C | None = None) -> C:
        """The config the parsed flags describe (the other fields from ``base``, else the defaults)."""
        changes = {}
        for field in self.flags:
            _, dest, kind, default = self._spec(field)
            value = getattr(args, dest)
            changes[field] = (not value if default else value) if kind is bool else value
        return dataclasses.replace(base if base is not None else self.config(), **changes)

    def argv(self, config: C) -> list[str]:
        """The flags that give ``config``; ValueError if it differs from the defaults in a field
        that has no flag (the other program could not be told)."""
        default = self.config()
        lost = [f.name for f in dataclasses.fields(config)
                if f.name not in self.flags and getattr(config, f.name) != getattr(default, f.name)]
        if lost:
            raise ValueError(f"{self.config.__name__}: no command-line flag for {', '.join(lost)}")
        out: list[str] = []
        for field in self.flags:
            option, _, kind, field_default = self._spec(field)
            value = getattr(config, field)
            if kind is bool:
                out += [option] if value != field_default else []
            elif value is not None:
                out += [option, repr(kind(value))]
        return out

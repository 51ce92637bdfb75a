"""Docs and docstrings cite only what exists in the repository.

Scanned: README.md, docs/*.md, and the docstrings and comments of every Python file in the
packages below. A citation is a path that starts with a top-level name of the repository
(``docs/gcs.md``, ``autopilot/mavlink/``, ``gcs_scripts/{square,hover}.py``), resolved from the
repository root (``docs/gcs.md#links``: a heading of that file with this GitHub anchor), or a
dotted module path in backticks (``autopilot.flight.stack.FlightStack``: the longest prefix that
is a module, then each remaining part named in its source). Notes kept outside the repository
must not be cited at all: their facts live in docs/px4-reference.md.
"""
from __future__ import annotations

import ast
import io
import itertools
import re
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("coax_model", "coax_link", "coax_cli", "sitl", "autopilot", "coax_sim", "gcs_scripts",
            "benchmarks", "tests")
TOP_FILES = ("README.md", "pyproject.toml", "Makefile")
TOP_DIRS = ("docs", ".ci", *PACKAGES)

_PATH = re.compile(
    r"(?<![\w./${}-])(?:" + "|".join(re.escape(f) for f in TOP_FILES) + r"(?![\w.])|"
    r"(?:" + "|".join(re.escape(d) for d in TOP_DIRS) + r")/[\w./*{},-]*)(?:#[\w-]+)?")
_BACKTICKED = re.compile(r"`+([^`]+?)`+")
_DOTTED = re.compile(r"(?:" + "|".join(PACKAGES) + r")(?:\.\w+)+")
# File names such as `autopilot.ulg` or `sitl.log` are not module paths.
_FILE_SUFFIX = re.compile(r"\.(?:ulg|tlog|log|npz|json|csv|md|py|toml|txt|png|svg)$")
# Notes outside the repository: the folder, and the note files by name (a repository path ending
# in one of these names is preceded by "/" and so not taken for a note).
_OUTSIDE = re.compile(r"\.\.[/]shared|\bshared[/]|\bnotes[/]|(?<![\w/-])(?:px4-protocol|mavsdk-compat|"
                      r"perf-anchors|sitl-landscape|anchors|architecture)\.md")


def _expand_braces(token: str) -> list[str]:
    """Shell brace expansion: ``a/{b,c/{d,e}}.py`` -> a/b.py, a/c/d.py, a/c/e.py."""
    depth, start = 0, -1
    for i, ch in enumerate(token):
        if ch == "{":
            if depth == 0:
                start = i
            depth += 1
        elif ch == "}" and depth:
            depth -= 1
            if depth == 0:
                head, body, tail = token[:start], token[start + 1:i], token[i + 1:]
                parts, level, last = [], 0, 0
                for j, c in enumerate(body):
                    level += (c == "{") - (c == "}")
                    if c == "," and level == 0:
                        parts.append(body[last:j])
                        last = j + 1
                parts.append(body[last:])
                return [x for p in parts for x in _expand_braces(head + p + tail)]
    return [token]


def _line(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def cited_paths(text: str) -> list[tuple[int, str]]:
    """(line, path) of each repository path cited in ``text``: braces expanded, sentence
    punctuation and ``::name`` suffixes stripped."""
    out: list[tuple[int, str]] = []
    for m in _PATH.finditer(text):
        token = m.group(0).split("::")[0]
        if token.count("{") != token.count("}"):
            token = token.split("{")[0]
        for path in _expand_braces(token):
            path = path.rstrip(".,:;#")
            if path:
                out.append((_line(text, m.start()), path))
    return out


def cited_modules(text: str) -> list[tuple[int, str]]:
    """(line, dotted path) of each module path in backticks: ``pkg.mod.Attr``, or called:
    ``pkg.mod.f(...)``."""
    out: list[tuple[int, str]] = []
    for m in _BACKTICKED.finditer(text):
        body = re.sub(r"\(.*\)$", "", re.sub(r"\.\s+", ".", m.group(1).strip()))
        if _DOTTED.fullmatch(body) and not _FILE_SUFFIX.search(body):
            out.append((_line(text, m.start()), body))
    return out


def anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to '-'."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def path_exists(path: str) -> bool:
    path, _, fragment = path.partition("#")
    if any(c in path for c in "*?["):
        return any(ROOT.glob(path))
    if fragment:
        target = ROOT / path
        return target.is_file() and fragment in {
            anchor(m.group(1)) for m in re.finditer(r"^#+\s+(.+)$", target.read_text(), re.M)}
    return (ROOT / path).exists()


def _module_source(parts: list[str]) -> str | None:
    """Source text of a module or package (a namespace package's is ''), None if there is none."""
    base = ROOT.joinpath(*parts)
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py").read_text()
    if (base / "__init__.py").is_file():
        return (base / "__init__.py").read_text()
    if base.is_dir() and any(base.glob("*.py")):
        return ""
    return None


def module_exists(dotted: str) -> bool:
    """The longest prefix of ``dotted`` that is a module exists and names every remaining part."""
    parts = dotted.split(".")
    for n in range(len(parts), 0, -1):
        source = _module_source(parts[:n])
        if source is not None:
            return all(re.search(rf"\b{re.escape(a)}\b", source) for a in parts[n:])
    return False


def python_prose(source: str) -> str:
    """The docstrings and comments of a Python source, on their own lines (the rest blanked)."""
    lines = source.splitlines()
    prose = [""] * len(lines)
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef) \
                and ast.get_docstring(node, clean=False) is not None:
            doc = node.body[0]
            for i in range(doc.lineno - 1, doc.end_lineno or doc.lineno):
                prose[i] = lines[i]
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            prose[tok.start[0] - 1] = tok.string
    return "\n".join(prose)


MOVES_DOC, MOVES_HEADING = "docs/layout.md", "## What moved"


def without_old_paths(text: str) -> str:
    """docs/layout.md's table of moves names the paths as they were: its first column is history,
    not a citation (blanked, line numbers kept); every other cell is checked."""
    head, sep, moves = text.partition(MOVES_HEADING)
    rows = [re.sub(r"^\|[^|]*\|", "| |", line) if line.startswith("|") else line for line in moves.split("\n")]
    return head + sep + "\n".join(rows)


def cited_texts() -> dict[str, str]:
    """Relative file name -> the text of it whose citations must hold (line numbers kept)."""
    texts = {p.relative_to(ROOT).as_posix(): p.read_text()
             for p in itertools.chain([ROOT / "README.md"], sorted((ROOT / "docs").glob("*.md")))}
    texts[MOVES_DOC] = without_old_paths(texts[MOVES_DOC])
    for pkg in PACKAGES:
        for p in sorted((ROOT / pkg).rglob("*.py")):
            if "__pycache__" not in p.parts:
                texts[p.relative_to(ROOT).as_posix()] = python_prose(p.read_text())
    return texts


def test_the_extractors_find_paths_and_modules_and_skip_the_rest():
    text = ("see `docs/gcs.md`, gcs_scripts/{square,hover}.py and autopilot/{flight/{stack,x},app}/ "
            "(sitl/core.py::SimulatorCore). runs/demo/ DIR/metrics.json coax-sitl/x https://a/tests/b.py\n"
            "`sitl.core.SimulatorCore` ``autopilot.mavlink.link.\n    MavlinkModule`` `wire.pack` `sitl.log` "
            "`autopilot.parameters.param(...)` in tests/.")
    assert [p for _, p in cited_paths(text)] == [
        "docs/gcs.md", "gcs_scripts/square.py", "gcs_scripts/hover.py", "autopilot/flight/stack/",
        "autopilot/flight/x/", "autopilot/app/", "sitl/core.py", "tests/"]
    assert cited_modules(text) == [(2, "sitl.core.SimulatorCore"), (2, "autopilot.mavlink.link.MavlinkModule"),
                                   (3, "autopilot.parameters.param")]
    assert module_exists("sitl.core.SimulatorCore") and module_exists("autopilot.mavlink")
    assert not module_exists("sitl.core.NoSuchThing") and not module_exists("autopilot.no_such_module")
    assert [p for _, p in cited_paths("`docs/px4-reference.md#custom-modes`, README.md#layout.")] == [
        "docs/px4-reference.md#custom-modes", "README.md#layout"]
    assert anchor("Sensor noise (Gazebo classic)") == "sensor-noise-gazebo-classic"
    assert path_exists("README.md#layout") and not path_exists("README.md#no-such-heading")
    assert python_prose('"""doc"""\nx = "sitl/a.py"  # c\ny = 1\n').split("\n") == ['"""doc"""', "# c", ""]


def test_the_outside_pattern_catches_note_citations_only():
    for cited in ("`../" "shared/x`", "notes" "/px4-protocol.md", "(perf-anchors.md)", "`anchors.md` 2.3"):
        assert _OUTSIDE.search(cited), cited
    for fine in ("docs/px4-reference.md", "docs/anchors.md", "release notes"):
        assert not _OUTSIDE.search(fine), fine


def test_every_cited_repository_path_and_module_exists():
    missing = []
    for name, text in cited_texts().items():
        missing += [f"{name}:{n}: {path}" for n, path in cited_paths(text) if not path_exists(path)]
        missing += [f"{name}:{n}: `{dotted}`" for n, dotted in cited_modules(text) if not module_exists(dotted)]
    assert not missing, "cited but not in the repository:\n" + "\n".join(missing)


def test_nothing_cites_notes_outside_the_repository():
    found = [f"{name}:{n}: {line.strip()}" for name, text in cited_texts().items()
             for n, line in enumerate(text.splitlines(), 1) if _OUTSIDE.search(line)]
    assert not found, "cite docs/px4-reference.md instead of notes outside the repository:\n" + "\n".join(found)

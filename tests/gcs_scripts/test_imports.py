"""The scripts drive any PX4 vehicle: they import only mavsdk, the standard library, numpy and
each other, nothing of this repository's vehicle or simulator."""
import ast
import sys
from pathlib import Path

import gcs_scripts

ALLOWED = {"mavsdk", "numpy", "gcs_scripts"}
FORBIDDEN = {"autopilot", "sitl", "coax_model", "coax_link", "coax_sim", "coax_cli"}


def imported_packages(path: Path) -> set[str]:
    """Top-level package of every import in a module (absolute imports, at any depth)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_gcs_scripts_import_only_mavsdk_the_standard_library_and_each_other():
    modules = sorted(Path(gcs_scripts.__file__).parent.glob("*.py"))
    assert len(modules) >= 8
    for path in modules:
        names = imported_packages(path)
        assert not names & FORBIDDEN, f"{path.name} imports {sorted(names & FORBIDDEN)}"
        others = names - ALLOWED - set(sys.stdlib_module_names)
        assert not others, f"{path.name} imports {sorted(others)}"


def test_the_check_sees_nested_imports(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("import os\ndef g():\n    from coax_model.frames import Home\n    import sitl.core\n")
    assert imported_packages(f) == {"os", "coax_model", "sitl"}

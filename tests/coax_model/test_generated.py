"""The committed generated dynamics are exactly what the symbolic derivation produces."""
import pytest

sympy = pytest.importorskip("sympy")

from coax_model import derive  # noqa: E402


@pytest.mark.slow
def test_regenerating_gives_the_committed_module():
    assert derive.OUT_PATH.read_text() == derive.generate()

"""Shared check for broken airframe files (used by the model and sensor tests)."""
import re

import pytest

from coax_model.airframe import DEFAULT_AIRFRAME, AirframeError, load_airframe

BASE = DEFAULT_AIRFRAME.read_text()
# the default airframe without its [aero] table: the paper's drag-free plant (docs/model.md#aerodynamics)
NO_AERO = re.sub(r"\[aero\].*?\n\n", "", BASE, flags=re.S)


def assert_names_key_and_file(tmp_path, text: str, key: str) -> None:
    """Loading ``text`` (an edit of the default airframe) fails naming ``key`` and the file."""
    assert text != BASE
    f = tmp_path / "broken.toml"
    f.write_text(text)
    with pytest.raises(AirframeError) as e:
        load_airframe(f)
    msg = str(e.value)
    assert str(f) in msg and re.search(rf"'{re.escape(key)}", msg), msg

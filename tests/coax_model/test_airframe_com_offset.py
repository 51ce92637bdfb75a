"""The main body's optional ``body.com_offset`` (m, B FLU): default, units checks, one-line
errors naming the key, and the copies (``scaled``, ``com_shifted``) that keep it."""
import re

import pytest

from coax_model.airframe import COM_OFFSET_MAX_M, AirframeError, load_airframe
from tests.airframe_checks import BASE, assert_names_key_and_file


def _with(table: str, line: str) -> str:
    """The default airframe with ``line`` as the first key of ``[table]``."""
    text, n = re.subn(rf"^\[{table}\][^\n]*\n", lambda m: m.group(0) + line + "\n", BASE, count=1, flags=re.M)
    assert n == 1
    return text


def test_without_the_key_the_offset_is_zero_and_the_key_is_read_in_metres(tmp_path):
    assert load_airframe(None).body.com_offset == (0.0, 0.0, 0.0)
    f = tmp_path / "com.toml"
    f.write_text(_with("body", "com_offset = [0.005, -0.002, 0.001]"))
    assert load_airframe(f).body.com_offset == (0.005, -0.002, 0.001)


@pytest.mark.parametrize("table, line, key, why", [
    ("body", "com_offset = [0.06, 0.0, 0.0]", "body.com_offset[0]", "must lie in [-0.05, 0.05] m"),
    ("body", "com_offset = [0.0, -0.051, 0.0]", "body.com_offset[1]", "must lie in"),
    ("body", "com_offset = [0.0, 0.0, nan]", "body.com_offset[2]", "finite number"),
    ("body", "com_offset = [0.0, 0.0]", "body.com_offset", "list of 3 numbers"),
    ("body", 'com_offset = "5 mm"', "body.com_offset", "list of 3 numbers"),
    ("motor", "com_offset = [0.0, 0.0, 0.0]", "motor.com_offset", "unknown key"),
    ("arm_s1", "com_offset = [0.001, 0.0, 0.0]", "arm_s1.com_offset", "unknown key"),
])
def test_a_bad_offset_is_refused_in_one_line_naming_the_key(tmp_path, table, line, key, why):
    text = _with(table, line)
    assert_names_key_and_file(tmp_path, text, key)
    f = tmp_path / "broken.toml"
    with pytest.raises(AirframeError) as e:
        load_airframe(f)
    assert why in str(e.value) and "\n" not in str(e.value)


def test_scaled_and_com_shifted_keep_and_add_to_the_offset(tmp_path):
    f = tmp_path / "com.toml"
    f.write_text(_with("body", "com_offset = [0.001, 0.0, 0.002]"))
    af = load_airframe(f)
    heavy = af.scaled(1.1, 1.2)
    assert heavy.body.com_offset == (0.001, 0.0, 0.002) and heavy.body.mass == pytest.approx(af.body.mass * 1.1)
    moved = heavy.com_shifted(0.004, -0.003)
    assert moved.body.com_offset == pytest.approx((0.005, -0.003, 0.002))
    assert moved.body.mass == heavy.body.mass and moved.arm_s1 == heavy.arm_s1
    with pytest.raises(ValueError, match=f"at most {COM_OFFSET_MAX_M:g} m"):
        af.com_shifted(COM_OFFSET_MAX_M, 0.0)  # 0.051 m in all
    with pytest.raises(ValueError, match="finite"):
        af.com_shifted(float("nan"), 0.0)

"""``--signing-key FILE`` of ``coax-autopilot run`` and ``coax-sim run`` (issue 14): a key file
readable by others, malformed or missing is refused in one line, exit 2, before anything starts;
a good one is stored beside the parameters (mode 0600) at start; a broken stored key file is
refused as a broken parameter file is."""
import json
import os
import socket
import stat

import pytest

from autopilot.app.cli import PROG, main
from autopilot.mavlink.messages import GCS_LOCAL_BASE_PORT
from autopilot.mavlink.signing import key_path
from coax_cli.instance import RUNTIME_ENV
from coax_cli.signing_key import read_key_file
from coax_sim import cli as sim_cli

NO_SIM = "tcp:127.0.0.1:1"  # nothing listens there
INSTANCE = 57  # this file's (below the baseline's 60-249): GCS link port 18627
KEY_HEX = "00112233445566778899aabbccddeeff" * 2


@pytest.fixture(autouse=True)
def runtime(tmp_path, monkeypatch):
    monkeypatch.setenv(RUNTIME_ENV, str(tmp_path / "run"))


def key_file(tmp_path, text, mode=0o600):
    path = tmp_path / "key.hex"
    path.write_text(text)
    path.chmod(mode)
    return path


def run(tmp_path, *flags):
    return main(["run", "--instance", str(INSTANCE), "--sim", NO_SIM, "--params-file", str(tmp_path / "p.json"),
                 *flags])


def one_line_error(capsys, prog=PROG) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"{prog}: error: "), err
    return err


def test_whitespace_around_the_key_is_allowed(tmp_path):
    assert read_key_file(str(key_file(tmp_path, f"\n  {KEY_HEX.upper()}\n"))) == bytes.fromhex(KEY_HEX)


@pytest.mark.parametrize(("text", "mode", "said"), [
    (KEY_HEX, 0o644, "readable by others (mode 0644); chmod 600"),
    (KEY_HEX, 0o620, "readable by others (mode 0620)"),
    (KEY_HEX[:-1], 0o600, "64 hex characters, got 63"),
    (KEY_HEX[:-2] + "zz", 0o600, "hex characters (0-9, a-f) only"),
    ("é" * 64, 0o600, "64 hex characters"),
])
def test_a_bad_key_file_is_refused_in_one_line(tmp_path, capsys, text, mode, said):
    assert run(tmp_path, "--signing-key", str(key_file(tmp_path, text, mode))) == 2
    assert said in one_line_error(capsys)
    assert not key_path(tmp_path / "p.json").exists()


def test_a_missing_key_file_is_refused_in_one_line(tmp_path, capsys):
    assert run(tmp_path, "--signing-key", str(tmp_path / "nope")) == 2
    assert "No such file or directory" in one_line_error(capsys)


def test_coax_sim_run_refuses_a_bad_key_file_before_it_starts_anything(tmp_path, capsys):
    path = key_file(tmp_path, KEY_HEX, 0o640)
    assert sim_cli.main(["run", "--instance", str(INSTANCE), "--log-dir", str(tmp_path / "logs"),
                         "--signing-key", str(path)]) == 2
    assert "readable by others" in one_line_error(capsys, "coax-sim")
    assert not (tmp_path / "logs").exists()


def test_the_key_is_stored_beside_the_parameters_at_start(tmp_path, capsys):
    """The run stops at its links (a port held), after the vehicle took the key."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", GCS_LOCAL_BASE_PORT + INSTANCE))
        assert run(tmp_path, "--signing-key", str(key_file(tmp_path, KEY_HEX))) == 2
    assert "Signing: key set" in capsys.readouterr().out
    stored = key_path(tmp_path / "p.json")
    assert stat.S_IMODE(os.stat(stored).st_mode) == 0o600
    assert json.loads(stored.read_text())["key"] == KEY_HEX


def test_a_broken_stored_key_file_is_refused_in_one_line(tmp_path, capsys):
    key_path(tmp_path / "p.json").write_text('{"key": "00"}')
    assert run(tmp_path) == 2
    assert "not a signing key file" in one_line_error(capsys)

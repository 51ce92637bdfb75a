"""A log folder that cannot be written stops every console script at start: one line naming the
folder and the cause, exit 2, no traceback (and nothing started)."""
import os

import pytest

from autopilot.app import cli as autopilot_cli
from coax_cli.logdir import check_log_dir
from coax_sim import cli as sim_cli
from sitl import cli as sitl_cli

AS_ROOT = os.geteuid() == 0  # root writes into read-only folders: chmod does not bite


def runs(tmp_path):
    """(console script, main, argv with the log folder last)."""
    return [("coax-sim", sim_cli.main, ["run", "--instance", "26", "--log-dir"]),
            ("coax-sim", sim_cli.main, ["fly", "hover", "--out"]),
            ("coax-sitl", sitl_cli.main, ["--instance", "26", "--log-dir"]),
            ("coax-autopilot", autopilot_cli.main, ["run", "--instance", "26", "--log-dir"])]


def bad_folders(tmp_path):
    """(folder, the cause the message names); read-only ones only when not root."""
    regular = tmp_path / "a-file"
    regular.write_text("x")
    out = [(regular, "not a directory"), (regular / "logs", "Not a directory")]
    if not AS_ROOT:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o555)
        out += [(locked, "Permission denied"), (locked / "new", "Permission denied")]
    return out


def test_every_console_script_refuses_an_unwritable_log_folder_at_start(tmp_path, capsys):
    for folder, cause in bad_folders(tmp_path):
        for prog, main, argv in runs(tmp_path):
            assert main([*argv, str(folder)]) == 2, (prog, argv, folder)
            out, err = capsys.readouterr()
            assert err == f"{prog}: error: log directory {folder}: {cause}\n", (prog, argv)
            assert "flying" not in out and "running" not in out


@pytest.mark.skipif(AS_ROOT, reason="root writes into read-only folders")
def test_a_read_only_folder_is_refused(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    with pytest.raises(ValueError, match=f"log directory {locked}: Permission denied"):
        check_log_dir(locked)
    assert list(locked.iterdir()) == []


def test_a_writable_folder_is_created_and_left_clean(tmp_path):
    folder = tmp_path / "a" / "b"
    assert check_log_dir(folder) == folder
    assert folder.is_dir() and list(folder.iterdir()) == []

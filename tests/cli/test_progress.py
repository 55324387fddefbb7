"""The progress bar: on stderr when it is a terminal (rollouts done, steps/s, ETA), absent when
stderr is not a terminal or with --quiet."""

from __future__ import annotations

import fcntl
import os
import pty
import struct
import subprocess
import termios

from helpers import LONG, default_sigint, flexarm_cmd, run_cli


def run_on_terminal(*args):
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))
    proc = subprocess.Popen(flexarm_cmd(*args), stderr=slave, stdout=subprocess.DEVNULL,
                            text=True, preexec_fn=default_sigint)  # fmt: skip
    os.close(slave)
    data = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # EIO once the child closed the terminal
            break
        if not chunk:
            break
        data += chunk
    proc.wait(timeout=120)
    os.close(master)
    return proc.returncode, data.decode(errors="replace")


def test_bar_on_a_terminal(tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text(LONG)
    rc, err = run_on_terminal("rollout", spec, "-o", tmp_path / "out.npz")
    assert rc == 0, err
    assert "48/48" in err and "steps/s" in err and "rollout/s" in err and "<00:00" in err


def test_quiet_on_a_terminal(tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text(LONG.replace("steps = 100000", "steps = 10000"))
    rc, err = run_on_terminal("rollout", spec, "-o", tmp_path / "out.npz", "--quiet")
    assert rc == 0 and err == "", err


def test_no_bar_when_not_a_terminal(tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text(LONG.replace("steps = 100000", "steps = 10000"))
    proc = run_cli("rollout", spec, "-o", tmp_path / "out.npz")
    assert proc.returncode == 0
    assert "%|" not in proc.stderr and "steps/s" not in proc.stderr

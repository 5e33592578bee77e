"""Progress of long commands: a bar on a terminal, plain periodic lines otherwise, all on stderr."""

from __future__ import annotations

import fcntl
import io
import os
import pty
import re
import select
import shutil
import struct
import subprocess
import sys
import termios
import time

import pytest

from refloat.apps import cli, common

REFLOAT = shutil.which("refloat") or ""
_SHORT = ["--set", "simulation.duration_s=200", "--no-figures"]


class _Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


@pytest.fixture
def clock(monkeypatch):
    c = _Clock()
    monkeypatch.setattr(time, "monotonic", c)
    return c


def test_plain_lines_come_every_interval_and_at_the_end(monkeypatch, clock):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with common.Progress("study", 100, "run", tty=False, interval=10.0) as bar:
        for done in range(1, 101):
            clock.t += 0.5  # 100 updates over 50 s: a line at 10, 20, 30, 40 s and the final one
            bar(done)
    lines = err.getvalue().splitlines()
    assert "\r" not in err.getvalue()
    assert len(lines) == 5, lines
    assert lines[0].startswith("study:  20% 20/100 run [00:10<00:40")  # 20 runs in 10 s: 40 s left
    assert "2.00run/s" in lines[0]
    assert lines[-1].startswith("study: 100% 100/100 run [00:50<00:00")


def test_plain_mode_reports_fractions_of_runs_and_new_labels(monkeypatch, clock):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with common.Progress("compare", 4, "run", tty=False, interval=1.0) as bar:
        clock.t += 2.0
        bar(1.5, 4, "compare: pid")
    line = err.getvalue().splitlines()[0]
    assert line.startswith("compare: pid:  38% 1.5/4 run [00:02<00:03")


def test_bar_mode_redraws_in_place(monkeypatch, clock):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with common.Progress("run", 2000, "sim-s", tty=True) as bar:
        for k in range(1, 11):
            clock.t += 1.0
            bar.fraction(k / 10)
    text = err.getvalue()
    assert text.count("\r") >= 10  # one redraw per update, in place
    assert "2000/2000 sim-s" in text and "100%|" in text


@pytest.mark.parametrize("tty", [False, True], ids=["plain", "bar"])
def test_work_that_ends_early_ends_the_bar_where_it_stopped(monkeypatch, clock, tty):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with common.Progress("run", 2000, "sim-s", tty=tty) as bar:
        clock.t += 5.0
        bar.fraction(1.0)  # the solver reports its end as the whole duration
        bar.end(126, "ended early at 126 of 2000 sim-s (surfaced)")
    last = err.getvalue().replace("\r", "\n").strip().splitlines()[-1]
    assert "run, ended early at 126 of 2000 sim-s (surfaced): 100%" in last
    assert "126/126 sim-s" in last and "2000/2000" not in last


def test_failed_work_prints_no_final_line(monkeypatch, clock):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with pytest.raises(RuntimeError), common.Progress("run", 10, "run", tty=False):
        raise RuntimeError("boom")
    assert err.getvalue() == ""


# --- end to end through the installed command -----------------------------------------------------


@pytest.mark.skipif(not REFLOAT, reason="needs the installed refloat command")
def test_run_without_a_terminal_writes_plain_lines_to_stderr_only(tmp_path):
    proc = subprocess.run([REFLOAT, "run", *_SHORT, "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "%" not in proc.stdout and "sim-s" not in proc.stdout  # stdout: the summary only
    assert "\r" not in proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert re.match(r"velayudhan2018-250m \(paper mode\): 100% 200/200 sim-s \[\d\d:\d\d<00:00, ", last), last


@pytest.mark.skipif(not REFLOAT, reason="needs the installed refloat command")
def test_run_on_a_terminal_draws_a_bar_on_stderr(tmp_path):
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a 100-column terminal
    proc = subprocess.Popen([REFLOAT, "run", *_SHORT, "--out", str(tmp_path / "o")], stdout=subprocess.PIPE,
                            stderr=slave, text=False)
    os.close(slave)
    chunks = []
    while True:
        ready, _, _ = select.select([master], [], [], 60)
        if not ready:
            break
        try:
            data = os.read(master, 4096)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    out, _ = proc.communicate(timeout=60)
    os.close(master)
    err = b"".join(chunks).decode("utf-8", "replace")
    assert proc.returncode == 0
    assert "\r" in err and "100%|" in err and "200/200 sim-s" in err
    assert b"sim-s" not in out and b"wrote" in out


def test_montecarlo_reports_runs_on_stderr(tmp_path):
    pytest.importorskip("pandas")
    from click.testing import CliRunner

    toml = tmp_path / "case.toml"
    from refloat.scenario import packaged_text

    toml.write_text(packaged_text("velayudhan2018-250m").replace("duration_s = 2000.0", "duration_s = 60.0"), encoding="utf-8")
    res = CliRunner().invoke(cli.main, ["montecarlo", str(toml), "--runs", "3", "--no-figures", "--out", str(tmp_path / "mc")])
    assert res.exit_code == 0, res.output
    assert "montecarlo velayudhan2018-250m (paper mode): 100% 3/3 run" in res.stderr
    assert "100%" not in res.stdout

"""One service per recordings directory: a second one is refused, naming the holder; readers still read."""

import json
import os
import subprocess
import sys

import pytest
from svc_support import bundle, finished, serve_until

from companion.app.cli import main
from companion.domain.exceptions import AlreadyRunning
from companion.storage.instance_lock import InstanceLock
from companion.storage.recording.reader import read_recording


def test_a_second_service_on_the_same_directory_is_refused_and_the_first_run_stays_readable(tmp_path, capsys):
    first = bundle(tmp_path)
    try:
        with pytest.raises(AlreadyRunning, match=f"pid {os.getpid()}"):
            bundle(tmp_path)
        from companion.mavlink import commands as cmd

        out = first.service.run_alignment(cmd.StartRequest(1, None, None, None, "test"))
        serve_until(first, finished, max_s=30.0)
        assert main(["replay", str(out.recording), "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["heading_deg"] == pytest.approx(out.result.heading_deg)
        assert len(read_recording(out.recording).dwells()) == 17
    finally:
        first.close()
    again = bundle(tmp_path)
    again.close()


def test_the_command_line_exits_2_naming_the_process_that_holds_the_directory(tmp_path):
    runs = tmp_path / "runs"
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from companion.storage.instance_lock import recordings_lock;"
                               f"recordings_lock({str(runs)!r}); print('held', flush=True); time.sleep(60)"],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        done = subprocess.run([sys.executable, "-m", "companion", "run", "--out", str(runs)], capture_output=True, text=True, timeout=60)
        assert done.returncode == 2
        assert f"pid {holder.pid}" in done.stderr and "in use by another north-finder" in done.stderr
    finally:
        holder.kill()
        holder.wait()


def test_a_dead_holder_does_not_block(tmp_path):
    lock = InstanceLock(tmp_path / "x.lock", "test").acquire()
    lock.release()
    InstanceLock(tmp_path / "x.lock", "test").acquire().release()

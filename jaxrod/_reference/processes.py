"""Killing a run mid-way, for the tests of what SIGKILL leaves on disk (the README's "SIGKILL mid-run,
then `resume`" and its larger twin in the slow set)."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import h5py


def kill_once_frames_are_written(proc: subprocess.Popen, path: Path, frames: int, timeout: float = 120.0):
    """Send SIGKILL to `proc` (a `simulate` writing to `path`) once the file holds at least `frames`
    frames, or after `timeout` seconds, or at once if it has exited; then wait for it. The file is read as
    SWMR does, while the run writes it; one that does not exist yet, or has no `t` yet, is waited for."""
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
            try:
                with h5py.File(path, "r", libver="latest", swmr=True) as f:
                    if f["t"].shape[0] >= frames:
                        break
            except (OSError, KeyError):
                pass
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        proc.kill()

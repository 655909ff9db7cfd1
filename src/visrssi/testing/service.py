"""Test support: run `visrssi collect` (or any service that prints "listening on <url>") as a child process.

Used by the tests and the soak benchmark, which must exercise the real service, not an import.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

READY_MARK = "listening on "
# Generous, for start and stop alike: at load 4 on 2 cores, importing torch alone takes tens of seconds.
LIMIT_S = 120.0


class ServiceProcess:
    """Starts `argv`, waits until it prints its URL, and stops it; its stderr goes to `log_path`."""

    def __init__(self, argv: list[str], log_path: Path, timeout_s: float = LIMIT_S):
        self.log_path = Path(log_path)
        self.url: str | None = None
        with open(self.log_path, "a") as log:
            self.process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=log, text=True,
                                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
        ready = threading.Event()

        def watch_stdout():  # keeps draining stdout, so the child never blocks on a full pipe
            for line in self.process.stdout:
                if READY_MARK in line and self.url is None:
                    self.url = line.rsplit(READY_MARK, 1)[1].strip()
                    ready.set()

        threading.Thread(target=watch_stdout, daemon=True).start()
        if not ready.wait(timeout_s):
            self.kill()
            raise RuntimeError(f"{' '.join(argv)} did not start within {timeout_s} s; "
                               f"its log {self.log_path} says:\n{self.log_path.read_text()}")

    @classmethod
    def collector(cls, settings_file: Path, log_path: Path | None = None) -> "ServiceProcess":
        settings_file = Path(settings_file)
        return cls([sys.executable, "-m", "visrssi.cli", "collect", "--config", str(settings_file)],
                   log_path or settings_file.with_suffix(".log"))

    def peak_rss_mib(self) -> float:
        """The child's peak resident memory so far (Linux: VmHWM)."""
        for line in Path(f"/proc/{self.process.pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
        raise RuntimeError("VmHWM not reported by /proc")

    def stop(self, timeout_s: float = LIMIT_S) -> int:
        """SIGTERM, then wait: the clean shutdown path."""
        if self.process.poll() is None:
            self.process.terminate()
        return self.process.wait(timeout_s)

    def kill(self) -> None:
        """SIGKILL, as a crash or a power cut would."""
        self.process.kill()
        self.process.wait(10)

"""Start a private ROS master and the pushmpc nodes as processes (tests, examples).

``Roscore`` runs ``roscore -p PORT`` on the loopback interface in its own process group and
stops that group (and only it) on exit::

    with Roscore() as core:
        sim = core.start("sim", "scenario.toml", "--rate", "5")
        ctl = core.start("run", "scenario.toml")
        ctl.wait(60); sim.wait(60)
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import xmlrpc.client
from pathlib import Path
from types import TracebackType
from typing import Any

__all__ = ["Roscore", "free_port", "ros_env"]


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def ros_env(port: int, home: str | Path) -> dict[str, str]:
    """The environment of a node talking to the master on ``127.0.0.1:port``."""
    env = dict(os.environ)
    env.update(ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1",
               ROS_HOME=str(home), ROS_LOG_DIR=str(Path(home) / "log"),
               PYTHONUNBUFFERED="1")
    env.pop("ROS_HOSTNAME", None)
    return env


class Roscore:
    """A ``roscore`` on a free loopback port (``port``, ``uri``, ``env``), and node launcher."""

    def __init__(self, port: int | None = None, home: str | Path | None = None,
                 timeout: float = 30.0) -> None:
        self.port = free_port() if port is None else int(port)
        self._tmp = None if home is not None else tempfile.TemporaryDirectory(prefix="ros-")
        self.home = Path(home if home is not None else self._tmp.name)  # type: ignore[union-attr]
        self.env = ros_env(self.port, self.home)
        self.uri = self.env["ROS_MASTER_URI"]
        self.timeout = timeout
        self._proc: subprocess.Popen[bytes] | None = None
        self._nodes: list[subprocess.Popen[bytes]] = []

    def __enter__(self) -> Roscore:
        log = (self.home / "roscore.log").open("wb")
        self._proc = subprocess.Popen(["roscore", "-p", str(self.port)], env=self.env,
                                      stdout=log, stderr=subprocess.STDOUT,
                                      start_new_session=True)
        master = xmlrpc.client.ServerProxy(self.uri)
        end = time.monotonic() + self.timeout
        while True:
            try:
                reply: Any = master.getPid("/pushmpc_launch")
                if reply[0] == 1:
                    break
            except OSError:
                pass
            if self._proc.poll() is not None or time.monotonic() > end:
                self.__exit__(None, None, None)
                raise RuntimeError(f"roscore did not start on port {self.port} (see "
                                   f"{self.home / 'roscore.log'})")
            time.sleep(0.1)
        return self

    def start(self, command: str, *args: str, out: Path | None = None
              ) -> subprocess.Popen[bytes]:
        """Start ``pushmpc ros COMMAND ARGS…`` (stdout and stderr to ``out`` if given)."""
        fh = out.open("wb") if out is not None else subprocess.DEVNULL
        proc = subprocess.Popen([sys.executable, "-m", "pushmpc.cli", "ros", command, *args],
                                env=self.env, stdout=fh, stderr=subprocess.STDOUT,
                                start_new_session=True)
        self._nodes.append(proc)
        return proc

    @staticmethod
    def _stop(proc: subprocess.Popen[bytes], timeout: float = 5.0) -> None:
        if proc.poll() is not None:
            return
        try:
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(timeout)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(timeout)

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        for proc in self._nodes:
            self._stop(proc)
        if self._proc is not None:
            self._stop(self._proc, timeout=10.0)
            self._proc = None
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

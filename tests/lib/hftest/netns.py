"""Shared by the scripts that run hexforced over LCM udpm (tests/daemon/test_daemon.py,
tests/daemon/test_faults.py, tests/daemon/test_integration.py, bench/soak.py): a network
namespace of their own, with only `lo` and multicast routed to it, so that no
traffic leaves the test; Python's LCM from PyPI in a venv under the build
directory (Debian packages no python3-lcm); and a watcher of HEXFORCE_STATUS."""
import os
import subprocess
import sys
import threading
import time

URL = "udpm://239.255.76.67:7667?ttl=0"
GROUP, PORT = "239.255.76.67", 7667


def _venv_python(build):
    venv_dir = os.path.join(build, "lcm-venv")
    py = os.path.join(venv_dir, "bin", "python")
    if not os.path.exists(py):
        import venv
        venv.create(venv_dir, with_pip=True)
    if subprocess.run([py, "-c", "import lcm"], capture_output=True).returncode != 0:
        subprocess.run([py, "-m", "pip", "install", "-q", "lcm==1.5.3"], check=True)
    return py


def enter(build, with_lcm=True):
    """Re-executes the calling script under `unshare -n` (with the venv's
    Python when with_lcm) unless it runs there already; then brings `lo` up,
    routes multicast to it and puts the generated LCM types on sys.path."""
    if os.environ.get("HEXFORCE_NETNS") != "1":
        py = _venv_python(build) if with_lcm else sys.executable
        unshare = ["unshare", "-n"] if os.geteuid() == 0 else ["unshare", "-r", "-n"]
        os.execvpe(unshare[0], unshare + [py] + sys.argv, dict(os.environ, HEXFORCE_NETNS="1"))
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    subprocess.run(["ip", "route", "add", "224.0.0.0/4", "dev", "lo"], check=True)
    sys.path.insert(0, os.path.join(build, "lcmtypes", "python"))


class StatusWatcher:
    """Every HEXFORCE_STATUS, handled on a thread of its own: `latest`, and
    `all` of them in order (both under `lock`). Call after enter()."""

    def __init__(self, lc, timeout=3.0):
        import hexforce
        self._decode = hexforce.status_t.decode
        self.lc, self.latest, self.all, self.timeout = lc, None, [], timeout
        self.lock = threading.Lock()
        self.stop = False
        lc.subscribe("HEXFORCE_STATUS", self._on)
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _on(self, ch, data):
        s = self._decode(data)
        with self.lock:
            self.latest = s
            self.all.append(s)

    def _run(self):
        while not self.stop:
            self.lc.handle_timeout(50)

    def forget(self):
        """Until the next status, `latest` is None (a new instance's, say)."""
        with self.lock:
            self.latest = None

    def wait(self, pred, timeout=None):
        """The first latest status that satisfies pred within timeout
        (default: the one given at construction), or None."""
        end = time.time() + (self.timeout if timeout is None else timeout)
        while time.time() < end:
            with self.lock:
                s = self.latest
            if s is not None and pred(s):
                return s
            time.sleep(0.01)
        return None

    def later(self, n=1, timeout=None):
        """The n-th status published after this call (a window measured in
        the daemon's own statuses, not in the clock's seconds), or None."""
        with self.lock:
            start = len(self.all)
        end = time.time() + (self.timeout if timeout is None else timeout)
        while time.time() < end:
            with self.lock:
                if len(self.all) >= start + n:
                    return self.all[start + n - 1]
            time.sleep(0.01)
        return None

    def settled(self, pred, timeout=None):
        """Once pred holds, the next status after it: what the loop made of
        something the LCM side had counted (None if pred never holds)."""
        s = self.wait(pred, timeout)
        return self.later(1, timeout) if s is not None else None

    @staticmethod
    def rejects(s):
        return dict(zip(s.reject_reason, s.reject_count))

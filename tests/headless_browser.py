"""A page opened in headless Chromium, driven over the DevTools protocol through a pipe.

``chromium --remote-debugging-pipe`` reads protocol commands on its fd 3 and writes answers and
events on fd 4, each a JSON message ended by a NUL byte: no web socket, no driver package, no
port. :func:`open_page` loads a file at a window size and returns what a reader would meet there:
console errors, uncaught exceptions, failed loads, the value of a JavaScript probe and a screenshot.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "chrome")


def find_browser() -> str | None:
    """The first Chromium-family browser on PATH (or in $CHROMIUM), else None."""
    named = os.environ.get("CHROMIUM")
    if named and shutil.which(named):
        return shutil.which(named)
    return next((shutil.which(b) for b in BROWSERS if shutil.which(b)), None)


@dataclass
class PageVisit:
    probe: object  # what the probe expression returned (JSON value)
    errors: list[str] = field(default_factory=list)  # console errors, exceptions, failed loads
    screenshot_png: bytes = b""


class _Pipe:
    def __init__(self, browser: str, profile: str):
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()

        def wire():  # in the child: the protocol's fds 3 (commands in) and 4 (answers out)
            import fcntl

            high = [fcntl.fcntl(fd, fcntl.F_DUPFD, 10) for fd in (to_child_r, from_child_w)]  # no clash with 3, 4
            for fd, target in zip(high, (3, 4)):
                os.dup2(fd, target, inheritable=True)

        self.proc = subprocess.Popen(
            [browser, "--headless=new", "--remote-debugging-pipe", "--no-sandbox", "--disable-gpu",
             "--no-first-run", "--no-default-browser-check", "--disable-extensions",
             "--allow-file-access-from-files", f"--user-data-dir={profile}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            preexec_fn=wire, close_fds=False)
        os.close(to_child_r)
        os.close(from_child_w)
        self._buf = b""
        self._next_id = 0
        self.events: list[dict] = []

    def send(self, method: str, params: dict | None = None, session: str | None = None,
             timeout_s: float = 60.0) -> dict:
        self._next_id += 1
        msg = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        while True:
            reply = self._read(timeout_s)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_event(self, method: str, timeout_s: float = 60.0) -> dict:
        for i, ev in enumerate(self.events):
            if ev.get("method") == method:
                return self.events.pop(i)
        while True:
            ev = self._read(timeout_s)
            if ev.get("method") == method:
                return ev
            self.events.append(ev)

    def _read(self, timeout_s: float) -> dict:
        import select

        deadline = time.monotonic() + timeout_s
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._from_child], [], [], left)[0]:
                raise TimeoutError("no answer from the browser")
            chunk = os.read(self._from_child, 1 << 20)
            if not chunk:
                raise RuntimeError("the browser closed its pipe")
            self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def close(self) -> None:
        try:
            self.send("Browser.close", timeout_s=10)
        except (RuntimeError, TimeoutError, OSError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._to_child)
        os.close(self._from_child)


def open_page(path: str | os.PathLike, probe: str, *, width: int = 1400, height: int = 900,
              browser: str | None = None) -> PageVisit:
    """Load ``path`` in a fresh headless Chromium at ``width`` x ``height`` CSS px, wait for its
    load event (all images in), evaluate the JavaScript expression ``probe`` and screenshot the
    first screen."""
    browser = browser or find_browser()
    if browser is None:
        raise FileNotFoundError("no Chromium-family browser on PATH")
    with tempfile.TemporaryDirectory(prefix="pregme-chromium-") as profile:
        pipe = _Pipe(browser, profile)
        try:
            target = pipe.send("Target.createTarget", {"url": "about:blank"})["targetId"]
            sid = pipe.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            for domain in ("Page", "Runtime", "Log"):
                pipe.send(f"{domain}.enable", session=sid)
            pipe.send("Emulation.setDeviceMetricsOverride",
                      {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False}, session=sid)
            pipe.send("Page.navigate", {"url": Path(path).resolve().as_uri()}, session=sid)
            pipe.wait_event("Page.loadEventFired")
            value = pipe.send("Runtime.evaluate", {"expression": probe, "returnByValue": True,
                                                   "awaitPromise": True}, session=sid)
            if "exceptionDetails" in value:
                raise RuntimeError(f"probe failed: {value['exceptionDetails']}")
            shot = pipe.send("Page.captureScreenshot", {"format": "png"}, session=sid)
            errors = []
            for ev in pipe.events:
                m, p = ev.get("method"), ev.get("params", {})
                if m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                    errors.append("console: " + " ".join(str(a.get("value", a.get("description")))
                                                         for a in p.get("args", [])))
                elif m == "Runtime.exceptionThrown":
                    errors.append("exception: " + str(p.get("exceptionDetails", {}).get("text")))
                elif m == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                    errors.append("log: " + p["entry"].get("text", "") + " " + p["entry"].get("url", ""))
            return PageVisit(value["result"].get("value"), errors, base64.b64decode(shot["data"]))
        finally:
            pipe.close()

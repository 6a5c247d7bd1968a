"""Headless Chromium for the tests, driven over the DevTools protocol on a
pipe (``--remote-debugging-pipe``: no websocket library, no port), and the
Rerun web viewer served by ``rerun --serve-web``.

The flags are the ones this machine needs (docs: the env notes): no sandbox
as root, no GPU, no background network traffic (connections out are refused
here), a fresh profile. The viewer is told to use WebGL (``renderer=webgl``)
on ANGLE's SwiftShader: WebGPU in software rendering crashes it.
"""
from __future__ import annotations

import base64
import json
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import urllib.parse
from pathlib import Path
from typing import Any

BROWSERS = ("chromium-headless-shell", "chromium", "chromium-browser")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--hide-scrollbars",
         "--mute-audio", "--remote-debugging-pipe")

#: Protocol domains whose events are kept. Not ``Runtime``: the viewer logs
#: thousands of shader-compiler lines to the console, and receiving them
#: slows the page down by a factor of several; errors come through ``Log``.
DOMAINS = ("Log.enable", "Page.enable")


def _end(proc: subprocess.Popen) -> None:
    """End a process we started, and its children (its own session)."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
    except ProcessLookupError:
        pass


def find_browser() -> str | None:
    """The first Chromium on PATH, or None."""
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port: int, proc: subprocess.Popen, tries: int = 300) -> None:
    for _ in range(tries):
        if proc.poll() is not None:
            raise RuntimeError(f"the server ended with {proc.returncode}")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise RuntimeError(f"nothing listens on port {port}")


class Chromium:
    """One headless browser with one page; :meth:`close` ends it."""

    def __init__(self, width: int, height: int) -> None:
        binary = find_browser()
        if binary is None:
            raise FileNotFoundError("no Chromium on PATH")
        self.profile = tempfile.mkdtemp(prefix="netsim-chromium-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()

        def pipes() -> None:   # the protocol's fixed descriptors: 3 in, 4 out
            os.dup2(to_browser_r, 3)
            os.dup2(from_browser_w, 4)

        self.proc = subprocess.Popen(
            [binary, *FLAGS, f"--user-data-dir={self.profile}",
             f"--window-size={width},{height}", "about:blank"],
            preexec_fn=pipes, pass_fds=(3, 4), stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, start_new_session=True)
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._buffer = b""
        self._id = 0
        self.events: list[dict[str, Any]] = []
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target,
                                 flatten=True)["sessionId"]
        for domain in DOMAINS:
            self.call(domain, session=True)
        self.call("Emulation.setDeviceMetricsOverride", session=True, width=width,
                  height=height, deviceScaleFactor=1, mobile=False)

    def call(self, method: str, session: bool = False, **params: Any) -> dict[str, Any]:
        """Send one command and return its result (events are kept in ``events``)."""
        self._id += 1
        msg: dict[str, Any] = {"id": self._id, "method": method, "params": params}
        if session:
            msg["sessionId"] = self.session
        os.write(self._to_browser, json.dumps(msg).encode() + b"\0")
        while True:
            while b"\0" in self._buffer:
                raw, self._buffer = self._buffer.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self._id:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return reply.get("result", {})
                self.events.append(reply)
            chunk = os.read(self._from_browser, 1 << 20)
            if not chunk:
                raise RuntimeError("the browser closed its pipe")
            self._buffer += chunk

    def open(self, url: str) -> None:
        self.call("Page.navigate", session=True, url=url)

    def text(self) -> str:
        """The page's visible text (the viewer's crash screen is HTML)."""
        out = self.call("Runtime.evaluate", session=True, returnByValue=True,
                        expression="document.body ? document.body.innerText : ''")
        return str(out["result"].get("value", ""))

    def screenshot(self) -> bytes:
        return base64.b64decode(self.call("Page.captureScreenshot", session=True,
                                          format="png")["data"])

    def canvas_context(self) -> str:
        """What the page's canvas draws with: ``webgl2`` when the canvas
        already holds a WebGL 2 context (``getContext`` returns the existing
        context of its own type, null for a canvas taken by WebGPU)."""
        out = self.call("Runtime.evaluate", session=True, returnByValue=True, expression=(
            "(() => { const c = document.querySelector('canvas'); if (!c) return 'none';"
            " return c.getContext('webgl2') ? 'webgl2' : 'other'; })()"))
        return str(out["result"].get("value", ""))

    def console(self) -> list[str]:
        """Browser log entries and uncaught exceptions so far."""
        out = []
        for e in self.events:
            p = e.get("params", {})
            if e.get("method") == "Runtime.consoleAPICalled":
                out.append(" ".join(str(a.get("value", "")) for a in p.get("args", [])))
            elif e.get("method") == "Runtime.exceptionThrown":
                out.append(json.dumps(p.get("exceptionDetails", {})))
            elif e.get("method") == "Log.entryAdded":
                out.append(p.get("entry", {}).get("text", ""))
        return out

    def close(self) -> None:
        _end(self.proc)
        for fd in (self._to_browser, self._from_browser):
            os.close(fd)
        shutil.rmtree(self.profile, ignore_errors=True)


class RerunWeb:
    """``rerun --serve-web FILE.rrd``: the web viewer over HTTP, the recording
    over gRPC; :attr:`url` opens the one on the other with WebGL."""

    def __init__(self, rrd: Path) -> None:
        self.web_port, self.grpc_port = free_port(), free_port()
        # its own session: the ``rerun`` script starts the real binary as a child
        self.proc = subprocess.Popen(
            ["rerun", "--serve-web", "--web-viewer-port", str(self.web_port), "--port",
             str(self.grpc_port), str(rrd)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        wait_for_port(self.web_port, self.proc)
        wait_for_port(self.grpc_port, self.proc)
        source = urllib.parse.quote(f"rerun+http://127.0.0.1:{self.grpc_port}/proxy", safe="")
        self.url = f"http://127.0.0.1:{self.web_port}/?url={source}&renderer=webgl"

    def close(self) -> None:
        _end(self.proc)

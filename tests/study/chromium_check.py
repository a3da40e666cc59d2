"""Render an HTML file in headless Chromium over the DevTools protocol (``--remote-debugging-pipe``)
and report broken images, console errors and a screenshot. No third-party driver needed.

The pipe protocol: JSON messages terminated by NUL, written to the browser's fd 3 and read
from its fd 4.
"""

import base64
import json
import os
import pathlib
import shutil
import subprocess
import tempfile
import time

CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--remote-debugging-pipe")


def find_chromium():
    """Path of a Chromium executable, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


class _Pipe:
    def __init__(self, executable, profile):
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        # The browser expects its ends of the pipes on fds 3 (read) and 4 (write). Copy them
        # out of the way first (either may already be 3 or 4), and keep 3 and 4 open through
        # subprocess's close_fds step, which runs after preexec_fn.
        def _dup():
            read_end, write_end = os.dup(to_browser_r), os.dup(from_browser_w)
            os.dup2(read_end, 3)
            os.dup2(write_end, 4)
        self.proc = subprocess.Popen(
            [executable, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            pass_fds=(3, 4), preexec_fn=_dup)
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._buffer = b""
        self._next_id = 0
        self.events = []

    def send(self, method, params=None, session=None, timeout_s=30.0):
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            reply = self._read()
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)
        raise TimeoutError(f"{method}: no reply within {timeout_s} s")

    def _read(self):
        while b"\0" not in self._buffer:
            chunk = os.read(self._from_browser, 1 << 20)
            if not chunk:
                raise RuntimeError("chromium closed the DevTools pipe")
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    def close(self):
        self.proc.kill()
        self.proc.wait(timeout=10)
        os.close(self._to_browser)
        os.close(self._from_browser)


def render(html_path, screenshot_path, executable=None, settle_s=1.0):
    """Load *html_path*, wait for it, and collect what a reviewer would see.

    Returns
    -------
    dict
        ``{"images": int, "broken_images": [src...], "console_errors": [text...],
        "screenshot": path}``.
    """
    executable = executable or find_chromium()
    profile = tempfile.mkdtemp(prefix="eme-chromium-")
    pipe = _Pipe(executable, profile)
    try:
        target = pipe.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = pipe.send("Target.attachToTarget", {"targetId": target,
                                                      "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log"):
            pipe.send(f"{domain}.enable", session=session)
        pipe.send("Page.navigate", {"url": pathlib.Path(html_path).resolve().as_uri()},
                  session=session)
        state = ""
        deadline = time.monotonic() + 60
        while state != "complete" and time.monotonic() < deadline:
            state = pipe.send("Runtime.evaluate", {"expression": "document.readyState",
                                                   "returnByValue": True},
                              session=session)["result"]["value"]
            time.sleep(0.1)
        time.sleep(settle_s)
        probe = ("JSON.stringify({n: document.images.length, broken: Array.from(document.images)"
                 ".filter(i => !i.complete || i.naturalWidth === 0).map(i => i.src.slice(0, 60))})")
        images = json.loads(pipe.send("Runtime.evaluate", {"expression": probe,
                                                          "returnByValue": True},
                                      session=session)["result"]["value"])
        shot = pipe.send("Page.captureScreenshot", {"format": "png",
                                                   "captureBeyondViewport": True},
                         session=session)
        pathlib.Path(screenshot_path).write_bytes(base64.b64decode(shot["data"]))
        errors = [_event_text(e) for e in pipe.events if _is_error(e)]
        return {"images": images["n"], "broken_images": images["broken"],
                "console_errors": errors, "screenshot": str(screenshot_path)}
    finally:
        pipe.close()
        shutil.rmtree(profile, ignore_errors=True)


def _is_error(event):
    method, params = event.get("method"), event.get("params", {})
    if method == "Runtime.exceptionThrown":
        return True
    if method == "Runtime.consoleAPICalled":
        return params.get("type") in ("error", "assert")
    if method == "Log.entryAdded":
        return params.get("entry", {}).get("level") == "error"
    return False


def _event_text(event):
    return json.dumps(event.get("params", {}))[:300]

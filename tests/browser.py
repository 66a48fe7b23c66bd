"""Open a page in headless Chromium through the DevTools protocol (websockets, already a test dependency):
load it, wait for its videos, read what the page shows, collect console errors, take a screenshot.

Only the standard library, ``websockets`` and a ``chromium`` binary (Debian's package; ``.ci/run`` installs it
when missing) are needed: no Playwright or Selenium download.
"""

from __future__ import annotations

import base64
import itertools
import json
import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "chrome")

#: run in the page once it has loaded: waits (up to 20 s) for every video to have data, then reports
_PROBE = """
(async () => {
  const videos = [...document.querySelectorAll('video')];
  const t0 = Date.now();
  while (videos.some(v => v.readyState < 2) && Date.now() - t0 < 20000) {
    await new Promise(r => setTimeout(r, 100));
  }
  const sectionOf = el => { const s = el.closest('section'); return s ? s.dataset.report : null; };
  return JSON.stringify({
    images: [...document.images].map(i => ({src: i.getAttribute('src'), naturalWidth: i.naturalWidth})),
    videos: videos.map(v => ({src: v.getAttribute('src'), readyState: v.readyState, duration: v.duration,
                              error: v.error ? v.error.code : null})),
    metrics: [...document.querySelectorAll('td.metric')].map(td => ({
      key: td.dataset.key, value: td.dataset.value, text: td.textContent,
      report: td.dataset.report || sectionOf(td), overview: !!td.closest('table.overview')})),
    title: document.title,
  });
})()
"""


def find_browser() -> str | None:
    for name in BROWSERS:
        if path := shutil.which(name):
            return path
    return None


@dataclass
class PageView:
    """What the page showed: ``images`` (src, naturalWidth), ``videos`` (src, readyState, duration, error),
    ``metrics`` (key, value (JSON text), text, report), console ``errors``, and the ``screenshot`` path."""

    images: list[dict]
    videos: list[dict]
    metrics: list[dict]
    errors: list[str]
    title: str
    screenshot: Path


class _CDP:
    def __init__(self, ws) -> None:
        self.ws, self.ids, self.events = ws, itertools.count(1), []

    def call(self, method: str, session: str | None = None, timeout: float = 60.0, **params):
        i = next(self.ids)
        msg = {"id": i, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        self.ws.send(json.dumps(msg))
        end = time.time() + timeout
        while time.time() < end:
            m = json.loads(self.ws.recv(timeout=max(end - time.time(), 0.01)))
            if m.get("id") == i:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)
        raise TimeoutError(method)

    def wait_event(self, name: str, timeout: float = 60.0) -> dict:
        end = time.time() + timeout
        for k, m in enumerate(self.events):
            if m.get("method") == name:
                return self.events.pop(k)
        while time.time() < end:
            m = json.loads(self.ws.recv(timeout=max(end - time.time(), 0.01)))
            if m.get("method") == name:
                return m
            self.events.append(m)
        raise TimeoutError(name)


def view(page: Path, screenshot: Path, browser: str, size: tuple[int, int] = (1280, 900)) -> PageView:
    """Load ``page`` (a local .html file) in headless ``browser`` and report what it shows."""
    from websockets.sync.client import connect

    profile = Path(tempfile.mkdtemp(prefix="lfdkit-chromium-"))
    args = [browser, "--headless=new", "--no-sandbox", "--disable-gpu", "--mute-audio", "--no-first-run",
            "--disable-background-networking", "--autoplay-policy=no-user-gesture-required",
            f"--user-data-dir={profile}", "--remote-debugging-port=0", f"--window-size={size[0]},{size[1]}",
            "about:blank"]  # fmt: skip
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env={**os.environ})
    try:
        port_file = profile / "DevToolsActivePort"
        end = time.time() + 30
        while not (port_file.exists() and len(port_file.read_text().splitlines()) >= 2):
            if proc.poll() is not None or time.time() > end:
                raise RuntimeError(f"{browser} did not start (exit {proc.poll()})")
            time.sleep(0.1)
        port, path = port_file.read_text().splitlines()[:2]
        with connect(f"ws://127.0.0.1:{port}{path}", max_size=2**26) as ws:
            cdp = _CDP(ws)
            target = cdp.call("Target.createTarget", url="about:blank")["targetId"]
            sid = cdp.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
            for domain in ("Page", "Runtime", "Log"):
                cdp.call(f"{domain}.enable", sid)
            cdp.call("Page.navigate", sid, url=page.resolve().as_uri())
            cdp.wait_event("Page.loadEventFired")
            res = cdp.call("Runtime.evaluate", sid, expression=_PROBE, awaitPromise=True, returnByValue=True)
            data = json.loads(res["result"]["value"])
            shot = cdp.call("Page.captureScreenshot", sid, format="png")
            screenshot.write_bytes(base64.b64decode(shot["data"]))
            errors = []
            for m in cdp.events:
                p = m.get("params", {})
                if m.get("method") == "Runtime.exceptionThrown":
                    errors.append(json.dumps(p.get("exceptionDetails", {}))[:500])
                elif m.get("method") == "Runtime.consoleAPICalled" and p.get("type") == "error":
                    errors.append(json.dumps(p.get("args", []))[:500])
                elif m.get("method") == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                    errors.append(f"{p['entry'].get('text')} ({p['entry'].get('url')})")
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
        shutil.rmtree(profile, ignore_errors=True)
    return PageView(data["images"], data["videos"], data["metrics"], errors, data["title"], screenshot)

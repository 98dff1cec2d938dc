"""Headless Chromium helpers for tests: load a page, return what its script reported."""

from __future__ import annotations

import contextlib
import functools
import http.server
import json
import re
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--autoplay-policy=no-user-gesture-required", "--enable-logging=stderr", "--v=0",
]  # fmt: skip

# Injected first in every page: collect console errors and uncaught exceptions.
PROBE = """<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message || e.type) + ' ' + (e.target && e.target.src || '')), true);
const __ce = console.error; console.error = (...a) => { window.__errors.push(a.join(' ')); __ce(...a); };
function __report(obj) {
  obj.errors = window.__errors;
  const pre = document.createElement('pre'); pre.id = '__report';
  pre.textContent = JSON.stringify(obj); document.body.appendChild(pre);
}
</script>"""


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        raise RuntimeError(
            "chromium is not installed: `apt-get install chromium` (make test does it)"
        )
    return exe


@contextlib.contextmanager
def serve(folder: Path) -> Iterator[str]:
    """Serve ``folder`` on a loopback port for the duration of the block; yields the base URL."""
    handler = functools.partial(_QuietHandler, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        return None


def run_page(page: Path, budget_ms: int = 30000) -> tuple[dict, str]:
    """Open ``page`` (served over loopback HTTP) headless; returns what it passed to __report() and the log."""
    with tempfile.TemporaryDirectory() as profile, serve(page.parent) as base:
        out = subprocess.run(
            [chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
             f"--virtual-time-budget={budget_ms}", "--dump-dom", base + page.name],
            capture_output=True, text=True, timeout=120, check=False,
        )  # fmt: skip
    m = re.search(r'<pre id="__report">(.*?)</pre>', out.stdout, re.S)
    if not m:
        raise AssertionError(f"the page reported nothing; chromium said:\n{out.stderr[-3000:]}")
    text = (
        m.group(1)
        .replace("&quot;", '"')
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&")
    )
    return json.loads(text), out.stderr


def console_errors(log: str) -> list[str]:
    """Console messages at error level in Chromium's stderr log."""
    return [
        line
        for line in log.splitlines()
        if "CONSOLE" in line and ("Uncaught" in line or "rror" in line)
    ]


def video_page(folder: Path, video_name: str) -> Path:
    """A page that loads a video, draws a decoded frame to a canvas and reports.

    ``loadeddata`` can fire before the decoder has presented a frame to the compositor
    (headless Chromium then draws a black canvas), so the page reads pixels up to 40
    times, 50 ms apart, and reports the first non-black frame (or the last one read,
    with the number of tries).
    """
    page = folder / "video.html"
    page.write_text(
        "<!doctype html><html><head><meta charset='utf-8'><title>video</title>"
        + PROBE
        + "</head><body>"
        f"<video id='v' src='{video_name}' muted playsinline preload='auto'></video>"
        "<script>const v = document.getElementById('v');"
        "function brightness() {"
        " const c = document.createElement('canvas'); c.width = v.videoWidth; c.height = v.videoHeight;"
        " const g = c.getContext('2d'); g.drawImage(v, 0, 0);"
        " const d = g.getImageData(0, 0, c.width, c.height).data; let s = 0;"
        " for (let i = 0; i < d.length; i += 4) s += d[i] + d[i + 1] + d[i + 2];"
        " return s / (d.length / 4) / 3; }"
        "function read(tries) {"
        " const b = brightness();"
        " if (b > 0 || tries >= 40) {"
        "  __report({duration: v.duration, width: v.videoWidth, height: v.videoHeight,"
        "  ready: v.readyState, brightness: b, tries: tries}); return; }"
        " setTimeout(() => read(tries + 1), 50); }"
        "v.addEventListener('loadeddata', () => read(1), {once: true});"
        "v.addEventListener('error', () => __report({error: v.error ? v.error.code : -1}));"
        "</script></body></html>"
    )
    return page

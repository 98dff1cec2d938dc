"""The live viewer at 1920x1080, one panel and a two-panel grid: its display path, old
against new, and render + display end to end against real time (30 fps).

Frames are ``benchmarks.render``'s: one physics episode, drawn as ``robotsim view``
draws them (a grid: two panels composed, as ``--compare`` does). For each case:

* ``display``: pre-drawn frames (60 distinct, cycled) put in the window, with each
  stage timed: ``convert`` (the frame to a pygame surface), ``blit``, ``flip`` and
  ``events``. ``old`` is the viewer before issue 29 (``surfarray.make_surface`` of a
  channel-reversed, axes-swapped copy, under SDL's default framebuffer: on X11 an OpenGL
  texture a frame); ``new`` is what :class:`robotsim.viewer.Viewer` does (a surface on the
  frame's own pixels, ``pygame.image.frombuffer(..., "BGR")``, under X11's shared-memory
  framebuffer). The two mixed rows split the gain between the two changes.
* ``end to end``: render (and compose) each frame and show it, as fast as it goes
  (``old``: the old display path; ``new``: ``Viewer.show`` asked for far more than it
  reaches, so it never sleeps): frames/s and that as a share of real time; then
  ``Viewer.show`` paced at 1x (30 fps) for a few seconds: the rate the window reaches.

Ratios are of runs in the same process. It needs a display; on a server:
``xvfb-run -s "-screen 0 1920x1080x24" python -m benchmarks.viewer``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from benchmarks.render import drawer, snapshots
from robotsim.viewer import NoDisplayError, Viewer, ViewerLagWarning, _pygame

W, H = 1920, 1080
REAL_TIME = 30.0  # frames/s: one frame per control period of a physics video
CASES = {"single": 1, "grid 2": 2}
STAGES = ("convert", "blit", "flip", "events")
HINT = "SDL_FRAMEBUFFER_ACCELERATION"


@contextmanager
def framebuffer(value: str | None) -> Iterator[None]:
    """SDL's framebuffer hint for the windows made inside (``None``: SDL's default)."""
    old = os.environ.get(HINT)
    if value is None:
        os.environ.pop(HINT, None)
    else:
        os.environ[HINT] = value
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(HINT, None)
        else:
            os.environ[HINT] = old


RETRIES: list[str] = []  # the times SDL fell back to an invisible driver and was retried


def init(pg: Any) -> None:
    """``pygame.display.init()``; again (3 tries) when SDL falls back to its invisible
    driver with the X server there (seen now and then after many inits in one process)."""
    for attempt in range(3):
        pg.display.init()
        if pg.display.get_driver() not in ("dummy", "offscreen") or attempt == 2:
            return
        RETRIES.append(pg.display.get_driver())
        pg.display.quit()
        time.sleep(0.5)


def viewer(*args: Any, **kwargs: Any) -> Viewer:
    """A :class:`Viewer`, tried again as :func:`init` does."""
    for attempt in range(3):
        try:
            return Viewer(*args, **kwargs)
        except NoDisplayError:
            if attempt == 2 or not os.environ.get("DISPLAY"):
                raise
            RETRIES.append("viewer")
            time.sleep(0.5)
    raise AssertionError("unreachable")


def convert_old(pg: Any, bgr: np.ndarray) -> Any:
    """The viewer before issue 29: a swapped, channel-reversed copy made a surface."""
    return pg.surfarray.make_surface(np.ascontiguousarray(bgr[:, :, ::-1].swapaxes(0, 1)))


def convert_new(pg: Any, bgr: np.ndarray) -> Any:
    """A surface on the frame's own pixels (no copy)."""
    return pg.image.frombuffer(bgr, (bgr.shape[1], bgr.shape[0]), "BGR")


CONVERT = {"old": convert_old, "new": convert_new}


def staged(pg: Any, screen: Any, frames: Iterator[np.ndarray], n: int,
           convert: Callable[[Any, np.ndarray], Any]) -> dict[str, float]:  # fmt: skip
    """Frames/s of ``n`` frames through convert, blit, flip and events, and each stage's ms."""
    spent = dict.fromkeys(STAGES, 0.0)
    t_all = time.perf_counter()
    for _ in range(n):
        bgr = next(frames)
        t0 = time.perf_counter()
        surface = convert(pg, bgr)
        t1 = time.perf_counter()
        screen.blit(surface, (0, 0))
        t2 = time.perf_counter()
        pg.display.flip()
        t3 = time.perf_counter()
        pg.event.get()
        t4 = time.perf_counter()
        for k, dt in zip(STAGES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
            spent[k] += dt
    total = time.perf_counter() - t_all
    return {"fps": n / total, **{k: v / n * 1e3 for k, v in spent.items()}}


def cycle(frames: list[np.ndarray]) -> Iterator[np.ndarray]:
    while True:
        yield from frames


def display(pg: Any, drawn: list[np.ndarray], n: int) -> dict[str, dict[str, float]]:
    """The display path alone: both conversions under both framebuffers."""
    res: dict[str, dict[str, float]] = {}
    for fb_name, hint in (("default", None), ("x11 shm", "0")):
        with framebuffer(hint):
            init(pg)
            screen = pg.display.set_mode((W, H))
            for conv in ("old", "new"):
                staged(pg, screen, cycle(drawn), 10, CONVERT[conv])  # warm up
                res[f"{conv} conversion, {fb_name} framebuffer"] = staged(
                    pg, screen, cycle(drawn), n, CONVERT[conv])  # fmt: skip
            pg.display.quit()
    return res


def end_to_end(pg: Any, draw: Callable[[Any], np.ndarray], frames: list[Any],
               paced_s: float) -> dict[str, float]:  # fmt: skip
    """Render and show every frame: the old path, then Viewer.show unpaced and paced."""
    n = len(frames)
    with framebuffer(None):  # the old viewer left SDL its default
        init(pg)
        screen = pg.display.set_mode((W, H))
        old = staged(pg, screen, (draw(f) for f in frames), n, convert_old)["fps"]
        pg.display.quit()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ViewerLagWarning)  # asked 64x: it warns, rightly
        with viewer(W, H, fps=REAL_TIME, speed=64.0, title="benchmarks.viewer") as v:
            t0 = time.perf_counter()
            for f in frames:
                v.show(draw(f))
            new = n / (time.perf_counter() - t0)
    with viewer(W, H, fps=REAL_TIME, title="benchmarks.viewer") as v:
        want = round(paced_s * REAL_TIME)
        t0 = time.perf_counter()
        for i in range(want):
            v.show(draw(frames[i % n]))
        paced = want / (time.perf_counter() - t0)
        warned = v.warned
    return {"old": old, "new": new, "paced": paced, "warned": float(warned)}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=150, help="frames per measurement")
    parser.add_argument("--paced", type=float, default=3.0, help="seconds of paced playback")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    pg = _pygame()
    with Viewer(64, 64):  # fails here, in one line, without a display
        driver = pg.display.get_driver()
    frames = snapshots(args.frames)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    res: dict[str, Any] = {"driver": driver, "cores": os.cpu_count(), "load": load, "cases": {}}
    for case, panels in CASES.items():
        draw = drawer(W, H, panels)
        drawn = [draw(f) for f in frames[:: max(1, len(frames) // 60)][:60]]
        res["cases"][case] = {
            "display": display(pg, drawn, args.frames),
            "end_to_end": end_to_end(pg, draw, frames, args.paced),
        }
    res["retries"] = len(RETRIES)
    if args.json:
        print(json.dumps(res))
        return res
    print(f"live viewer at {W}x{H}, SDL video driver {driver!r}, {res['cores']} cores, "
          f"load average {load:.1f} at the start")  # fmt: skip
    print(f"\n{'display path':44s} {'frames/s':>8s} " + " ".join(f"{s:>7s}" for s in STAGES) + "  ms/frame")
    for case, r in res["cases"].items():
        for name, d in r["display"].items():
            print(f"{case + ': ' + name:44s} {d['fps']:8.0f} " + " ".join(f"{d[s]:7.2f}" for s in STAGES))
        base = r["display"]["old conversion, default framebuffer"]["fps"]
        new = r["display"]["new conversion, x11 shm framebuffer"]["fps"]
        print(f"{case + ': new/old':44s} {new / base:7.1f}x")
    print(f"\n{'end to end (render + display)':30s} {'old':>6s} {'new':>6s} {'new/old':>8s}"
          f" {'real time old':>14s} {'new':>6s}   paced 1x: reached")  # fmt: skip
    for case, r in res["cases"].items():
        e = r["end_to_end"]
        warned = ", warned" if e["warned"] else ""
        print(f"{case:30s} {e['old']:6.1f} {e['new']:6.1f} {e['new'] / e['old']:7.1f}x"
              f" {e['old'] / REAL_TIME:13.2f}x {e['new'] / REAL_TIME:5.2f}x"
              f"   {e['paced']:.1f} fps = {e['paced'] / REAL_TIME:.2f} of real time{warned}")  # fmt: skip
    if RETRIES:
        print(f"note: SDL fell back to its invisible driver {len(RETRIES)} time(s) and was retried")
    print(f"target: >= {REAL_TIME:g} frames/s end to end (1.00 of real time), single and grid 2")
    return res


if __name__ == "__main__":
    main()

"""The documentation site: every public object documented, every cross-reference resolved,
the guide and results pages built with their figures, the reference's examples run."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def undocumented() -> list[str]:
    """Public modules, classes, functions, methods and properties without a docstring."""
    missing = []
    for pkg in ("robotsim", "controllers", "scenarios"):
        top = importlib.import_module(pkg)
        names = [pkg] + [n for _, n, _ in pkgutil.walk_packages(top.__path__, f"{pkg}.")]
        for name in names:
            mod = importlib.import_module(name)
            if not (mod.__doc__ or "").strip():
                missing.append(name)
            for attr, obj in vars(mod).items():
                if attr.startswith("_") or getattr(obj, "__module__", None) != name:
                    continue
                if not (inspect.isclass(obj) or inspect.isfunction(obj) or hasattr(obj, "py_func")):
                    continue
                if not (obj.__doc__ or "").strip():
                    missing.append(f"{name}.{attr}")
                if inspect.isclass(obj):
                    for member, value in vars(obj).items():
                        func = value.fget if isinstance(value, property) else value
                        if member.startswith("_") or not inspect.isfunction(func):
                            continue
                        if not (func.__doc__ or "").strip():
                            missing.append(f"{name}.{attr}.{member}")
    return missing


def test_every_public_object_has_a_docstring() -> None:
    assert undocumented() == []


def test_api_reference_builds_with_every_cross_reference_resolved(tmp_path: Path) -> None:
    pytest.importorskip("sphinx")  # in the dev extra, so CI has it
    out = subprocess.run(
        [sys.executable, "-m", "sphinx", "-b", "html", "-n", "-W", "--keep-going", "-q",
         "-d", str(tmp_path / "doctrees"), str(ROOT / "docs"), str(tmp_path / "html")],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-4000:]
    html = (tmp_path / "html" / "brain.html").read_text()
    assert "save_tables" in html and "MonteCarloPlanner" in html
    assert "robotsim check" in (tmp_path / "html" / "cli.html").read_text()
    # the guide and results pages (Markdown), their figures copied from media/
    for page in (ROOT / "docs").glob("*.md"):
        assert (tmp_path / "html" / f"{page.stem}.html").exists(), page.name
    figures = set(re.findall(r"\]\(\.\./media/([\w.-]+\.png)\)",
                             "".join(p.read_text() for p in (ROOT / "docs").glob("*.md"))))  # fmt: skip
    assert len(figures) >= 14
    for name in figures:
        assert (tmp_path / "html" / "_images" / name).exists(), name
    videos = (tmp_path / "html" / "videos.html").read_text()
    assert 'src="_images/escape_frame.png"' in videos
    index = (tmp_path / "html" / "index.html").read_text()
    assert "User guide" in index and "Results" in index and "API reference" in index


def test_reference_examples_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text = (ROOT / "docs" / "quickstart.rst").read_text()
    blocks = re.findall(r"\.\. code-block:: python\n\n((?:   .*\n|\n)+)", text)
    assert len(blocks) >= 3
    monkeypatch.chdir(tmp_path)
    for block in blocks:
        code = "\n".join(line[3:] for line in block.splitlines())
        exec(compile(code, "docs/quickstart.rst", "exec"), {})
    assert (tmp_path / "tables.npz").exists()

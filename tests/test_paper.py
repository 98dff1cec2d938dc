"""The paper reproduction: quick run end to end, report in a browser, resume, Ray, bad input."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from robotsim.config import ConfigError
from scenarios.paper.experiments import load_experiment
from scenarios.paper.reproduce import reproduce
from scenarios.runs.store import RunStore
from tests.browser import PROBE, console_errors, run_page


def tiny_configs(folder: Path, episodes: int = 150, reversal: int = 60, seeds: int = 2) -> Path:
    """The shipped experiment configs with a tiny 'quick' scale."""
    folder.mkdir(parents=True, exist_ok=True)
    for stem in ("fig3", "fig4", "fig5", "fig6", "fig7", "fig8"):
        text = (resources.files("scenarios") / "paper" / f"{stem}.toml").read_text()
        data = tomllib.loads(text)
        lines = [
            ln
            for ln in text.splitlines()
            if not ln.startswith(("quick_episodes", "quick_seeds", "quick_reversal_episodes"))
        ]
        head = [
            f"quick_episodes = {episodes}",
            f"quick_seeds = {seeds}",
            f"quick_reversal_episodes = {reversal}",
        ]
        i = next(k for k, ln in enumerate(lines) if ln.startswith("[[arms]]"))
        (folder / f"{stem}.toml").write_text("\n".join(lines[:i] + head + lines[i:]) + "\n")
        assert data["name"] == stem
    return folder


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("paper")
    reproduce(out, quick=True, progress=False)
    return out


def test_quick_reproduction_writes_everything(quick_report: Path) -> None:
    out = quick_report
    for name in ("fig3", "fig4", "fig5", "fig6", "fig7", "fig8"):
        assert (out / f"{name}.png").stat().st_size > 5000
        assert (out / f"{name}.csv").exists()
    assert (out / "table1.csv").exists() and (out / "escape.mp4").exists()
    verdicts = json.loads((out / "verdicts.json").read_text())
    assert set(verdicts) == {"fig3", "fig4", "fig5", "fig6", "table1", "fig7", "fig8"}
    for v in verdicts.values():
        assert isinstance(v["holds"], bool) and v["checks"]
        assert all(c["numbers"] for c in v["checks"])  # every verdict shows its numbers
    rows = (out / "table1.csv").read_text().splitlines()
    assert rows[0].startswith("e,paper,ours,ci_low,ci_high") and len(rows) == 7


def test_quick_report_says_what_it_is(quick_report: Path) -> None:
    html = (quick_report / "report.html").read_text()
    assert "Quick smoke run." in html and "not</b> expected to match" in html
    facts = html[html.index("<table class='facts'>") :].split("</table>")[0]
    for label in ("scale", "date", "version", "wall time (s)"):
        assert f"<th>{label}</th>" in facts, label
    assert "runs per arm x" in facts
    assert "(out/runs)" not in html and str(quick_report / "runs") in html
    # quick runs are no longer than the zoom: one panel, not a repeated one
    from PIL import Image

    wide = Image.open(quick_report / "fig4.png").size
    assert wide[0] < 1.2 * wide[1] * 5.0 / 3.2, wide


def test_terminal_verdicts_wrap_and_are_never_cut(
    quick_report: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from scenarios.commands import print_verdicts

    outcomes = json.loads((quick_report / "outcomes.json").read_text())["outcomes"]

    class Stored:
        def __init__(self, d: dict) -> None:  # type: ignore[type-arg]
            self.title, self.holds = d["title"], all(c["holds"] for c in d["checks"])
            self.checks = [type("C", (), c) for c in d["checks"]]

    monkeypatch.setenv("COLUMNS", "70")
    print_verdicts([Stored(d) for d in outcomes], quick_report)
    text = capsys.readouterr().out
    assert text.startswith("QUICK SMOKE RUN")
    assert max(len(line) for line in text.splitlines()) <= 70
    flat = " ".join(text.split())
    for d in outcomes:
        for c in d["checks"]:
            assert " ".join(c["claim"].split()) in flat  # whole, only wrapped


def test_report_opens_in_chromium(quick_report: Path) -> None:
    out = quick_report
    page = out / "check.html"
    html = (out / "report.html").read_text()
    probe = PROBE + (
        "<script>window.addEventListener('load', () => {"
        " const imgs = [...document.images].map(i => ({src: i.getAttribute('src'), ok: i.complete && i.naturalWidth > 0}));"
        " const v = document.querySelector('video');"
        " const finish = (extra) => __report(Object.assign({imgs: imgs}, extra));"
        " if (!v) { finish({video: null}); return; }"
        " if (v.readyState >= 2) finish({video: {duration: v.duration, width: v.videoWidth}});"
        " else { v.addEventListener('loadeddata', () => finish({video: {duration: v.duration, width: v.videoWidth}}));"
        "        v.addEventListener('error', () => finish({video: {error: v.error && v.error.code}})); }"
        "});</script>"
    )
    page.write_text(html.replace("</head>", probe + "</head>", 1))
    report, log = run_page(page)
    assert report["imgs"] and all(i["ok"] for i in report["imgs"]), report["imgs"]
    assert len(report["imgs"]) >= 6
    assert report["video"]["duration"] > 0 and report["video"]["width"] > 0
    assert report["errors"] == [] and console_errors(log) == []


def test_same_seeds_same_numbers(tmp_path: Path) -> None:
    cfgs = tiny_configs(tmp_path / "cfg")
    a, b = tmp_path / "a", tmp_path / "b"
    reproduce(a, quick=True, only="fig4", progress=False, video=False, config_dir=cfgs)
    reproduce(b, quick=True, only="fig4", progress=False, video=False, config_dir=cfgs)
    assert (a / "fig4.csv").read_bytes() == (b / "fig4.csv").read_bytes()


def test_ray_backend_gives_identical_results(tmp_path: Path) -> None:
    cfgs = tiny_configs(tmp_path / "cfg", episodes=80, reversal=30)
    local, ray_out = tmp_path / "local", tmp_path / "ray"
    reproduce(local, quick=True, only="fig5,fig8", progress=False, video=False, config_dir=cfgs)
    reproduce(
        ray_out,
        quick=True,
        only="fig5,fig8",
        backend="ray",
        workers=2,
        progress=False,
        video=False,
        config_dir=cfgs,
    )
    files = sorted(p.name for p in (local / "runs").glob("*.npz"))
    assert files and files == sorted(p.name for p in (ray_out / "runs").glob("*.npz"))
    for name in files:
        with np.load(local / "runs" / name) as x, np.load(ray_out / "runs" / name) as y:
            for k in x.files:
                if k != "seconds":
                    assert np.array_equal(x[k], y[k]), (name, k)
    assert (local / "fig8.csv").read_bytes() == (ray_out / "fig8.csv").read_bytes()


def test_killed_reproduction_resumes_with_finished_runs(tmp_path: Path) -> None:
    cfgs = tiny_configs(tmp_path / "cfg", episodes=400, reversal=200, seeds=3)
    out = tmp_path / "out"
    code = (
        "import sys; from pathlib import Path; from scenarios.paper.reproduce import reproduce; "
        f"reproduce(Path({str(out)!r}), quick=True, only='fig5,fig6,fig8', progress=False, video=False, "
        f"workers=1, config_dir=Path({str(cfgs)!r}))"
    )
    proc = subprocess.Popen([sys.executable, "-c", code])
    runs = out / "runs"

    def results() -> list[Path]:  # final names only: the killed writer's hidden .partial stays
        return [p for p in runs.glob("*.npz") if not p.name.startswith(".")]

    deadline = time.time() + 120
    # (wait for two finished runs: pathlib's glob also matches a hidden partial file, so
    # counting its matches could stop the run after one under load)
    while time.time() < deadline and len(results() if runs.exists() else []) < 2:
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)
    proc.wait()

    finished = sorted(p.name for p in results())
    assert len(finished) >= 2
    for p in results():  # no half-written result under a final name
        with np.load(p) as z:
            assert "steps" in z.files
    store = RunStore(out)
    before = {p.name: p.stat().st_mtime_ns for p in results()}
    reproduce(
        out,
        quick=True,
        only="fig5,fig6,fig8",
        progress=False,
        video=False,
        workers=1,
        config_dir=cfgs,
    )
    after = {p.name: p.stat().st_mtime_ns for p in results()}
    assert all(after[n] == before[n] for n in before)  # finished runs were reused, not recomputed
    assert len(after) > len(before)
    assert not list(runs.glob(".*.partial*"))
    del store


def test_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="unknown experiment 'fig9'"):
        reproduce(tmp_path / "x", only="fig4,fig9", progress=False)
    cfgs = tiny_configs(tmp_path / "cfg", episodes=60, reversal=20)
    out = tmp_path / "out"
    reproduce(out, quick=True, only="fig4", progress=False, video=False, config_dir=cfgs)
    other = tmp_path / "cfg2"
    shutil.copytree(cfgs, other)
    text = (
        (other / "fig4.toml")
        .read_text()
        .replace('kind = "comparison"', 'kind = "comparison"\nmax_steps = 150')
    )
    (other / "fig4.toml").write_text(text)
    with pytest.raises(ConfigError, match="holds results of another configuration of fig4"):
        reproduce(out, quick=True, only="fig4", progress=False, video=False, config_dir=other)
    (other / "fig5.toml").write_text((other / "fig5.toml").read_text() + "\ncolour = 'red'\n")
    with pytest.raises(ConfigError, match="unknown key 'colour'"):
        load_experiment("fig5", other)


def test_a_failing_run_is_reported_and_the_others_kept(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import scenarios.runs.backends as R
    from scenarios.runs.spec import RunSpec
    from scenarios.runs.store import RunStore

    cfg = load_experiment("fig4").scaled(True)
    from scenarios.paper.experiments import experiment_specs

    specs = experiment_specs(cfg)[:3]
    real = R.execute

    def flaky(spec: RunSpec, initial: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
        if spec.key == specs[1].key:
            raise RuntimeError("boom")
        return real(spec, initial)

    monkeypatch.setattr(R, "execute", flaky)
    store = RunStore(tmp_path)
    report = R.run_all(specs, store, workers=1, progress=False)
    assert list(report.failed) == [specs[1].key] and "boom" in report.failed[specs[1].key]
    assert store.has(specs[0]) and store.has(specs[2]) and not store.has(specs[1])


def test_paper_with_failed_runs_exits_1_with_the_count_and_keeps_the_others(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import scenarios.runs.backends as R
    from scenarios.cli import main
    from scenarios.runs.spec import RunSpec

    real, bad = R.execute, set()

    def flaky(spec: RunSpec, initial: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
        if spec.seed == 1 and not bad - {spec.key}:  # one run fails
            bad.add(spec.key)
            raise RuntimeError("boom")
        return real(spec, initial)

    monkeypatch.setattr(R, "execute", flaky)
    out = tmp_path / "p"
    code = main(["paper", "--quick", "--only", "fig4", "--workers", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1, err
    assert f"robotsim: error: 1 of 6 runs failed (the last: RuntimeError: boom); the 5 others are stored in {out}" in err
    assert len(list((out / "runs").glob("*.npz"))) == 5 and (out / "report.html").exists()
    monkeypatch.setattr(R, "execute", real)
    assert main(["paper", "--quick", "--only", "fig4", "--workers", "1", "--out", str(out)]) == 0
    assert len(list((out / "runs").glob("*.npz"))) == 6


def test_a_study_beside_a_reproduction_joins_its_report(quick_report: Path, tmp_path: Path) -> None:
    from scenarios.paper.reproduce import refresh_report
    from scenarios.studies.run import run_robustness

    cfg = tmp_path / "robust.toml"
    cfg.write_text(
        'name = "tiny"\nquestion = "Does it hold?"\nepisodes = 12\nseeds = 2\n[world]\nmax_steps = 30\n'
        '[[arms]]\nname = "model-free"\nsystems = ["mf"]\n[[arms]]\nname = "all three"\n'
        'systems = ["pav", "mf", "mb"]\n[noise.levels]\nslip = [0.4]\nlatency_s = [0.0667]\n'
        '[[compare]]\na = "all three"\nb = "model-free"\n'
        "[transfer]\nstarts = 8\npopulation = 4\ngenerations = 2\nepisodes = 2\nsteps = 15\n"
    )
    out = quick_report / "robustness"
    outcomes = run_robustness(out, quick=True, progress=False, config=cfg)
    assert [o.name for o in outcomes] == ["study", "transfer"]
    assert all(c.numbers for o in outcomes for c in o.checks)
    assert len(list((out / "runs").glob("*.npz"))) == 3 * 2 * 2  # baseline + 2 levels, 2 arms, 2 seeds
    # a smoke-scale report says it is one, in the page and the file a script reads
    assert "tiny (--quick smoke scale)" in (out / "study.md").read_text()
    assert json.loads((out / "study.json").read_text())["name"] == "tiny (--quick smoke scale)"
    html = refresh_report(quick_report).read_text()
    assert "Beyond the paper" in html and "robustness/degradation.png" in html
    assert "Does it hold?" in html and "What the data say" in html and "Transfer of the Pavlovian net" in html
    assert "all three does better than model-free on the mean fear per step" in html


def test_robustness_bad_config(tmp_path: Path) -> None:
    from scenarios.studies.run import run_robustness

    cfg = tmp_path / "r.toml"
    cfg.write_text("episodes = 10\nnoise_level = 3\n")
    with pytest.raises(ConfigError, match="unknown key 'noise_level'"):
        run_robustness(tmp_path / "o", config=cfg, progress=False)

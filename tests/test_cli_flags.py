"""The command line's options that set config fields take their default, range, choices and
help from the config dataclass (declared once), and an out-of-range value names the flag."""

from __future__ import annotations

import argparse
import re
import typing
from pathlib import Path

import pytest

from robotsim.config import field_docs
from scenarios.cli import _subparsers, build_parser, main
from scenarios.flags import ConfigOption, options_of, plain

#: Arguments a command needs besides the option under test (none of them does any work
#: before the config is built).
REQUIRED = {
    "train": ["--out", "{tmp}/out"],
    "arms-race": ["--out", "{tmp}/out"],
    "evolve": ["--out", "{tmp}/out"],
    "video": ["--out", "{tmp}/out.mp4"],
    "view": [],
    "sweep": ["--param", "kappa_modb_pos", "--values", "1", "--out", "{tmp}/out"],
}


def every_option() -> list[tuple[str, argparse.Action, ConfigOption]]:
    found = []
    for name, parser in _subparsers(build_parser()).items():
        found += [(name, action, option) for action, option in options_of(parser)]
    return found


def test_the_commands_that_set_configs_have_config_options() -> None:
    commands = {name for name, _, _ in every_option()}
    assert commands == set(REQUIRED)
    assert len(every_option()) >= 40


@pytest.mark.parametrize(
    ("command", "action", "option"),
    every_option(),
    ids=[f"{c}{o.flag}" for c, _, o in every_option()],
)
def test_an_option_shows_its_fields_default_choices_and_help(
    command: str, action: argparse.Action, option: ConfigOption
) -> None:
    assert action.default is None  # a flag left out leaves --config's value alone
    hint = typing.get_type_hints(option.cls)[option.field]
    if hint is not bool:
        default = option.default
        shown = (
            ",".join(map(str, default)) or "none"
            if isinstance(default, tuple)
            else ("none" if default == "" else str(default))
        )
        assert action.help is not None and action.help.endswith(f"(default: {shown})"), action.help
    if typing.get_origin(hint) is typing.Literal:
        assert tuple(action.choices or ()) == typing.get_args(hint)
    doc = plain(field_docs(option.cls).get(option.field, "")).rstrip(".")
    assert doc, f"{option.cls.__name__}.{option.field} has no docstring for --help"


NUMERIC = [
    (c, a, o)
    for c, a, o in every_option()
    if typing.get_type_hints(o.cls)[o.field] in (int, float)
]


@pytest.mark.parametrize(
    ("command", "action", "option"), NUMERIC, ids=[f"{c}{o.flag}" for c, _, o in NUMERIC]
)
def test_an_out_of_range_value_is_refused_naming_the_flag(
    command: str,
    action: argparse.Action,
    option: ConfigOption,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    extra = [a.format(tmp=tmp_path) for a in REQUIRED[command]]
    refused = []
    huge = str(2**63) if typing.get_type_hints(option.cls)[option.field] is int else "1e300"
    for bad in ("-1", huge):  # the second only where the first is in range
        rc = main([command, option.flag, bad, *extra])
        err = capsys.readouterr().err
        if rc == 2:
            assert option.flag in err, err
            assert f"{option.cls.__name__}." not in err, err
            refused.append(bad)
            break
    assert refused, f"{command} {option.flag}: neither -1 nor {huge} is out of the field's range"
    assert not (tmp_path / "out").exists()  # refused before anything was made


def test_a_flag_overrides_the_config_file_and_an_absent_flag_does_not(tmp_path: Path) -> None:
    from scenarios.cli import _subparsers as subparsers
    from scenarios.flags import given

    cfg = tmp_path / "train.toml"
    cfg.write_text("episodes = 7\nseed = 5\n")
    parser = subparsers(build_parser())["train"]
    args = parser.parse_args(["--config", str(cfg), "--seed", "3", "--out", str(tmp_path)])
    from scenarios.train import TrainConfig

    assert given(args, parser, TrainConfig) == {"seed": 3}


def _numeric_keys(cls: type, prefix: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], type]]:
    """Every int or float key of a config file for ``cls``, nested tables walked."""
    import dataclasses

    out = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            out += _numeric_keys(tp, (*prefix, f.name))  # type: ignore[arg-type]
        elif tp in (int, float):
            out.append(((*prefix, f.name), tp))
    return out


def test_an_out_of_range_value_in_a_config_file_names_the_file_and_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from scenarios.train import TrainConfig

    keys = _numeric_keys(TrainConfig)
    refused = []
    for key, tp in keys:
        table, name = ".".join(key[:-1]), key[-1]
        for bad in ("-1", str(2**63) if tp is int else "1e300"):
            head = "" if key == ("episodes",) else "episodes = 1\n"
            body = f"[{table}]\n{name} = {bad}\n" if table else f"{name} = {bad}\n"
            cfg = tmp_path / "c.toml"
            cfg.write_text(head + body)
            rc = main(["train", "--config", str(cfg), "--out", str(tmp_path / "out")])
            err = capsys.readouterr().err
            if rc == 2:
                # the key's path, or (a rule between keys) its table's path and its name
                path, table_path = ".".join(key), ": " + ".".join(key[:-1]) + ": "
                assert err.startswith("robotsim: error: c.toml: "), (key, err)
                assert f" {path} " in err or (table_path in err and name in err), (key, err)
                assert not re.search(r"\b[A-Z]\w*Config\.", err), (key, err)
                refused.append(key)
                break
    assert len(refused) >= 0.8 * len(keys), sorted(set(keys) - set(refused))


def test_an_out_of_range_sweep_value_names_the_flags(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import scenarios.commands
    from controllers.agent import BrainConfig
    from scenarios.studies.sweep import _paths

    def no_sweep(*args: object, **kwargs: object) -> None:
        raise ValueError("in range")  # both values were valid: nothing is run

    monkeypatch.setattr(scenarios.commands, "run_sweep", no_sweep)
    refused = 0
    for path in _paths(BrainConfig):
        for bad in ("-1", "1e300"):
            rc = main(["sweep", "--param", path, f"--values={bad},{bad}0", "--out", str(tmp_path / "o")])
            err = capsys.readouterr().err
            if rc == 2 and "in range" not in err:
                assert err.startswith(f"robotsim: error: --values {bad},{bad}0 (of --param {path}): "), err
                assert path.rsplit(".", 1)[-1] in err.split("): ", 1)[1], err
                assert not re.search(r"\b[A-Z]\w*Config\.", err), err
                refused += 1
                break
    assert refused >= 10 and not (tmp_path / "o").exists()

"""Command-line options that set config fields, declared once: in the config dataclass.

An option made by :func:`config_option` takes its type (and choices, for a ``Literal``
field), its default and its help from the field of the dataclass it sets: the field's
docstring (the one ``robotsim example-config`` prints) and its default, shown as
``(default: X)``. Its range is the dataclass's own: the value is checked when the config
is built, and :func:`flag_error` rewrites the message to name the flag the user typed
(``--episodes must be >= 1``) instead of the field behind it. The option's own default
is ``None``, so a flag the user did not give leaves a ``--config`` file's value alone.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import types
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from robotsim.config import ConfigError, field_docs


@dataclass(frozen=True)
class ConfigOption:
    """One option that sets ``cls.field`` (what :func:`config_option` attaches to the
    argparse action, for the CLI's tests and its error messages)."""

    flag: str
    cls: type
    field: str

    @property
    def default(self) -> Any:
        """The field's default."""
        f = next(f for f in dataclasses.fields(self.cls) if f.name == self.field)
        if f.default is not dataclasses.MISSING:
            return f.default
        if f.default_factory is not dataclasses.MISSING:
            return f.default_factory()
        return None


def _shown(value: Any) -> str:
    if isinstance(value, tuple):
        return ",".join(str(v) for v in value) or "none"
    if value == "":
        return "none"
    return str(value)


def _parser(hint: Any, flag: str) -> Callable[[str], Any]:
    """str -> the field's type (numbers, comma-separated tuples); ranges are the config's."""
    origin = typing.get_origin(hint)
    if origin in (tuple, Sequence) or hint is tuple:
        inner = typing.get_args(hint)[0] if typing.get_args(hint) else str
        item = _parser(inner, flag)
        return lambda text: tuple(item(s.strip()) for s in text.split(",") if s.strip())
    if hint is int:

        def to_int(text: str) -> int:
            try:
                return int(text)
            except ValueError:
                raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None

        return to_int
    if hint is float:

        def to_float(text: str) -> float:
            try:
                value = float(text)
            except ValueError:
                raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
            if not math.isfinite(value):
                raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
            return value

        return to_float
    return str


def plain(doc: str) -> str:
    """A field's docstring as help text: reST markup dropped."""
    text = re.sub(r":\w+:`~?(?:[\w.]+\.)?([\w]+)`", r"\1", doc)
    return text.replace("``", "")


def config_option(
    parser: argparse.ArgumentParser,
    flag: str,
    cls: type,
    field: str,
    *,
    help: str | None = None,
    metavar: str | None = None,
    nargs: str | None = None,
) -> argparse.Action:
    """Add ``flag`` to ``parser`` as the option that sets ``cls.field``.

    ``help``: words of the command's own (the field's docstring otherwise); the
    field's default is appended either way. A ``bool`` field becomes a switch; a tuple
    field takes comma-separated items, or with ``nargs`` one item per word."""
    hints = typing.get_type_hints(cls)
    if field not in hints:
        raise KeyError(f"{cls.__name__} has no field {field!r}")
    hint = hints[field]
    if isinstance(hint, types.UnionType):
        hint = next(a for a in typing.get_args(hint) if a is not type(None))
    option = ConfigOption(flag, cls, field)
    text = help if help is not None else plain(field_docs(cls).get(field, ""))
    text = text.rstrip(".")
    if help is None:  # a docstring's "95%" is no format: argparse %-formats help strings
        text = text.replace("%", "%%")
    kwargs: dict[str, Any] = {"default": None}
    if hint is bool:
        action = parser.add_argument(flag, action="store_const", const=True, help=text or None, **kwargs)
    else:
        if typing.get_origin(hint) is Literal:
            kwargs["choices"] = typing.get_args(hint)
        elif nargs is not None:
            kwargs["nargs"] = nargs
            kwargs["type"] = _parser(typing.get_args(hint)[0] if typing.get_args(hint) else str, flag)
        else:
            kwargs["type"] = _parser(hint, flag)
        shown = f"(default: {_shown(option.default)})"
        action = parser.add_argument(
            flag, metavar=metavar, help=f"{text} {shown}" if text else shown, **kwargs
        )
    action.config_option = option  # type: ignore[attr-defined]
    return action


def options_of(parser: argparse.ArgumentParser) -> list[tuple[argparse.Action, ConfigOption]]:
    """Every config option of ``parser`` (one command), with its action."""
    return [(a, a.config_option) for a in parser._actions if hasattr(a, "config_option")]


def given(args: argparse.Namespace, parser_or_options: Any, cls: type) -> dict[str, Any]:
    """The fields of ``cls`` the user set by a flag (flags left out are not in it)."""
    out = {}
    for action, option in _options(parser_or_options):
        value = getattr(args, action.dest, None)
        if option.cls is cls and value is not None:
            out[option.field] = tuple(value) if isinstance(value, list) else value
    return out


def _options(parser_or_options: Any) -> list[tuple[argparse.Action, ConfigOption]]:
    if isinstance(parser_or_options, argparse.ArgumentParser):
        return options_of(parser_or_options)
    return list(parser_or_options)


def flag_error(exc: ConfigError, args: argparse.Namespace, options: Any) -> ConfigError:
    """``exc`` with each ``Class.field`` the user set by a flag named by that flag."""
    text = str(exc)
    for action, option in _options(options):
        if getattr(args, action.dest, None) is None:
            continue
        # the class's name, or a path to the field through the configs that hold it
        # (``TrainConfig.world.max_steps``)
        text = re.sub(rf"\b(?:{option.cls.__name__}|[A-Z]\w*(?:\.\w+)*)\.{option.field}\b",
                      option.flag, text)  # fmt: skip
        text = re.sub(rf"^{option.field}: ", f"{option.flag}: ", text)  # ``map: unknown map``
    return ConfigError(text)

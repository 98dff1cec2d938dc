"""Typed, validated configuration: frozen dataclasses loaded from TOML.

Every config of the project is a frozen dataclass. :func:`from_mapping` builds one
from a plain mapping (a parsed TOML table), rejecting unknown keys and values of
the wrong type with a :class:`ConfigError` that names the key; range checks live in
each dataclass's ``__post_init__`` through :func:`check_range` and
:func:`check_choice`, so a config built in code is validated the same way.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import json
import math
import re
import textwrap
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from robotsim.files import read_text_file

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value or file is wrong; the message names the key."""


#: Upper limits on counts, beyond which a run would not finish on any machine this
#: simulator targets (errors name the field and the limit).
MAX_SEED = 2**63 - 1
MAX_SEEDS = 10_000
MAX_EPISODES = 10_000_000
MAX_STEPS = 1_000_000
MAX_COUNT = 10_000_000


def check_range(
    obj: object,
    name: str,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> None:
    """Raise :class:`ConfigError` unless ``low <= obj.name <= high`` (bounds optional).

    NaN and infinities are refused whatever the bounds: comparisons with NaN are
    all false, so a range check alone would let it through.
    """
    value = getattr(obj, name)
    cls = type(obj).__name__
    want_int = _hint(type(obj), name) is int
    if isinstance(value, bool) or not isinstance(value, int | float):
        kind = "an integer" if want_int else "a number"
        raise ConfigError(f"{cls}.{name} must be {kind}, got {type(value).__name__} {value!r}")
    if want_int and not isinstance(value, int):
        raise ConfigError(f"{cls}.{name} must be an integer, got {type(value).__name__} {value!r}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{cls}.{name} must be a finite number, got {value!r}")
    if low is not None and (value < low or (low_open and value == low)):
        op = ">" if low_open else ">="
        raise ConfigError(f"{cls}.{name} must be {op} {low}, got {value!r}")
    if high is not None and (value > high or (high_open and value == high)):
        op = "<" if high_open else "<="
        raise ConfigError(f"{cls}.{name} must be {op} {high}, got {value!r}")


@functools.lru_cache(maxsize=256)
def _hints(cls: type) -> dict[str, Any]:
    try:
        return typing.get_type_hints(cls)
    except Exception:  # a hint that does not resolve: no type check beyond "a number"
        return {}


def _hint(cls: type, name: str) -> Any:
    """The field's annotation with ``| None`` removed (``int``, ``float``, ...)."""
    hint = _hints(cls).get(name)
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        hint = args[0] if len(args) == 1 else hint
    return hint


def check_nested(obj: object) -> None:
    """Raise :class:`ConfigError` when a field typed as a config dataclass holds something
    else (a dict passed to the constructor instead of going through :func:`from_mapping`)."""
    cls = type(obj)
    for f in dataclasses.fields(obj):  # type: ignore[arg-type]
        hint = _hint(cls, f.name)
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            value = getattr(obj, f.name)
            if not isinstance(value, hint):
                raise ConfigError(
                    f"{cls.__name__}.{f.name} must be a {hint.__name__} (from a mapping: "
                    f"robotsim.config.from_mapping), got {type(value).__name__}"
                )


def check_choice(obj: object, name: str, choices: tuple[Any, ...]) -> None:
    """Raise :class:`ConfigError` unless ``obj.name`` is one of ``choices``."""
    value = getattr(obj, name)
    if value not in choices:
        raise ConfigError(
            f"{type(obj).__name__}.{name} must be one of {', '.join(map(repr, choices))}; "
            f"got {value!r}"
        )


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _describe(tp: Any) -> str:
    """An annotation in words, for an error: ``a finite number``, ``a list of 2 numbers``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_describe(args[0]).removeprefix('a ').removeprefix('an ')}s"
        inner = {_describe(a) for a in args}
        what = inner.pop().removeprefix("a finite ") if len(inner) == 1 else "items"
        return f"a list of {len(args)} {what}s" if not what.endswith("s") else f"a list of {len(args)} {what}"
    if origin is typing.Literal:
        return "one of " + ", ".join(map(repr, args))
    names = {float: "a finite number", int: "an integer", bool: "true or false", str: "a string"}
    if tp in names:
        return names[tp]
    if dataclasses.is_dataclass(tp):
        return "a table"
    return _type_name(tp)


def _coerce(value: Any, tp: Any, where: str) -> Any:
    """Check ``value`` against the annotation ``tp``; convert lists to tuples, ints to floats."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, where)
            except ConfigError as exc:
                errors.append(str(exc))
        if len(errors) == 1:
            raise ConfigError(errors[0])
        kinds = " or ".join(_describe(a) for a in args if a is not type(None))
        raise ConfigError(f"{where} must be {kinds}, got {value!r}")
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where} must be a list, got {type(value).__name__} {value!r}")
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{where} must have {len(args)} items, got {len(value)}")
        return tuple(
            _coerce(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True))
        )
    if origin is typing.Literal:
        if value not in typing.get_args(tp):
            choices = ", ".join(map(repr, typing.get_args(tp)))
            raise ConfigError(f"{where} must be one of {choices}; got {value!r}")
        return value
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where} must be a table, got {type(value).__name__}")
        return from_mapping(tp, value, where=where)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where} must be a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(value):  # TOML has nan and inf
            raise ConfigError(f"{where} must be a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} must be an integer, got {type(value).__name__} {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(
                f"{where} must be true or false, got {type(value).__name__} {value!r}"
            )
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, got {type(value).__name__} {value!r}")
        return value
    if isinstance(tp, type) and not isinstance(value, tp):
        raise ConfigError(f"{where} must be {_type_name(tp)}, got {type(value).__name__}")
    return value


class FileName(str):
    """A ``where`` of :func:`from_mapping` that names a file (whatever its suffix): its
    keys follow a colon (``run.cfg: world``), not a dot."""


def _key(prefix: str, name: str) -> str:
    """How an error names key ``name`` under ``prefix``: ``train.toml: world`` after a
    file's name, ``train.toml: world.max_steps`` or ``VideoConfig.fps`` otherwise."""
    is_file = isinstance(prefix, FileName) or prefix.lower().endswith(".toml")
    return f"{prefix}: {name}" if is_file else f"{prefix}.{name}"


def from_mapping(cls: type[T], data: Mapping[str, Any], *, where: str | None = None) -> T:
    """Build the dataclass ``cls`` from ``data``; unknown keys and wrong types are errors."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    prefix = where or cls.__name__
    if not isinstance(data, Mapping):
        raise ConfigError(f"{prefix} must be a table, got {type(data).__name__}")
    expand = getattr(cls, "expand_mapping", None)
    if expand is not None:  # a config whose table may name defaults for its keys (a preset)
        data = expand(data, _key(prefix, "preset"))
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    renamed = getattr(cls, "RENAMED", {})
    for key in unknown:
        if key in renamed:  # a key that an earlier version had: say what replaced it
            raise ConfigError(f"{_key(prefix, key)} was replaced by {renamed[key]}")
    if unknown:
        raise ConfigError(
            f"{prefix}: unknown key {unknown[0]!r} (known keys: {', '.join(sorted(fields))})"
        )
    hints = typing.get_type_hints(cls)
    kwargs = {name: _coerce(value, hints[name], _key(prefix, name)) for name, value in data.items()}
    try:
        return cls(**kwargs)
    except TypeError as exc:  # a required field is missing
        missing = re.findall(r"'(\w+)'", str(exc)) if "required" in str(exc) else []
        if missing:
            raise ConfigError(
                f"{prefix}: missing required key{'s' if len(missing) > 1 else ''} "
                + ", ".join(repr(m) for m in missing)
            ) from None
        raise ConfigError(f"{prefix}: {exc}") from None
    except ConfigError as exc:  # a range check: say where in the file it was
        msg = str(exc)
        if where is not None:  # ``Class.field`` -> the key as the file wrote it
            msg = msg.removeprefix(f"{cls.__name__}: ")
            msg = re.sub(rf"\b{cls.__name__}\.(\w+)\b",
                         lambda m: _key(prefix, m[1]) if m[1] in fields else m[0], msg)  # fmt: skip
        raise ConfigError(msg if msg.startswith(prefix) else f"{prefix}: {msg}") from None


def load_toml(path: str | Path, what: str = "config file") -> dict[str, Any]:
    """Parse a TOML file, turning syntax errors into :class:`ConfigError` with the path."""

    p = Path(path)
    text = read_text_file(p, what, ConfigError)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None


def to_mapping(obj: Any, *, reduce: bool = False) -> dict[str, Any]:
    """The inverse of :func:`from_mapping`: a dataclass as a TOML-ready dict.

    ``reduce``: as a file is best written, each config leaving out what
    :func:`from_mapping` restores by itself (its ``reduce_mapping``: the values a preset
    lays, the keys a fault's kind has no use for); the result reads back as the same config."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            value = to_mapping(value, reduce=reduce)
        elif isinstance(value, tuple):
            value = [to_mapping(v, reduce=reduce) if dataclasses.is_dataclass(v) else v for v in value]
        if value is not None:
            out[f.name] = value
    reducer = getattr(obj, "reduce_mapping", None) if reduce else None
    return reducer(out) if reducer is not None else out


@functools.cache
def _class_nodes(filename: str) -> dict[str, ast.ClassDef]:
    """Every class defined in a source file by its qualified name (the file parsed once
    per process: ``inspect.getsource`` parses the whole module for each class it finds,
    which made building the command line's parser take over a second)."""
    tree = ast.parse(Path(filename).read_text(encoding="utf-8"), filename)
    found: dict[str, ast.ClassDef] = {}

    def walk(body: list[ast.stmt], prefix: str) -> None:
        for node in body:
            if isinstance(node, ast.ClassDef):
                found.setdefault(prefix + node.name, node)
                walk(node.body, f"{prefix}{node.name}.")
            elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                walk(node.body, f"{prefix}{node.name}.<locals>.")

    walk(tree.body, "")
    return found


def field_docs(cls: type) -> dict[str, str]:
    """The attribute docstrings of a dataclass's fields (the string under each field),
    read from its source; fields without one map to ``""``."""

    try:
        filename = inspect.getsourcefile(cls)
        node = _class_nodes(filename).get(cls.__qualname__) if filename else None
    except (OSError, TypeError, SyntaxError, UnicodeDecodeError):  # no source (a frozen build)
        node = None
    if node is None:
        return {}
    body = node.body
    docs: dict[str, str] = {}
    for stmt, nxt in zip(body, [*body[1:], None], strict=True):
        if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
            text = ""
            if (
                isinstance(nxt, ast.Expr)
                and isinstance(nxt.value, ast.Constant)
                and isinstance(nxt.value.value, str)
            ):
                text = " ".join(nxt.value.value.split())
            docs[stmt.target.id] = text
    return docs


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, str):

        return json.dumps(value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")


def annotated_toml(obj: Any, header: str = "", table: str = "", skip: tuple[str, ...] = ()) -> str:
    """A dataclass config as TOML with every field, its value and its docstring as a
    comment: the annotated example files in ``scenarios/examples/`` are made by this.
    ``None`` fields are written commented out (TOML has no null); ``table``: write it
    as the array-of-tables item ``[[table]]``; ``skip``: fields left out, as dotted paths
    below the top (``"brain.systems"``)."""

    out = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    if table:
        out += ["", f"[[{table}]]"]

    def comment(text: str, indent: str = "") -> list[str]:
        return [f"{indent}# {line}" for line in textwrap.wrap(text, 86)] if text else []

    def emit(o: Any, path: str) -> None:
        docs = field_docs(type(o))
        nested = []
        for f in dataclasses.fields(o):
            full = f"{path}.{f.name}" if path else f.name
            if not f.init or (full[len(table) + 1 :] if table else full) in skip:
                continue
            value = getattr(o, f.name)
            if dataclasses.is_dataclass(value):
                nested.append(f)
                continue
            out.extend(comment(docs.get(f.name, "")))
            if value is None:
                out.append(f"# {f.name} = (not set)")
            elif isinstance(value, tuple) and value and dataclasses.is_dataclass(value[0]):
                nested.append(f)
            else:
                out.append(f"{f.name} = {_toml_value(value)}")
        for f in nested:
            value = getattr(o, f.name)
            name = f"{path}.{f.name}" if path else f.name
            if isinstance(value, tuple):
                for item in value:
                    out.append("")
                    out.append(f"[[{name}]]")
                    emit(item, name)
                continue
            out.append("")
            doc = docs.get(f.name) or (type(value).__doc__ or "").strip().splitlines()[0]
            out.extend(comment(doc))
            out.append(f"[{name}]")
            emit(value, name)

    emit(obj, table)
    return "\n".join(out).strip("\n") + "\n"

"""Writes ``docs/cli.rst``: every ``robotsim`` subcommand's ``--help``, from the parser."""

from __future__ import annotations

from pathlib import Path


def write(path: Path) -> None:
    import os

    os.environ["COLUMNS"] = "100"  # argparse wraps to this width
    from scenarios.cli import _subparsers, build_parser

    parser = build_parser()
    parser.prog = "robotsim"
    lines = [
        "Command line",
        "============",
        "",
        "``robotsim --help`` and each subcommand's ``--help``, as the parser prints them",
        "(generated when the reference is built).",
        "",
        ".. code-block:: text",
        "",
        *(f"   {line}" for line in parser.format_help().splitlines()),
        "",
    ]
    for name, sub in _subparsers(parser).items():
        title = f"robotsim {name}"
        lines += [title, "-" * len(title), "", ".. code-block:: text", ""]
        lines += [f"   {line}".rstrip() for line in sub.format_help().splitlines()]
        lines.append("")
    text = "\n".join(lines) + "\n"
    if not path.exists() or path.read_text() != text:
        path.write_text(text)

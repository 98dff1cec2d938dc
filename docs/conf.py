"""Sphinx configuration of the documentation site: the user guide and results (Markdown, MyST)
and the API reference (``make docs``; a test builds it with -W -n)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import cli_reference  # noqa: E402  (docs/cli_reference.py: the CLI page from the parser)

project = "robotsim"
author = "the robotsim developers"
extensions = ["sphinx.ext.autodoc", "myst_parser"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
# Headings get GitHub-style anchors, so `page.md#a-heading` links work on a forge and here.
myst_heading_anchors = 3
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "description"
autodoc_inherit_docstrings = False  # gymnasium's own docs of reset/step would come along
autodoc_typehints_format = "short"
python_use_unqualified_type_names = True
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_title = "robotsim"

# Every cross-reference to our own packages must resolve (-n -W fails the build on one
# that does not). Names of other libraries are not checked: this machine has no network
# for intersphinx inventories.
nitpicky = True
_EXTERNAL = (
    r"(numpy|np|numba|torch|gymnasium|gym|pymunk|cv2|matplotlib|ray|tqdm|imageio|argparse"
    r"|pathlib|collections|typing|typing_extensions|enum|dataclasses|types|io|os|concurrent"
    r"|multiprocessing|contextlib|abc|tomllib|json|subprocess|signal|re|array|ast|pytest|_pytest"
    r"|xml|stable_baselines3|pettingzoo|spaces)(\..*)?"
)
nitpick_ignore_regex = [
    (r"py:.*", _EXTERNAL),
    (r"py:.*", r"(int|float|str|bool|bytes|object|dict|list|tuple|set|frozenset|type|None|Any"
               r"|Callable|Sequence|Mapping|Iterator|Iterable|Literal|Path|ndarray|Generator"
               r"|NDArray|ArrayLike|TypeVar|T|Self|NamedTuple|IntEnum|Enum|Exception|ValueError"
               r"|BaseException|optional|callable|array-like|(.*\.)?T|Module|AutoresetMode|VecEnv|VecEnvIndices|VectorEnv)"),
]


def setup(app: object) -> None:
    cli_reference.write(Path(__file__).resolve().parent / "cli.rst")

"""The Pavlovian (innate) system: a small feed-forward net, weights from evolution (Sec. III-B).

Input: the 27-value 1-of-3 coded categories of the prey's Moore neighbourhood.
Output: 9 neurons, one per neighbouring area; the most active one is the action.
One hidden layer of H sigmoid units (H is not given in the paper: 10 by default).

The genome is the flat weight vector in the paper's order, neuron by neuron: for
each hidden neuron its in-weights and bias, then its out-weights; the output
biases come last. So a single-point crossover at a neuron boundary swaps whole
hidden "features" (Sec. III-B). Other depths generalise the same rule: the last
hidden layer is laid out as above, earlier layers neuron by neuron (in-weights and
bias), and with no hidden layer (a linear map) each output neuron's in-weights and
bias.

Genomes are stored as ``.npz`` files (no pickle) whose shape and layer sizes are
checked on load.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from robotsim.areas import N_ACTIONS, NEIGHBOURHOOD_SIZE
from robotsim.files import atomic_path, load_npz

FORMAT = "robotsim-pavlovian-genome/1"



class WeightsError(ValueError):
    """A weights/genome file is missing, corrupted or of the wrong shape."""


Layers = tuple[tuple[np.ndarray, np.ndarray], ...]  # ((W, b), ...) with W of shape (out, in)


def layer_sizes(hidden: Sequence[int]) -> list[int]:
    """Neurons per layer: ``[27, *hidden, 9]``."""
    return [NEIGHBOURHOOD_SIZE, *hidden, N_ACTIONS]


def genome_length(hidden: Sequence[int] = (10,)) -> int:
    """Number of genes of a net with these hidden layer sizes (37 H + 9 for one layer)."""
    sizes = layer_sizes(hidden)
    return sum((sizes[i] + 1) * sizes[i + 1] for i in range(len(sizes) - 1))


def genome_to_layers(genome: np.ndarray, hidden: Sequence[int] = (10,)) -> Layers:
    """Unpack a genome (the paper's neuron-by-neuron order) into ``((W, b), ...)``."""
    g = np.asarray(genome, dtype=np.float64)
    if g.shape != (genome_length(hidden),):
        raise WeightsError(
            f"genome has shape {g.shape}; hidden layers {tuple(hidden)} need ({genome_length(hidden)},)"
        )
    sizes = layer_sizes(hidden)
    layers = [
        (np.zeros((sizes[i + 1], sizes[i])), np.zeros(sizes[i + 1])) for i in range(len(sizes) - 1)
    ]
    pos = 0
    if not hidden:  # linear map: each output neuron's in-weights and bias
        w, b = layers[0]
        for j in range(N_ACTIONS):
            w[j] = g[pos : pos + NEIGHBOURHOOD_SIZE]
            b[j] = g[pos + NEIGHBOURHOOD_SIZE]
            pos += NEIGHBOURHOOD_SIZE + 1
        return tuple(layers)
    for li in range(len(hidden)):
        w_in, b_in = layers[li]
        n_in = sizes[li]
        last = li == len(hidden) - 1
        for j in range(hidden[li]):
            w_in[j] = g[pos : pos + n_in]
            b_in[j] = g[pos + n_in]
            pos += n_in + 1
            if last:
                w_out = layers[li + 1][0]
                w_out[:, j] = g[pos : pos + N_ACTIONS]
                pos += N_ACTIONS
    layers[-1][1][:] = g[pos : pos + N_ACTIONS]
    pos += N_ACTIONS
    assert pos == len(g)
    return tuple(layers)


def layers_to_genome(layers: Layers) -> np.ndarray:
    """Inverse of :func:`genome_to_layers`."""
    hidden = [w.shape[0] for w, _ in layers[:-1]]
    out: list[np.ndarray] = []
    if not hidden:
        w, b = layers[0]
        for j in range(N_ACTIONS):
            out += [w[j], b[j : j + 1]]
        return np.concatenate(out).astype(np.float64)
    for li in range(len(hidden)):
        w_in, b_in = layers[li]
        last = li == len(hidden) - 1
        for j in range(hidden[li]):
            out += [w_in[j], b_in[j : j + 1]]
            if last:
                out.append(layers[li + 1][0][:, j])
    out.append(layers[-1][1])
    return np.concatenate(out).astype(np.float64)


def neuron_boundaries(hidden: Sequence[int] = (10,)) -> list[int]:
    """Gene indices where a hidden neuron's block starts (cut points that swap whole neurons)."""
    if not hidden:
        return [j * (NEIGHBOURHOOD_SIZE + 1) for j in range(N_ACTIONS + 1)]
    sizes = layer_sizes(hidden)
    cuts, pos = [0], 0
    for li in range(len(hidden)):
        block = sizes[li] + 1 + (N_ACTIONS if li == len(hidden) - 1 else 0)
        for _ in range(hidden[li]):
            pos += block
            cuts.append(pos)
    return cuts


# -- files ------------------------------------------------------------------------------------
def save_genome(
    path: str | Path, genome: np.ndarray, hidden: Sequence[int], meta: dict[str, Any] | None = None
) -> None:
    """Write a genome as ``.npz`` (arrays only; metadata as JSON text)."""
    g = np.asarray(genome, dtype=np.float64)
    if g.shape != (genome_length(hidden),):
        raise WeightsError(f"genome of shape {g.shape} does not fit hidden layers {tuple(hidden)}")
    p = Path(path)
    with atomic_path(p) as tmp, tmp.open("wb") as fh:
        np.savez(
            fh,
            format=np.array(FORMAT),
            genome=g,
            hidden=np.asarray(hidden, dtype=np.int64),
            meta=np.array(json.dumps(meta or {}, sort_keys=True)),
        )


def checked_genome(
    where: str,
    genome: np.ndarray,
    hidden: np.ndarray,
    names: tuple[str, str] = ("genome", "hidden"),
) -> tuple[np.ndarray, tuple[int, ...]]:
    """A stored genome and its hidden layer sizes, validated before a net is built from them
    (real numbers, integer sizes of 1 to 8 layers of 1..10000 neurons, the matching length,
    finite); ``names``: the arrays' names in the file, for the errors."""
    g_name, h_name = names
    if genome.dtype.kind not in "fiu":
        raise WeightsError(f"{where}: '{g_name}' must hold real numbers, got dtype {genome.dtype}")
    if hidden.dtype.kind not in "iu":
        raise WeightsError(f"{where}: '{h_name}' must hold integers, got dtype {hidden.dtype}")
    sizes = tuple(int(h) for h in hidden.reshape(-1))
    if not sizes or len(sizes) > 8 or any(h <= 0 or h > 10_000 for h in sizes):
        raise WeightsError(
            f"{where}: '{h_name}' (hidden layer sizes) must be 1 to 8 layers of 1..10000 neurons, "
            f"got {sizes}"
        )
    if genome.shape != (genome_length(sizes),):
        raise WeightsError(
            f"{where}: '{g_name}' has shape {genome.shape}, hidden layers {sizes} need "
            f"({genome_length(sizes)},)"
        )
    if not np.isfinite(genome).all():
        raise WeightsError(f"{where}: '{g_name}' holds NaN or infinite values")
    return genome.astype(np.float64), sizes


def load_genome(
    path: str | Path, hidden: Sequence[int] | None = None
) -> tuple[np.ndarray, tuple[int, ...], dict[str, Any]]:
    """Read and validate a genome file: ``(genome, hidden, meta)``. Never unpickles."""
    p = Path(path)
    z = load_npz(p, "Pavlovian genome file", WeightsError)
    missing = {"format", "genome", "hidden"} - set(z)
    if missing:
        raise WeightsError(f"{p}: not a Pavlovian genome file (missing {sorted(missing)})")
    fmt = str(z["format"])
    try:
        meta = json.loads(str(z["meta"])) if "meta" in z else {}
    except ValueError as exc:
        raise WeightsError(f"{p}: 'meta' is not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise WeightsError(f"{p}: 'meta' must be a JSON object, got {type(meta).__name__}")
    if fmt != FORMAT:
        raise WeightsError(f"{p}: unknown format {fmt!r} (expected {FORMAT!r})")
    if z["hidden"].dtype.kind in "iu":  # a mismatch is clearer than a shape error
        stored = tuple(int(h) for h in z["hidden"].reshape(-1))
        if hidden is not None and tuple(hidden) != stored:
            raise WeightsError(
                f"{p}: genome is for hidden layers {stored}, expected {tuple(hidden)}"
            )
    genome, file_hidden = checked_genome(str(p), z["genome"], z["hidden"])
    return genome, file_hidden, meta


def shipped_weights_path() -> Path:
    """The evolved genome that ships with the package (``controllers/weights/``)."""
    return Path(str(resources.files("controllers") / "weights" / "pavlovian_paper.npz"))

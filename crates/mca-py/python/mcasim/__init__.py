"""mcasim: movable cellular automata (MCA) for porous brittle ceramics, from Python.

The same engine, scene schema and error messages as the ``mca`` command line. A scene is given
as a dict (``{"sample": {"porosity": 0.2}, ...}``), TOML text, a path to a TOML file, or None
for the embedded default scene; ``sets`` are ``--set``-style overrides (``"sample.seed=3"``).

Functions:

- :func:`build_sample` -- the sample of a scene: positions, pair list, pore-cluster report;
- :func:`run` -- a compression run (explicit, or the static solver with
  ``run.solver = "static"``), with a progress callback or a tqdm bar; returns a :class:`Result`
  with the loading diagram as numpy arrays (or a pandas DataFrame) and the summary as a dict;
- :func:`clusters` -- cluster labels of the occupied sites of your own graph;
- :func:`percolation_threshold` -- site-percolation thresholds of the built-in lattices;
- :func:`fit_law`, :func:`fit_expr` -- the porosity laws by name, or your own formula, with
  parameters, standard errors and covariance.

Errors: :class:`InputError` (a ``ValueError``: bad input, the message names the key and the
allowed range) and :class:`RunError` (a ``RuntimeError``: a failure after the work started).
Runs release the GIL; Ctrl-C (KeyboardInterrupt) stops a run cleanly and returns what it
computed, marked incomplete (``result.complete`` is False, with a warning).
"""

from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence, Union

import numpy as np

from . import _native
from ._native import InputError, RunError

__version__ = _native.__version__
__all__ = [
    "InputError",
    "RunError",
    "Sample",
    "Result",
    "build_sample",
    "run",
    "clusters",
    "percolation_threshold",
    "fit_law",
    "fit_expr",
    "default_scene",
]

Scene = Union[None, str, "os.PathLike[str]", Mapping[str, Any]]


def default_scene() -> str:
    """The embedded default scene as TOML text (what ``mca run`` runs without a file)."""
    return _native.default_scene()


def _toml_value(value: Any, key: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value != value:
            return "nan"
        if value in (float("inf"), float("-inf")):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string is a JSON string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v, key) for v in value) + "]"
    raise InputError(f"scene key `{key}`: a {type(value).__name__} cannot be a scene value")


def _scene_text(scene: Scene) -> tuple[Optional[str], str]:
    """(TOML text or None for the default scene, where it came from)."""
    if scene is None:
        return None, "embedded default"
    if isinstance(scene, Mapping):
        lines = []
        for section, keys in scene.items():
            if not isinstance(keys, Mapping):
                raise InputError(f"scene key `{section}` must be a [{section}] section (a dict)")
            lines.append(f"[{section}]")
            for key, value in keys.items():
                lines.append(f"{key} = {_toml_value(value, f'{section}.{key}')}")
        return "\n".join(lines) + "\n", "a Python dict"
    if isinstance(scene, os.PathLike) or (isinstance(scene, str) and "\n" not in scene and scene.endswith(".toml")):
        path = Path(scene)
        try:
            return path.read_text(), str(path)
        except OSError as e:
            raise InputError(f"cannot read scene file {path}: {e}") from None
    if isinstance(scene, str):
        return scene, "TOML text"
    raise InputError(f"scene: a dict, TOML text, a path or None, not a {type(scene).__name__}")


def _sets(sets: Optional[Sequence[str]]) -> list[str]:
    if sets is None:
        return []
    if isinstance(sets, str):
        return [sets]
    if isinstance(sets, Mapping):
        return [f"{k}={_toml_value(v, k)}" for k, v in sets.items()]
    return [str(s) for s in sets]


@dataclass
class Sample:
    """A sample: the automata and their pairs, as the engine builds them for a scene."""

    positions: np.ndarray
    """(n, 3) automaton centres, m."""
    pairs: np.ndarray
    """(m, 2) automaton ids of each linked pair, first < second."""
    bottom: np.ndarray
    """Ids of the automata of the bottom loading layer."""
    top: np.ndarray
    """Ids of the automata of the top loading layer."""
    report: dict
    """The sample report of summary.json: porosity, pores, pore clusters, spanning per axis."""
    scene_toml: str
    """The fully resolved scene (every value in force), as ``mca run`` writes scene.toml."""

    @property
    def n_automata(self) -> int:
        return len(self.positions)

    @property
    def n_pairs(self) -> int:
        return len(self.pairs)


def build_sample(scene: Scene = None, sets: Optional[Sequence[str]] = None) -> Sample:
    """Builds the sample of a scene (as ``mca sample``)."""
    text, source = _scene_text(scene)
    d = _native.build_sample(text, source, _sets(sets))
    return Sample(
        positions=d["positions"],
        pairs=d["pairs"],
        bottom=d["bottom"],
        top=d["top"],
        report=json.loads(d["report_json"]),
        scene_toml=d["scene_toml"],
    )


@dataclass
class Result:
    """The outcome of :func:`run`."""

    summary: dict
    """summary.json of the run, as a dict (every figure; ``complete``, ``stop_reason``)."""
    diagram: Optional[dict] = field(default=None)
    """The loading diagram, one numpy array per column of diagram.csv (None for a static solve)."""

    @property
    def complete(self) -> bool:
        """False when the run was stopped or failed: the diagram so far is valid, the run did
        not reach a stop criterion."""
        return bool(self.summary.get("complete"))

    @property
    def stop_reason(self) -> str:
        return self.summary.get("stop_reason", "")

    def __getitem__(self, key: str) -> Any:
        return self.summary[key]

    def to_dataframe(self):
        """The diagram as a pandas DataFrame (needs pandas)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Result.to_dataframe needs pandas: pip install pandas") from None
        if self.diagram is None:
            raise ValueError("a static solve has no loading diagram")
        return pd.DataFrame(self.diagram)


def _tqdm_progress():
    try:
        from tqdm.auto import tqdm
    except ImportError:
        raise ImportError("progress=True needs tqdm: pip install tqdm (or pass a callable)") from None
    bar = tqdm(total=1000, unit="‰ strain", leave=False)

    def update(p: dict) -> None:
        bar.n = int(1000 * min(1.0, p["strain"] / p["max_strain"]))
        bar.set_postfix(stress_mpa=f"{p['stress_pa'] / 1e6:.0f}", broken=p["broken_pairs"])
        bar.refresh()

    return update, bar


def run(
    scene: Scene = None,
    sets: Optional[Sequence[str]] = None,
    *,
    threads: Optional[int] = None,
    progress: Union[None, bool, Callable[[dict], Optional[bool]]] = None,
) -> Result:
    """Runs a scene's solver, as ``mca run`` does, and returns its :class:`Result`.

    ``progress``: a callable receiving a dict (step, time_s, strain, max_strain, stress_pa,
    peak_stress_pa, broken_pairs, wall_s) every ``output.progress_every_steps`` steps; return
    False from it to stop the run (the result is then marked incomplete). ``True`` shows a tqdm
    bar. An exception raised by the callable stops the run and is raised again here.

    Ctrl-C stops the run after the current step; the result of what was computed is returned
    with ``complete`` False and ``stop_reason`` "cancelled", and a warning says so.
    """
    text, source = _scene_text(scene)
    if threads is not None and (not isinstance(threads, int) or isinstance(threads, bool) or threads < 0):
        raise InputError(f"threads = {threads!r}: must be an integer >= 0 (0: every core), as engine.threads")
    bar = None
    if progress is True:
        progress, bar = _tqdm_progress()
    elif progress is False:
        progress = None
    elif progress is not None and not callable(progress):
        raise InputError("progress: a callable, True (a tqdm bar) or None")
    try:
        summary_text, diagram, stopped_by = _native.run(text, source, _sets(sets), threads, progress)
    finally:
        if bar is not None:
            bar.close()
    result = Result(summary=json.loads(summary_text), diagram=diagram)
    if stopped_by == "interrupt":
        warnings.warn(
            f"interrupted at step {result.summary.get('steps')}: the result holds what was "
            "computed and is marked incomplete",
            RuntimeWarning,
            stacklevel=2,
        )
    return result


def clusters(edges, occupied) -> tuple[np.ndarray, np.ndarray]:
    """Clusters of the occupied sites of a graph.

    ``edges``: (m, 2) integer site ids; ``occupied``: one bool per site (its length is the number
    of sites). Returns ``(labels, sizes)``: the cluster id of each site (-1 when unoccupied) and
    the size of each cluster id. Only occupied-occupied edges join.
    """
    edges = np.ascontiguousarray(np.asarray(edges, dtype=np.int64).reshape(-1, 2))
    occupied = np.ascontiguousarray(np.asarray(occupied, dtype=bool).ravel())
    return _native.clusters(edges, occupied)


def percolation_threshold(lattice: str = "fcc", size: int = 16, trials: int = 10000, seed: int = 1) -> dict:
    """The site-percolation threshold of a built-in lattice (square, triangular, sc, bcc, fcc),
    as ``mca percolation threshold`` estimates it: a dict with pc, pc_stderr, published_pc."""
    return _native.percolation_threshold(lattice, int(size), int(trials), int(seed))


def _params(params) -> list:
    if params is None:
        return []
    if isinstance(params, Mapping):
        return [(str(k), float(v)) for k, v in params.items()]
    return [(str(k), float(v)) for k, v in params]


def _floats(values, name: str) -> list:
    a = np.asarray(values, dtype=float).ravel()
    return a.tolist()


def fit_law(law: str, x, y, *, sigma=None, log: bool = False, fit_y0: bool = False, y0: float = 1.0, params=None) -> dict:
    """Fits a porosity law by name (power = Eq. 15, shifted-power = Eq. 16, exp, eq17 = Eq. 17),
    as ``mca fit --model``: returns names, params, stderr, covariance, correlation, rss,
    reduced_chi2, converged, warnings. ``log``: fit ln y (as the paper plots log E/E0)."""
    return _native.fit_law(
        law,
        _floats(x, "x"),
        _floats(y, "y"),
        None if sigma is None else _floats(sigma, "sigma"),
        bool(log),
        bool(fit_y0),
        float(y0),
        _params(params),
    )


def fit_expr(expr: str, x, y, params, *, sigma=None, log: bool = False) -> dict:
    """Fits a user formula in x and named parameters, e.g. ``"b1*(1-exp(-b2*x))"``, from the
    starting values ``params`` (a dict), as ``mca fit --expr``."""
    return _native.fit_expr(
        expr,
        _floats(x, "x"),
        _floats(y, "y"),
        _params(params),
        None if sigma is None else _floats(sigma, "sigma"),
        bool(log),
    )

"""The Python package against what the command line computes and says: every exposed function,
bad input (an InputError naming the key, the CLI's message), runs stopped from Python."""

import json
import math
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

import mcasim

ROOT = Path(__file__).resolve().parents[4]
MCA = os.environ.get("MCA_BIN")

# a solid 3 x 3 x 4 d brick to 0.3 % strain at 2 m/s: a fraction of a second
TINY = [
    "sample.base=3",
    "sample.height=4",
    "sample.porosity=0",
    "loading.max_strain=0.003",
    "loading.velocity_m_s=2",
]
# a porous brick to fracture: about a second
POROUS = {
    "sample": {"diameter_m": 1e-6, "base": 6, "height": 9, "porosity": 0.2, "seed": 1},
    "material": {"young_modulus_pa": 80e9, "poisson_ratio": 0.3, "density_kg_m3": 6000, "strength_pa": 2e9},
    "loading": {"max_strain": 0.06, "velocity_m_s": 1.0},
    "engine": {"friction": 0},
}


def mca_json(args, tmp_path):
    """The summary the `mca` binary writes for the same scene."""
    assert MCA, "MCA_BIN names the mca binary the package is compared with"
    out = tmp_path / "cli"
    subprocess.run([MCA, *args, "--out", str(out), "--json"], check=True, capture_output=True)
    return json.loads((out / "summary.json").read_text())


def same_figures(a, b):
    """Two summaries agree in every figure (not in wall time, host, timestamps, source)."""
    machine = {"wall_s", "automaton_steps_per_s", "stage_seconds", "host", "written_utc", "scene_source"}
    fa = {k: v for k, v in a.items() if k not in machine}
    fb = {k: v for k, v in b.items() if k not in machine}
    assert fa == fb


def test_sample_arrays_match_the_cli_sample(tmp_path):
    s = mcasim.build_sample(None, TINY + ["sample.porosity=0.2", "sample.seed=4"])
    assert s.positions.shape == (s.n_automata, 3) and s.positions.dtype == np.float64
    assert s.pairs.shape == (s.n_pairs, 2)
    assert np.all(s.pairs[:, 0] < s.pairs[:, 1]) and s.pairs.max() < s.n_automata
    assert len(s.bottom) > 0 and len(s.top) > 0
    # the same report as the summary of `mca run` on the same scene
    cli = mca_json(["run", "--threads", "1", *sum((["--set", x] for x in TINY + ["sample.porosity=0.2", "sample.seed=4"]), [])], tmp_path)
    assert s.report == cli["sample"]
    assert s.n_automata == cli["n_automata"] and s.n_pairs == cli["n_pairs"]
    # fcc nearest neighbours: every pair is one diameter long
    d = np.linalg.norm(s.positions[s.pairs[:, 1]] - s.positions[s.pairs[:, 0]], axis=1)
    assert np.allclose(d, 1e-6, rtol=1e-12)


def test_scene_as_dict_text_or_path_means_the_same():
    text = mcasim.default_scene()
    a = mcasim.build_sample(text, TINY)
    b = mcasim.build_sample(ROOT / "configs" / "default.toml", TINY)
    c = mcasim.build_sample(None, TINY)
    # the default scene as a dict (as tomllib reads it) and back: the same scene
    d = mcasim.build_sample(tomllib.loads(text), TINY)
    for other in (b, c, d):
        assert np.array_equal(a.positions, other.positions)
        assert np.array_equal(a.pairs, other.pairs)
        assert a.report == other.report


def test_explicit_run_is_the_cli_run_bit_for_bit(tmp_path):
    r = mcasim.run(None, TINY, threads=1)
    assert r.complete and r.stop_reason == "max_strain"
    cli = mca_json(["run", "--threads", "1", *sum((["--set", x] for x in TINY), [])], tmp_path)
    same_figures(r.summary, cli)
    # the diagram: every column of diagram.csv, the same numbers
    rows = np.genfromtxt(tmp_path / "cli" / "diagram.csv", delimiter=",", names=True)
    assert set(r.diagram) == set(rows.dtype.names)
    for name in rows.dtype.names:
        assert np.array_equal(r.diagram[name].astype(float), rows[name]), name
    assert r["e_eff_pa"] == cli["e_eff_pa"]


def test_static_solve_and_dataframe():
    r = mcasim.run(None, TINY + ["run.solver=static"])
    assert r.complete and r.diagram is None
    assert 0 < r["e_eff_rel"] < 1.2
    with pytest.raises(ValueError):
        r.to_dataframe()
    pd = pytest.importorskip("pandas")
    df = mcasim.run(None, TINY).to_dataframe()
    assert isinstance(df, pd.DataFrame) and list(df.columns)[:3] == ["step", "time_s", "strain"]


def test_bad_input_names_the_key_with_the_cli_message(tmp_path):
    with pytest.raises(mcasim.InputError) as e:
        mcasim.run(None, ["loading.max_strain=0.7"])
    assert "loading.max_strain" in str(e.value) and "(0, 0.5)" in str(e.value)
    assert isinstance(e.value, ValueError)
    cli = subprocess.run([MCA, "run", "--set", "loading.max_strain=0.7", "--out", str(tmp_path / "x")], capture_output=True, text=True)
    assert cli.returncode == 2
    assert str(e.value) in cli.stderr
    with pytest.raises(mcasim.InputError, match="sample.packing"):
        mcasim.build_sample({"sample": {"packing": "hcp"}})
    with pytest.raises(mcasim.InputError, match="unknown"):
        mcasim.run({"sampel": {"base": 3}})
    with pytest.raises(mcasim.InputError, match="malformed TOML"):
        mcasim.run("[sample\nbase = 3\n")
    with pytest.raises(mcasim.InputError, match="engine.threads"):
        mcasim.run(None, TINY, threads=2000)
    with pytest.raises(mcasim.InputError, match="threads"):
        mcasim.run(None, TINY, threads=-1)
    with pytest.raises(mcasim.InputError):
        mcasim.run(None, TINY, progress=42)


def test_progress_callback_sees_the_run_and_false_stops_it():
    seen = []

    def every(p):
        seen.append(p)

    r = mcasim.run(POROUS, ["output.progress_every_steps=100"], progress=every)
    assert r.complete
    assert len(seen) >= 5
    assert [p["step"] for p in seen] == sorted(p["step"] for p in seen)
    assert set(seen[0]) >= {"step", "strain", "stress_pa", "broken_pairs", "wall_s"}

    stopped = mcasim.run(POROUS, ["output.progress_every_steps=100"], progress=lambda p: p["step"] < 500)
    assert not stopped.complete and stopped.stop_reason == "cancelled"
    assert stopped.summary["steps"] == 500
    # what it computed is there: the rows up to the stop, the same as the full run's
    n = len(stopped.diagram["step"])
    assert n > 0 and np.array_equal(stopped.diagram["stress_pa"], r.diagram["stress_pa"][:n])
    assert stopped.summary["strength_pa"] is None  # an interrupted run claims no strength


def test_an_exception_in_the_callback_stops_the_run_and_is_raised():
    class Boom(Exception):
        pass

    def fail(p):
        raise Boom("from the callback")

    with pytest.raises(Boom):
        mcasim.run(POROUS, ["output.progress_every_steps=100"], progress=fail)


def test_ctrl_c_returns_what_was_computed_marked_incomplete():
    # SIGINT to this process while the run holds no GIL: Python's handler flags it, the run's
    # observer sees the flag within its check interval and stops
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    t = time.monotonic()
    with pytest.warns(RuntimeWarning, match="interrupted"):
        r = mcasim.run(POROUS, ["loading.velocity_m_s=0.1", "loading.max_steps=100000000"])
    timer.join()
    assert time.monotonic() - t < 10
    assert not r.complete and r.stop_reason == "cancelled"
    assert len(r.diagram["step"]) > 0


def test_the_gil_is_released_during_a_run():
    ticks = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.01)

    th = threading.Thread(target=ticker)
    th.start()
    r = mcasim.run(POROUS)
    stop.set()
    th.join()
    assert r.complete
    # a held GIL would starve the ticker for the whole run (about a second)
    assert len(ticks) > 20


def test_clusters_on_a_users_graph():
    # a path 0-1-2, an isolated 3, a pair 4-5, and 6 unoccupied between 5 and 7
    edges = np.array([[0, 1], [1, 2], [4, 5], [5, 6], [6, 7]])
    occupied = np.array([True, True, True, True, True, True, False, True])
    labels, sizes = mcasim.clusters(edges, occupied)
    assert labels[6] == -1
    assert labels[0] == labels[1] == labels[2]
    assert len({labels[0], labels[3], labels[4], labels[7]}) == 4
    assert labels[4] == labels[5]
    assert sorted(sizes.tolist()) == [1, 1, 2, 3]
    with pytest.raises(mcasim.InputError, match="edges"):
        mcasim.clusters(np.array([[0, 9]]), occupied)


def test_percolation_threshold_of_fcc():
    r = mcasim.percolation_threshold("fcc", size=8, trials=400, seed=1)
    # the published fcc threshold, within 5 standard errors and 0.01 (a small, quick estimate)
    assert abs(r["pc"] - r["published_pc"]) < max(5 * r["pc_stderr"], 0.01)
    assert r["published_pc"] == pytest.approx(0.19923517)
    with pytest.raises(mcasim.InputError, match="lattice"):
        mcasim.percolation_threshold("hexagonal")
    with pytest.raises(mcasim.InputError, match="trials"):
        mcasim.percolation_threshold("fcc", size=8, trials=1)


def test_fits_recover_known_parameters_as_the_cli_does(tmp_path):
    c = np.linspace(0.0, 0.5, 11)
    y = (1 - c / 0.7213) ** 1.9026
    f = mcasim.fit_law("power", c, y, log=True)
    assert f["converged"] and f["names"] == ["Cmax", "m"]
    # exact data: the parameters come back to the precision of the solver
    assert f["params"] == pytest.approx([0.7213, 1.9026], rel=1e-8)
    assert f["covariance"].shape == (2, 2)
    # the same numbers as `mca fit`
    data = tmp_path / "d.csv"
    data.write_text("c,y\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(c, y)))
    cli = json.loads(subprocess.run([MCA, "fit", str(data), "--model", "power", "--log", "--json"], check=True, capture_output=True, text=True).stdout)
    assert f["params"].tolist() == [cli["params"][n] for n in f["names"]]

    g = mcasim.fit_expr("b1*(1-exp(-b2*x))", c, 2.0 * (1 - np.exp(-3.0 * c)), {"b1": 1.0, "b2": 1.0})
    assert g["params"] == pytest.approx([2.0, 3.0], rel=1e-8)
    with pytest.raises(mcasim.InputError, match="b2"):
        mcasim.fit_expr("b1*(1-exp(-b2*x))", c, y, {"b1": 1.0})
    with pytest.raises(mcasim.InputError, match="law"):
        mcasim.fit_law("cubic", c, y)
    with pytest.raises(mcasim.InputError, match="no parameter"):
        mcasim.fit_law("power", c, y, params={"k": 1.0})


def test_fig9_example_gives_the_numbers_of_cargo_xtask(tmp_path):
    """examples/python/fig9_quick.py against `cargo xtask reproduce-fig9` on the same preset:
    the same points and fitted parameters to 1e-12 (the same runs, sums and fits; the only
    allowance is for a last-bit difference in a library's float formatting)."""
    xtask = os.environ.get("XTASK_BIN")
    assert xtask, "XTASK_BIN names the xtask binary the example is compared with"
    preset = os.environ.get("FIG9_PRESET", "quick")
    out = tmp_path / "xtask"
    subprocess.run([xtask, "reproduce-fig9", "--preset", preset, "--out", str(out)], cwd=ROOT, check=True, capture_output=True)
    ref = json.loads((out / "fits.json").read_text())
    mine = tmp_path / "example.json"
    subprocess.run(
        [os.sys.executable, str(ROOT / "examples" / "python" / "fig9_quick.py"), "--preset", preset, "--json", str(mine)],
        cwd=ROOT,
        check=True,
        capture_output=True,
    )
    ex = json.loads(mine.read_text())
    assert len(ex["points"]) == len(ref["points"])
    for a, b in zip(ex["points"], ref["points"]):
        assert a["porosity"] == b["porosity"] and a["n"] == b["n"]
        assert a["mean"] == pytest.approx(b["mean"], rel=1e-12, abs=0)
        assert a["sd"] == pytest.approx(b["sd"], rel=1e-12, abs=1e-15)
    keys = {"power": "power_c_le_0.5", "exp": "exp_c_le_0.2", "shifted-power": "shifted_power_0.2_0.65"}
    compared = 0
    for law, key in keys.items():
        ours = ref["fits"][key]["ours"]
        if ours is None:
            assert "error" in ex["fits"][law], law
            continue
        for name, value in ours["params"].items():
            assert ex["fits"][law]["params"][name] == pytest.approx(value, rel=1e-12, abs=0), (law, name)
            compared += 1
    assert compared > 0, "no fit to compare"

"""snsgrasp.tune: in-process, over thread and process pools and over a Dask
LocalCluster the result is the same bit for bit; with ``out`` the CLI's
files are written; bad input is a ValueError naming it."""

import inspect
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import pytest

import snsgrasp

# Fit tau_grasp of the velocity controller: 2 generations of 2 candidates,
# each 2 short trials (a 300 g and a 700 g box) on the sim path.
TINY = dict(
    controller="velocity",
    fit=["tau_grasp"],
    budget=4,
    popsize=2,
    trials_per_eval=2,
    max_time=6.0,
    masses_g=[300, 700],
)


def _same(a, b):
    """The same result: best parameters, objective and every evaluation (the
    rows' floats compared exactly)."""
    assert a.best_params == b.best_params
    assert a.objective == b.objective
    assert a.best == b.best
    assert a.evals == b.evals


@pytest.fixture(scope="module")
def here(tmp_path_factory):
    return snsgrasp.tune(**TINY, out=tmp_path_factory.mktemp("tune") / "here")


def test_in_process_finds_the_best_of_its_evaluations(here):
    assert len(here.evals) == 4
    assert [(r["generation"], r["index"]) for r in here.evals] == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert set(here.best_params) == {"tau_grasp"}
    assert 0.5 <= here.best_params["tau_grasp"] <= 10.0
    assert here.objective == max(r["objective"] for r in here.evals)
    assert here.report["finished"] and here.report["evaluations"] == 4
    # The search moved: the candidates differ.
    assert len({r["tau_grasp"] for r in here.evals}) == 4
    # params.toml holds the best value.
    assert f"tau_grasp = {here.best_params['tau_grasp']!r}" in here.params_toml
    # Without out nothing is written, and the result is the same.
    _same(here, snsgrasp.tune(**TINY, threads=1))


def test_the_files_are_the_clis(tmp_path, cli):
    py = tmp_path / "py"
    snsgrasp.tune(**TINY, out=py, executor=ThreadPoolExecutor(2))
    code, _, err = cli(
        "tune", "--controller", "velocity", "--fit", "tau_grasp", "--budget", 4, "--popsize", 2,
        "--trials-per-eval", 2, "--max-time", 6, "--masses-g", "300,700", "--out", tmp_path / "cli",
    )
    assert code == 0, err
    for name in ["evals.csv", "params.toml", "convergence.svg", "tune.json"]:
        assert (py / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    report = json.loads((py / "report.json").read_text())
    assert report["best"] == json.loads((tmp_path / "cli" / "report.json").read_text())["best"]


def test_thread_and_process_pools_equal_in_process(here):
    with ThreadPoolExecutor(max_workers=2) as ex:
        _same(here, snsgrasp.tune(**TINY, executor=ex))
    # spawn, not fork: a child forked from a process whose rayon threads run
    # would wait on threads it does not have (docs/python.md).
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=spawn) as ex:
        _same(here, snsgrasp.tune(**TINY, executor=ex))


def test_a_dask_local_cluster_equals_in_process(here):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        _same(here, snsgrasp.tune(**TINY, executor=client.get_executor()))


def test_an_executor_run_resumes_from_the_journal(here, tmp_path):
    # A session stopped after one result, resumed by tune with an executor.
    spec = snsgrasp.tuning.tune_spec(**{k: v for k, v in TINY.items()})
    s = snsgrasp._core.TuneSession(spec, str(tmp_path))
    i, c = s.pending()[0]
    s.put(i, snsgrasp._core.tune_eval(spec, c))
    del s
    with ThreadPoolExecutor(2) as ex:
        r = snsgrasp.tune(**TINY, out=tmp_path, executor=ex)
    _same(here, r)
    assert (r.report["resumed"], r.report["ran"]) == (1, 3)
    assert not (tmp_path / "evals.journal.csv").exists()


def test_tune_takes_every_option_of_tune_spec_by_name():
    tune = inspect.signature(snsgrasp.tune).parameters
    spec = inspect.signature(snsgrasp.tuning.tune_spec).parameters
    assert list(tune)[:3] == ["controller", "fit", "budget"]
    assert list(tune)[-3:] == ["out", "executor", "threads"]
    assert tune["budget"].default is inspect.Parameter.empty
    for name, p in spec.items():
        if name != "budget":
            assert tune[name].default == p.default, name
    with pytest.raises(TypeError, match=r"^tune\(\) got an unexpected keyword argument 'sigma'$"):
        snsgrasp.tune("velocity", "tau_grasp", budget=4, sigma=0.5)


def test_bad_input_is_a_value_error_naming_it(tmp_path):
    with pytest.raises(ValueError, match=r"--fit|fit") as e:
        snsgrasp.tune("velocity", "tau_grasps", budget=4, out=tmp_path / "x")
    assert "tau_grasps" in str(e.value)
    assert not (tmp_path / "x").exists()
    with pytest.raises(ValueError, match=r"far_m.*not a tunable parameter"):
        snsgrasp.tune("velocity", ["far_m"], budget=4)
    with pytest.raises(ValueError, match=r"budget 0"):
        snsgrasp.tune(**{**TINY, "budget": 0})
    with pytest.raises(ValueError, match=r"unknown scene parameter jaw_frictio"):
        snsgrasp.tune(**TINY, scene_set={"jaw_frictio": 0.3})
    with pytest.raises(ValueError, match=r'params\["k"\]'):
        snsgrasp.tune(**TINY, params={"k": -5})
    with pytest.raises(ValueError, match=r"executor = 3"):
        snsgrasp.tune(**TINY, executor=3)
    with pytest.raises(ValueError, match=r"spec"):
        snsgrasp._core.tune_eval("not = [toml", [1.0])
    spec = snsgrasp.tuning.tune_spec(**TINY)
    with pytest.raises(ValueError, match=r"outside its range"):
        snsgrasp._core.tune_eval(spec, [100.0])
    s = snsgrasp._core.TuneSession(spec)
    with pytest.raises(ValueError, match=r"result\[\"objective\"\]"):
        s.put(0, {})
    with pytest.raises(ValueError, match=r"not pending"):
        s.put(5, snsgrasp._core.tune_eval(spec, s.pending()[0][1]))

"""snsgrasp.calibrate: an executor gives the in-process result; bad input
is refused by name."""

import concurrent.futures as cf
import multiprocessing

import pytest

import snsgrasp


@pytest.fixture(scope="module")
def runs(cli, tmp_path_factory):
    """Two short lockstep trials (k=29 and k=0) of the hardware scene, logged
    by the virtual rig: their rig run folders."""
    out = tmp_path_factory.mktemp("logged") / "exp"
    code, _, err = cli(
        "rig", "experiment", "--rig", "virtual", "--trials", "1", "--time-scale", "100",
        "--set", "max_time_s=20", "--out", out,
    )
    assert code == 0, err
    return sorted(str(p) for p in (out / "trials").iterdir())


def test_an_executor_gives_the_in_process_result(runs, tmp_path):
    kw = dict(fit=["muscle_tau_s"], seed=4, budget=29)
    here = snsgrasp.calibrate(runs, out=tmp_path / "here", **kw)
    with cf.ThreadPoolExecutor(2) as ex:
        threads = snsgrasp.calibrate(runs, executor=ex, **kw)
    # spawn, not fork: a forked child of a process whose rayon threads ran
    # waits for threads it does not have (docs/python.md).
    with cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        procs = snsgrasp.calibrate(runs, executor=ex, **kw)
    for other in (threads, procs):
        assert other["parameters"] == here["parameters"]
        assert other["objective_after"] == here["objective_after"]
        assert other["evaluations"] == here["evaluations"]
    assert here["objective_after"] <= here["objective_before"]
    assert [p["name"] for p in here["parameters"]] == kw["fit"]
    for f in ("scene.toml", "report.json", "fit.png", "fit.svg"):
        assert (tmp_path / "here" / f).is_file()


def test_bad_input_is_refused_by_name(runs, tmp_path):
    with pytest.raises(ValueError, match=r"fit = gravity: is not a scene parameter that can be fitted"):
        snsgrasp.calibrate(runs, fit="gravity")
    with pytest.raises(ValueError, match=r"fit = box_x_m: is fixed in a calibration"):
        snsgrasp.calibrate(runs, fit=["box_x_m"])
    with pytest.raises(ValueError, match=r"not a finished `rig run` folder: no ticks.csv"):
        snsgrasp.calibrate([tmp_path], fit="jaw_friction")
    with pytest.raises(ValueError, match=r"budget = 0"):
        snsgrasp.calibrate(runs, fit="jaw_friction", budget=0)
    with pytest.raises(ValueError, match=r"seed = -1"):
        snsgrasp.calibrate(runs, fit="jaw_friction", seed=-1)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(ValueError, match=r"out exists and is not empty"):
        snsgrasp.calibrate(runs, fit="jaw_friction", out=tmp_path / "full")

import json

import numpy as np
import pytest

import snsgrasp
from snsgrasp import _core
from conftest import python_error

gym = pytest.importorskip("gymnasium")


def test_check_env_passes():
    from gymnasium.utils.env_checker import check_env

    env = snsgrasp.GraspEnv(mass_kg=0.1)
    check_env(env, skip_render_check=True)
    check_env(snsgrasp.GraspEnv(mass_kg=0.1, render_mode="rgb_array"))
    assert env.observation_space.shape == (len(env.observation_names),)


def test_registered_id_and_determinism():
    env = gym.make(snsgrasp.ENV_ID, mass_kg=0.2)
    assert env.unwrapped.params["object_mass_kg"] == 0.2
    a = np.array([0.0, 0.0, -0.05, 0.01])
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=3)
        for _ in range(30):
            obs, reward, terminated, truncated, info = env.step(a)
        runs.append(obs)
    assert np.array_equal(runs[0], runs[1])
    names = env.unwrapped.observation_names
    z = obs[names.index("gantry_m[2]")]
    assert -0.05 < z < 0.0  # moving down toward the set-point at the speed limit


def test_scene_arguments_are_checked():
    with pytest.raises(ValueError, match="unknown scene parameter \"mass\""):
        snsgrasp.GraspEnv(mass=0.1)
    with pytest.raises(ValueError, match="mass_kg = -1: must be > 0 kg"):
        snsgrasp.GraspEnv(mass_kg=-1.0)
    # The names --scene-set takes, refused with the name, the value and the limit.
    with pytest.raises(ValueError, match="invalid box_x_m = 0.1: must be < 0.0912 m"):
        snsgrasp.GraspEnv(box_x_m=0.1)
    with pytest.raises(ValueError, match="unknown scene parameter \"object_size_m\""):
        snsgrasp.GraspEnv(object_size_m=[0.05, 0.05, 0.05])
    env = snsgrasp.GraspEnv(scene={"box_x_m": 0.05}, object_friction=0.3)
    assert env.params["object_size_m"][0] == 0.05 and env.params["object_friction"] == 0.3


def test_position_trial_of_a_light_box_succeeds(tmp_path):
    t = snsgrasp.trial("position", 0.1, seed=0, out=tmp_path)
    assert t.summary["success"] is True
    assert t.summary["attempts"] >= 1
    assert t.summary["final_distance_m"] < 0.02
    steps = len(t.trace["time_s"])
    assert t.inputs.shape == (steps, 12) and len(t.input_names) == 12
    assert t.neurons.shape == (steps, len(t.neuron_names))
    assert isinstance(t.trace["force_1_n"], np.ndarray)
    # The files are the CLI's, and agree with what was returned.
    assert json.loads((tmp_path / "summary.json").read_text()) == t.summary
    for f in ("trace.csv", "inputs.csv", "neurons.csv", "trial.png"):
        assert (tmp_path / f).exists()
    # The peak force reported is the max of 5-step medians of the trace.
    total = t.trace["force_1_n"] + t.trace["force_2_n"] + t.trace["force_3_n"]
    assert t.summary["max_force_n"] <= total.max() + 1e-12


def test_trial_arguments_raise_the_cli_message(cli, tmp_path):
    cases = [
        (("position", -1.0), {}, ["--controller", "position", "--mass=-1"]),
        (("gripper", 0.1), {}, ["--controller", "gripper", "--mass", "0.1"]),
        (("position", 0.1), {"params": {"nope": 1.0}}, ["--controller", "position", "--mass", "0.1", "--set", "nope=1.0"]),
        (("position", 0.1), {"params": {"k": -2}}, ["--controller", "position", "--mass", "0.1", "--set=k=-2"]),
        (("position", 0.1), {"noise": -0.1}, ["--controller", "position", "--mass", "0.1", "--noise=-0.1"]),
    ]
    for args, kwargs, flags in cases:
        code, _, err = cli("trial", *flags, "--out", tmp_path / "t")
        assert code == 2, err
        with pytest.raises(ValueError) as e:
            snsgrasp.trial(*args, **kwargs)
        # The CLI's refusal, with the flags named as Python's arguments.
        assert str(e.value) == python_error(err)
        assert "--" not in str(e.value)


def test_experiment_rows_and_files(tmp_path):
    rows = snsgrasp.experiment(tmp_path / "exp", controllers=["position"], reps=1, objects=1, seed=2, threads=1)
    assert len(rows) == 11
    assert {r["controller"] for r in rows} == {"position"}
    assert [r["heavy_fraction"] for r in rows] == pytest.approx([g / 10 for g in range(11)])
    for f in ("trials.csv", "summary.csv", "table1.md", "manifest.json"):
        assert (tmp_path / "exp" / f).exists()
    pandas = pytest.importorskip("pandas")
    df = pandas.DataFrame(rows)
    assert len(df) == 11 and df["success"].sum() == sum(r["success"] for r in rows)
    assert df["mass_kg"].between(0.05, 1.0).all()
    with pytest.raises(ValueError, match="unknown controller"):
        snsgrasp.experiment(controllers="nobody", reps=1, objects=1)


def test_experiment_options_raise_the_cli_message(cli, tmp_path):
    # One reader of the options (lab's ExperimentOptions) for both: the same refusals.
    net = tmp_path / "net.toml"
    net.write_text('dt = 0.01\n[[neuron]]\nname = "a"\ntau = 0.1\n')
    cases = [
        (["--scene-set", "bogus=1.0"], dict(scene={"bogus": 1.0})),
        (["--scene-set", "object_friction=-1.0"], dict(scene={"object_friction": -1.0})),
        (["--set", "k=-5.0"], dict(params={"k": -5.0})),
        (["--threads", "2000"], dict(threads=2000)),
        (["--shard", "3/2"], dict(shard=(3, 2))),
        (["--network", f"modulated={net}"], dict(networks={"modulated": net})),
        (["--network", f"modulated={tmp_path / 'none.toml'}"], dict(networks={"modulated": tmp_path / "none.toml"})),
    ]
    for args, kwargs in cases:
        code, _, err = cli("experiment", "--reps", "1", "--objects", "1", *args, "--out", tmp_path / "cli")
        assert code == 2, err
        with pytest.raises(ValueError) as e:
            snsgrasp.experiment(tmp_path / "py", reps=1, objects=1, **kwargs)
        assert str(e.value) == python_error(err)
        assert "--" not in str(e.value)
    assert not (tmp_path / "py").exists()

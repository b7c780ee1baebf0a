"""Python as Python users expect: parameter settings in every form, messages
in Python's terms, actions refused rather than silently clamped, Gymnasium's
rendering and docstrings, every public name exported and stubbed, and no
Rust panic reaching a user as PanicException."""

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest

import snsgrasp
from snsgrasp import _core

PACKAGE = Path(snsgrasp.__file__).resolve().parent
SOURCE = Path(__file__).resolve().parents[1] / "snsgrasp"

# -- parameter settings: a dict, a list of strings, one string -------------


def test_settings_forms_give_identical_networks():
    forms = [
        {"k": 8, "tau_m": 0.5},
        {"k": 8.0, "tau_m": 0.5},
        ["k=8", "tau_m=0.5"],
        ("k=8", "tau_m=0.5"),
    ]
    nets = [snsgrasp.controller_network("modulated", params=f).to_toml() for f in forms]
    nets.append(snsgrasp.controller_network("modulated", set=["k=8", "tau_m=0.5"]).to_toml())
    assert all(n == nets[0] for n in nets)
    one = snsgrasp.controller_network("modulated", set="k=8").to_toml()
    assert one == snsgrasp.controller_network("modulated", params={"k": 8}).to_toml()
    assert one == snsgrasp.controller_network("modulated", params={"k": np.float64(8.0)}).to_toml()
    assert one != snsgrasp.controller_network("modulated").to_toml()  # the setting acts
    with pytest.raises(TypeError, match="not both"):
        snsgrasp.controller_network("modulated", params={"k": 8}, set="k=8")


def test_trial_takes_every_form_alike():
    a = snsgrasp.trial("modulated", 0.3, params={"k": 2})
    b = snsgrasp.trial("modulated", 0.3, params="k=2")
    assert a.summary == b.summary
    assert np.array_equal(a.neurons, b.neurons)


BAD_SETTINGS = [
    ({"nope": 1.0}, r'"nope"'),
    ({"k": -8}, r"k = -8"),
    ({"k": float("nan")}, r"k = NaN"),
    ({"k": "8"}, r"params\[\"k\"\] = '8' is not a number"),
    ({"k": True}, r"params\[\"k\"\] = True is not a number"),
    ({"k": []}, r"params\[\"k\"\] = \[\]: needs at least one value"),
    ({3: 1.0}, r"params: key 3 is not a parameter name"),
    ("k=abc", r"params\[\"k\"\] = abc: is not a number"),
    ("k", r"params = k: must be NAME=VALUE"),
    (["k=1", 2], r"params\[1\] = 2 is not a \"name=value\" string"),
    (5, r"params = 5: give a dict"),
]


@pytest.mark.parametrize("settings,message", BAD_SETTINGS)
def test_bad_settings_are_value_errors_naming_them(settings, message):
    with pytest.raises(ValueError, match=message) as e:
        snsgrasp.controller_network("modulated", params=settings)
    assert "--" not in str(e.value)


def test_trial_and_experiment_refuse_settings_alike():
    for call in (
        lambda p: snsgrasp.trial("modulated", 0.3, params=p),
        lambda p: snsgrasp.experiment(reps=1, objects=1, controllers="modulated", params=p),
    ):
        for p in ({"k": "8"}, "k=abc", [1]):
            with pytest.raises(ValueError):
                call(p)


# -- messages in Python's terms ---------------------------------------------


def test_messages_name_python_arguments():
    with pytest.raises(ValueError, match=r"^mass_kg = -0.5 must be a positive number of kg$"):
        snsgrasp.trial("position", -0.5)
    with pytest.raises(ValueError, match=r"^threads = 2000 must be at most 1024"):
        snsgrasp.experiment(reps=1, objects=1, threads=2000)
    with pytest.raises(ValueError, match=r'^params\["k"\] = -5.0: .*k = -5 is out of range'):
        snsgrasp.experiment(reps=1, objects=1, params={"k": -5.0})
    with pytest.raises(ValueError, match=r"^out = '': give a folder"):
        snsgrasp.experiment("", reps=1, objects=1)
    with pytest.raises(ValueError, match=r"^controllers = \[\]: name at least one"):
        snsgrasp.experiment(reps=1, objects=1, controllers=[])
    with pytest.raises(ValueError, match=r"^shard = \(1,\): give"):
        snsgrasp.experiment(reps=1, objects=1, shard=(1,))


def test_python_terms_of_cli_messages():
    t = _core._python_terms
    assert t("--mass = -1 must be >= 0") == "mass_kg = -1 must be >= 0"
    assert t("--set k=-5: k = -5 is out of range") == 'params["k"] = -5: k = -5 is out of range'
    assert t("invalid experiment configuration: --scene-set bogus = 1: unknown") == (
        'invalid experiment configuration: scene["bogus"] = 1: unknown'
    )
    assert t("--lr-decay = 0 must be > 0; see --clip-grad") == "lr_decay = 0 must be > 0; see clip_grad"
    assert t("use another --out") == "use another out"
    # Not flags: inside a path or a word, or a bare "--".
    assert t("/tmp/a--b: x -- y") == "/tmp/a--b: x -- y"
    assert t('unknown controller "--x"') == 'unknown controller "--x"'
    with pytest.raises(ValueError, match='"--x"'):
        snsgrasp.controller_network("modulated", params={"--x": 1})


# -- GraspEnv: actions, rendering, docstrings -------------------------------

@pytest.fixture(scope="module")
def gym():
    return pytest.importorskip("gymnasium")


@pytest.fixture(scope="module")
def env(gym):
    e = snsgrasp.GraspEnv(mass_kg=0.2)
    e.reset(seed=0)
    return e


@pytest.mark.parametrize(
    "action,message",
    [
        ([np.nan, 0.0, -0.1, 0.0], r"^action\[0\] \(gantry x\) = nan: must be a finite number of m$"),
        ([0.0, np.inf, -0.1, 0.0], r"^action\[1\] \(gantry y\) = inf"),
        ([0.0, 0.0, 0.5, 0.0], r"^action\[2\] \(gantry z\) = 0.5 m: outside the action space \[-0.5, 0.0\] m"),
        ([0.0, 0.0, -0.1, 0.05], r"^action\[3\] \(closure\) = 0.05 m: outside the action space \[0.0, 0.028\] m"),
        ([0.0, 0.0, -0.1], r"shape \(4,\)"),
        ("abcd", r"not an array of 4 numbers"),
    ],
)
def test_bad_actions_are_value_errors(env, action, message):
    before = env.unwrapped._steps
    with pytest.raises(ValueError, match=message):
        env.step(action)
    assert env.unwrapped._steps == before  # nothing was stepped


def test_clip_action_wrapper_clamps_where_asked(gym):
    e = gym.wrappers.ClipAction(snsgrasp.GraspEnv(mass_kg=0.2))
    e.reset(seed=0)
    e.step(np.array([0.0, 0.0, 0.5, 0.05]))  # clamped by the wrapper, accepted
    with pytest.raises(ValueError, match="finite"):
        e.step(np.array([np.nan, 0.0, 0.0, 0.0]))  # NaN is refused even so


def test_render_modes(gym):
    assert snsgrasp.GraspEnv.metadata["render_modes"] == ["rgb_array"]
    assert snsgrasp.GraspEnv().render() is None
    with pytest.raises(ValueError, match="render_mode = 'human'"):
        snsgrasp.GraspEnv(render_mode="human")
    e = gym.make(snsgrasp.ENV_ID, mass_kg=0.2, render_mode="rgb_array")
    e.reset(seed=1)
    first = e.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    box = np.all(first == (0x00, 0x72, 0xB2), axis=2)
    assert box.any()  # the box is drawn, in both views
    cols = np.nonzero(box.any(axis=0))[0]
    assert cols.min() < first.shape[1] // 2 < cols.max()
    for _ in range(120):
        e.step(np.array([0.1, 0.0, 0.0, 0.0]))
    moved = e.render()
    assert moved.shape == first.shape and not np.array_equal(moved, first)
    e.reset(seed=1)
    assert np.array_equal(e.render(), first)  # drawn from the state alone


def test_public_methods_have_docstrings(gym):
    cls = snsgrasp.GraspEnv
    for name in ("reset", "step", "render"):
        doc = inspect.getdoc(getattr(cls, name))
        assert doc and len(doc) > 80, name
    assert "terminated, truncated, info" in inspect.getdoc(cls.step)
    assert "(observation, info)" in inspect.getdoc(cls.reset)
    for name in snsgrasp.__all__:
        obj = getattr(snsgrasp, name)
        if callable(obj):
            assert inspect.getdoc(obj), name
            for m, f in inspect.getmembers(obj if inspect.isclass(obj) else None):
                if not m.startswith("_") and callable(f) and inspect.isclass(obj):
                    assert inspect.getdoc(f), f"{name}.{m}"


# -- exports ----------------------------------------------------------------


def _stub_names(path: Path):
    names, listed = set(), None
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.ImportFrom):
            names |= {a.asname or a.name for a in node.names}
        elif isinstance(node, ast.AnnAssign):
            names.add(node.target.id)
        elif isinstance(node, ast.Assign) and node.targets[0].id == "__all__":
            listed = ast.literal_eval(node.value)
    return names, listed


def test_all_dir_and_stub_agree(gym):
    public = {n for n in dir(snsgrasp) if not n.startswith("_")} | {"__version__"}
    modules = {n for n in public if inspect.ismodule(getattr(snsgrasp, n))}
    assert set(snsgrasp.__all__) == public - modules
    assert "GraspEnv" in dir(snsgrasp)
    stub, stub_all = _stub_names(SOURCE / "__init__.pyi")
    assert stub == set(snsgrasp.__all__)
    assert stub_all == snsgrasp.__all__
    core_stub = ast.parse((SOURCE / "_core.pyi").read_text())
    stubbed = {n.name for n in core_stub.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    real = {n for n in dir(_core) if not n.startswith("__")} - {"__version__"}
    assert stubbed == real


# -- no PanicException ------------------------------------------------------


def test_a_rust_panic_is_a_runtime_error():
    with pytest.raises(RuntimeError, match=r"boom.*this is a bug, please report") as e:
        _core._panic_for_test("boom")
    assert isinstance(e.value, Exception)
    assert type(e.value).__name__ == "RuntimeError"
    assert len(snsgrasp.random_network(5)) == 5  # and the module still works


def test_the_core_scene_refuses_non_finite_set_points():
    e = _core.Env("{}")
    e.reset(0)
    with pytest.raises(ValueError, match=r"^z = NaN: must be a finite number of m$"):
        e.step(0.0, 0.0, float("nan"), 0.0)

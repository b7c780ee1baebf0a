"""The controller's inputs come in one order: pnp::INPUTS, the columns of a
trial's inputs.csv, in the compiled network and in its exported file."""

import snsgrasp

INPUTS = ["gx", "gy", "gz", "ox", "oy", "oz", "tx", "ty", "tz", "F1", "F2", "F3"]


def test_the_inputs_are_in_one_order_everywhere(tmp_path):
    t = snsgrasp.trial("position", 0.1, seed=0, out=tmp_path)
    header = (tmp_path / "inputs.csv").read_text().splitlines()[0].split(",")
    assert header == ["step"] + INPUTS
    assert list(t.input_names) == INPUTS
    for controller in ["position", "velocity", "modulated"]:
        net = snsgrasp.controller_network(controller)
        assert list(net.input_names) == INPUTS, controller
        again = snsgrasp.Network.from_toml_str(net.to_toml(), dt=1 / 240)
        assert list(again.input_names) == INPUTS, controller

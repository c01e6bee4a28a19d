"""An exported network as an ONNX graph, built node by node from its arrays (no torch needed):
normalisation, the layers, the output activation and the torque scale. Needs the ``onnx`` package."""

from __future__ import annotations

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

#: Operator set of the graph (ONNX's opset 17: Clip takes its bounds as inputs).
OPSET = 17


def network_onnx(network, residual_limit_nm: float) -> bytes:
    """``network`` (``controller_file.Network``) as a serialised ONNX model: input ``observation``
    (batch x inputs, float32), output ``residual_torque_nm`` (batch x 3, float32)."""
    inits, nodes = [], []

    def const(name: str, value) -> str:
        inits.append(numpy_helper.from_array(np.asarray(value, dtype=np.float32), name))
        return name

    x = "observation"
    if network.obs_mean is not None:
        nodes += [
            helper.make_node("Sub", [x, const("obs_mean", network.obs_mean)], ["centred"]),
            helper.make_node("Div", ["centred", const("obs_std", network.obs_std)], ["scaled"]),
            helper.make_node(
                "Clip", ["scaled", const("clip_lo", -network.clip_obs), const("clip_hi", network.clip_obs)], ["x0"]
            ),
        ]
        x = "x0"
    last = len(network.weights) - 1
    for k, (w, b) in enumerate(zip(network.weights, network.biases, strict=True)):
        nodes += [
            helper.make_node("MatMul", [x, const(f"w{k}", w)], [f"m{k}"]),
            helper.make_node("Add", [f"m{k}", const(f"b{k}", b)], [f"z{k}"]),
        ]
        act = network.output if k == last else network.hidden
        x = f"z{k}"
        if act != "none":
            nodes.append(helper.make_node({"relu": "Relu", "tanh": "Tanh"}[act], [x], [f"h{k}"]))
            x = f"h{k}"
    nodes += [
        helper.make_node("Clip", [x, const("act_lo", -1.0), const("act_hi", 1.0)], ["action"]),
        helper.make_node("Mul", ["action", const("limit_nm", residual_limit_nm)], ["residual_torque_nm"]),
    ]
    n_in, n_out = network.weights[0].shape[0], network.weights[-1].shape[1]
    graph = helper.make_graph(
        nodes,
        "delta_gym_residual",
        [helper.make_tensor_value_info("observation", TensorProto.FLOAT, ["batch", n_in])],
        [helper.make_tensor_value_info("residual_torque_nm", TensorProto.FLOAT, ["batch", n_out])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="delta_gym")
    model.ir_version = 8
    onnx.checker.check_model(model)
    return model.SerializeToString()

"""Writes the small ONNX actors of tests/fixtures/onnx/ and their expected outputs.

The actors have the shape of a Stable-Baselines3 SAC actor exported to ONNX: input `obs`
[batch, 4] (the hclbf observation layout, docs/POLICY.md), Gemm-ReLU-Gemm-ReLU-Gemm-Tanh,
output `action` [batch, 2] in [-1, 1]. Weights come from a fixed NumPy seed; the expected
outputs are computed here with NumPy (the reference the Rust import is checked against).

Run: python3 scripts/onnx_actor_fixture.py   (creates .venv-onnx, gitignored, on first use
with the pins of scripts/requirements-onnx.txt, then re-runs itself inside it).
"""

import json
import os
import subprocess
import sys
import venv

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VENV = os.path.join(REPO, ".venv-onnx")
OUT = os.path.join(REPO, "tests", "fixtures", "onnx")


def ensure_venv():
    if os.path.realpath(sys.prefix) == os.path.realpath(VENV):
        return
    py = os.path.join(VENV, "bin", "python")
    if not os.path.exists(py):
        venv.create(VENV, with_pip=True)
        subprocess.check_call(
            [py, "-m", "pip", "install", "-q", "-r",
             os.path.join(REPO, "scripts", "requirements-onnx.txt")])
    os.execv(py, [py] + sys.argv)


def actor(n_in, n_out, hidden, seed, batched=True):
    import numpy as np
    from onnx import TensorProto, helper, numpy_helper

    rng = np.random.default_rng(seed)
    sizes = [n_in, hidden, hidden, n_out]
    weights = []
    nodes = []
    inits = []
    x = "obs"
    for k in range(3):
        w = rng.uniform(-1, 1, size=(sizes[k + 1], sizes[k])).astype(np.float32)
        b = rng.uniform(-0.5, 0.5, size=(sizes[k + 1],)).astype(np.float32)
        weights.append((w, b))
        inits += [numpy_helper.from_array(w, f"w{k}"), numpy_helper.from_array(b, f"b{k}")]
        y = f"h{k}"
        if batched:
            # transB = 1: W is stored [out, in] as torch.nn.Linear does.
            nodes.append(helper.make_node("Gemm", [x, f"w{k}", f"b{k}"], [y], transB=1))
        else:
            # A model without a batch axis: x [in] · Wᵀ [in, out] + b.
            inits.append(numpy_helper.from_array(np.ascontiguousarray(w.T), f"wt{k}"))
            nodes.append(helper.make_node("MatMul", [x, f"wt{k}"], [f"m{k}"]))
            nodes.append(helper.make_node("Add", [f"m{k}", f"b{k}"], [y]))
        x = y
        if k < 2:
            nodes.append(helper.make_node("Relu", [x], [f"r{k}"]))
            x = f"r{k}"
    nodes.append(helper.make_node("Tanh", [x], ["action"]))
    graph = helper.make_graph(
        nodes, "actor",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT,
                                       ["batch", n_in] if batched else [n_in])],
        [helper.make_tensor_value_info("action", TensorProto.FLOAT,
                                       ["batch", n_out] if batched else [n_out])],
        inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    import onnx
    onnx.checker.check_model(model)
    return model, weights


def forward(weights, obs):
    import numpy as np
    h = np.asarray(obs, dtype=np.float64)
    for k, (w, b) in enumerate(weights):
        h = h @ w.astype(np.float64).T + b.astype(np.float64)
        if k < 2:
            h = np.maximum(h, 0.0)
    return np.tanh(h)


def main():
    import onnx
    os.makedirs(OUT, exist_ok=True)
    model, weights = actor(4, 2, 8, seed=7)
    onnx.save(model, os.path.join(OUT, "actor.onnx"))
    probes = [[0.5, -0.25, 0.0, 0.1], [-1.0, 1.0, 0.3, -0.3], [0.0, 0.0, 0.0, 0.0],
              [2.0, 0.5, -1.0, 0.25]]
    expected = forward(weights, probes).tolist()
    with open(os.path.join(OUT, "actor_expected.json"), "w") as f:
        json.dump({"obs": probes, "action": expected}, f, indent=1)
        f.write("\n")
    # Same weights, no batch axis: must give the same actions.
    onnx.save(actor(4, 2, 8, seed=7, batched=False)[0],
              os.path.join(OUT, "actor_unbatched.onnx"))
    onnx.save(actor(3, 2, 8, seed=8)[0], os.path.join(OUT, "actor_in3.onnx"))
    onnx.save(actor(4, 3, 8, seed=9)[0], os.path.join(OUT, "actor_out3.onnx"))


if __name__ == "__main__":
    ensure_venv()
    main()

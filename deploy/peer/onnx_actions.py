"""ONNX Runtime's actions for observations: the peer side of the test that
checks `learner export-policy --onnx` against the actors' own forward pass
(tests/tests/onnx_export.rs).

    PYTHONPATH="$(deploy/peer/onnxruntime.sh)" python3 -S deploy/peer/onnx_actions.py MODEL.onnx < observations.json

Reads {"observations": [[f32, ...], ...]} on stdin and prints one JSON
object: {"actions": [[v_y, omega], ...], "onnxruntime": version, "inputs":
[...], "outputs": [...]} with the model's input and output names.
"""

import json
import sys

import numpy as np
import onnxruntime


def main() -> int:
    if len(sys.argv) != 2:
        print("usage: onnx_actions.py MODEL.onnx < observations.json", file=sys.stderr)
        return 2
    request = json.load(sys.stdin)
    observations = np.asarray(request["observations"], dtype=np.float32)
    session = onnxruntime.InferenceSession(sys.argv[1], providers=["CPUExecutionProvider"])
    inputs = [i.name for i in session.get_inputs()]
    outputs = [o.name for o in session.get_outputs()]
    (actions,) = session.run(None, {inputs[0]: observations})
    print(
        json.dumps(
            {
                "actions": actions.tolist(),
                "onnxruntime": onnxruntime.__version__,
                "inputs": inputs,
                "outputs": outputs,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

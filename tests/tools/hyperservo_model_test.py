"""tools/python/hyperservo_model.py against hyperservo itself: the shipped
models read with numpy alone, and each controller's twist equal to the one
`hyperservo eval --trajectories` commanded at every step."""

import json
import os
import subprocess
import sys
import tempfile
import unittest

SOURCE = os.environ["HYPERSERVO_SOURCE_DIR"]
BINARY = os.environ["HYPERSERVO_BINARY"]
sys.path.insert(0, os.path.join(SOURCE, "tools", "python"))

import numpy as np  # noqa: E402

from hyperservo_model import Controller, ModelFileError, load_model  # noqa: E402

MODELS = os.path.join(SOURCE, "resources", "models")


class HyperservoModelTest(unittest.TestCase):
    def test_every_architecture_commands_the_twist_hyperservo_commanded(self):
        for arch in ("hpn", "fcn", "densenet", "ae"):
            with self.subTest(arch=arch), tempfile.TemporaryDirectory() as out:
                model_path = os.path.join(MODELS, f"apriltag_{arch}.hsm")
                subprocess.run([BINARY, "eval", "--controller", arch, "--model", model_path, "--trials", "2",
                                "--seed", "7", "--trajectories", "--progress", "none", "--out", out],
                               check=True, stdout=subprocess.DEVNULL)
                controller = Controller(load_model(model_path))
                steps, worst = 0, 0.0
                for name in sorted(os.listdir(os.path.join(out, "trajectories"))):
                    with open(os.path.join(out, "trajectories", name)) as f:
                        for line in f:
                            step = json.loads(line)
                            if step.get("v") is None:
                                continue
                            ours = controller.velocity(step["s_star"], step["s"])
                            worst = max(worst, float(np.max(np.abs(ours - np.asarray(step["v"])))))
                            steps += 1
                self.assertGreater(steps, 20)
                self.assertLess(worst, 1e-5)

    def test_an_observer_reads_with_its_metadata_and_tensors(self):
        model = load_model(os.path.join(MODELS, "apriltag_observer.hsm"))
        self.assertEqual(model.metadata["format"], "hyperservo-observer")
        self.assertEqual(model.metadata["keypoints"], 4)
        self.assertGreater(len(model.tensors), 10)
        self.assertTrue(all(t.dtype == np.float32 for t in model.tensors.values()))
        with self.assertRaises(ModelFileError):
            Controller(model)

    def test_the_any_object_controller_is_refused_by_name(self):
        path = os.path.join(MODELS, "any_object_ohpn.hsm")
        with self.assertRaises(ModelFileError) as caught:
            Controller(load_model(path))
        self.assertIn("'ohpn' controller runs in hyperservo only", str(caught.exception))
        self.assertIn(path, str(caught.exception))

    def test_a_damaged_file_is_refused_with_its_name(self):
        with open(os.path.join(MODELS, "apriltag_hpn.hsm"), "rb") as f:
            data = f.read()
        with tempfile.TemporaryDirectory() as d:
            flipped = bytearray(data)
            flipped[len(data) // 2] ^= 1
            cases = {"flipped.hsm": (bytes(flipped), "checksum mismatch"), "cut.hsm": (data[: len(data) // 2], "truncated"),
                     "text.hsm": (b"not a model at all", "not a HyperServo model file")}
            for name, (content, message) in cases.items():
                path = os.path.join(d, name)
                with open(path, "wb") as f:
                    f.write(content)
                with self.assertRaises(ModelFileError) as caught:
                    load_model(path)
                self.assertIn(path, str(caught.exception))
                self.assertIn(message, str(caught.exception))


if __name__ == "__main__":
    unittest.main()

"""Read HyperServo model files (.hsm) with numpy alone, and run a controller.

A model file is little-endian:

    16 bytes  "HYPERSERVO-MODEL"
    u32       format version (1)
    u64       length of the metadata, then the metadata as UTF-8 JSON
    u32       number of tensors, then for each:
                u32 name length, name (UTF-8), u32 rank, rank x i64 shape,
                float32 values, row-major
    u64       FNV-1a (64-bit) of every byte before it

Use:

    from hyperservo_model import load_model, Controller
    model = load_model("resources/models/apriltag_hpn.hsm")
    model.metadata["training"]["command"], model.tensors["nc.0.weight"].shape
    twist = Controller(model).velocity(s_star_px, s_px)   # pixels in, m/s and rad/s out

From a shell: python3 hyperservo_model.py MODEL prints the metadata summary and
the tensors; --check-trajectory FILE compares the controller with the twists
that `hyperservo eval --trajectories` recorded.
"""

import argparse
import json
import struct
import sys
from dataclasses import dataclass, field

import numpy as np

MAGIC = b"HYPERSERVO-MODEL"
VERSION = 1
OUTPUT_SCALE = 0.15  # the controllers' output is 0.15 * tanh(z)


class ModelFileError(ValueError):
    """A file that is not a readable HyperServo model; the message names the file."""


@dataclass
class ModelFile:
    path: str
    metadata: dict
    tensors: dict = field(default_factory=dict)  # name -> np.ndarray (float32)


def _fnv1a(data: bytes) -> int:
    # 64-bit FNV-1a in 32-bit halves would not be faster in Python; the files
    # are a few MB at most, which takes about a second.
    h = 0xCBF29CE484222325
    for byte in data:
        h ^= byte
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def load_model(path: str, verify_checksum: bool = True) -> ModelFile:
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < 16 or data[:16] != MAGIC:
        raise ModelFileError(f"{path}: not a HyperServo model file")
    if len(data) < 16 + 4 + 8 + 8:
        raise ModelFileError(f"{path}: model file is truncated")
    end = len(data) - 8
    pos = 16

    def take(n: int) -> bytes:
        nonlocal pos
        if pos + n > end:
            raise ModelFileError(f"{path}: model file is truncated")
        chunk = data[pos:pos + n]
        pos += n
        return chunk

    (version,) = struct.unpack("<I", take(4))
    if version != VERSION:
        raise ModelFileError(f"{path}: model file version {version} is not supported (expected {VERSION})")
    (meta_size,) = struct.unpack("<Q", take(8))
    try:
        metadata = json.loads(take(meta_size).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ModelFileError(f"{path}: model metadata is corrupted") from None
    model = ModelFile(path, metadata)
    (count,) = struct.unpack("<I", take(4))
    for _ in range(count):
        (name_size,) = struct.unpack("<I", take(4))
        if name_size > 4096:
            raise ModelFileError(f"{path}: model file is corrupted (tensor name)")
        name = take(name_size).decode("utf-8")
        (rank,) = struct.unpack("<I", take(4))
        if rank > 8:
            raise ModelFileError(f"{path}: model file is corrupted (tensor {name})")
        shape = struct.unpack(f"<{rank}q", take(8 * rank))
        if any(d < 0 for d in shape):
            raise ModelFileError(f"{path}: model file is corrupted (tensor {name} shape)")
        n = int(np.prod(shape, dtype=np.int64)) if rank else 1
        values = np.frombuffer(take(4 * n), dtype="<f4").astype(np.float32)
        model.tensors[name] = values.reshape(shape)
    if pos != end:
        raise ModelFileError(f"{path}: model file is corrupted (trailing bytes)")
    (stored,) = struct.unpack("<Q", data[end:])
    if verify_checksum and _fnv1a(data[:end]) != stored:
        raise ModelFileError(f"{path}: model file is corrupted (checksum mismatch)")
    return model


def _relu(x):
    return np.maximum(x, 0.0)


class Controller:
    """A stage-1 or stage-3 controller (HPN-NC, FCN, AE, DenseNet) in numpy,
    the same computation as hyperservo's servo loop."""

    def __init__(self, model: ModelFile):
        m = model.metadata
        if m.get("format") != "hyperservo-controller":
            raise ModelFileError(f"{model.path}: not a controller model (metadata.format is {m.get('format')!r})")
        self.model = model
        self.architecture = m["architecture"]
        if self.architecture not in ("fcn", "hpn", "densenet", "ae"):
            # ohpn reads the object's keypoints in the desired camera (PnP), which this reader does not do.
            raise ModelFileError(f"{model.path}: a {self.architecture!r} controller runs in hyperservo only")
        self.hidden = int(m.get("hidden", 0))
        camera = m["camera"]
        self.fx, self.fy, self.cx, self.cy = (float(camera[k]) for k in ("fx", "fy", "cx", "cy"))

    def _layer(self, name, x):
        t = self.model.tensors
        return t[name + ".weight"] @ x + t[name + ".bias"]

    def normalize(self, pixels):
        p = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        x = np.empty_like(p)
        x[:, 0] = (p[:, 0] - self.cx) / self.fx
        x[:, 1] = (p[:, 1] - self.cy) / self.fy
        return x.reshape(-1).astype(np.float32)

    def velocity(self, s_star_px, s_px):
        """The camera twist [vx, vy, vz, wx, wy, wz] for desired and current keypoints in pixels."""
        s_star, s = self.normalize(s_star_px), self.normalize(s_px)
        a = self.architecture
        if a == "densenet":
            x = np.concatenate([s_star, s])
            # Each dense layer sees the input and every earlier layer's output.
            dense = sorted({k.rsplit(".", 1)[0] for k in self.model.tensors if k.startswith("dense.")},
                           key=lambda n: int(n.split(".")[1]))
            for name in dense:
                x = np.concatenate([x, _relu(self._layer(name, x))])
            z = self._layer("out", x)
        else:
            x = s_star - s
            if a == "ae":
                latent = self._layer("encoder.1", _relu(self._layer("encoder.0", s_star)))
                x = np.concatenate([latent, x])
            h = _relu(self._layer("nc.1", _relu(self._layer("nc.0", x))))
            if a == "hpn":
                # The hyper net writes the low-level controller's last layer: 6 x H weights, then 6 biases.
                g = self._layer("hyper.2", _relu(self._layer("hyper.1", _relu(self._layer("hyper.0", s_star)))))
                H = h.shape[0]
                z = g[:6 * H].reshape(6, H) @ h + g[6 * H:6 * H + 6]
            else:
                z = self._layer("nc.2", h)
        return OUTPUT_SCALE * np.tanh(z)


def _summary(model: ModelFile) -> str:
    m = model.metadata
    lines = [f"model     {model.path}", f"format    {m.get('format')}"]
    for key in ("architecture", "backbone", "keypoints"):
        if key in m:
            lines.append(f"{key:<9} {m[key]}")
    if isinstance(m.get("object"), dict):
        lines.append(f"object    {m['object'].get('name')}")
    if isinstance(m.get("training"), dict):
        lines.append(f"training  {m['training'].get('command', '')}")
    lines.append(f"tensors   {len(model.tensors)}, {sum(t.size for t in model.tensors.values())} numbers")
    for name, t in model.tensors.items():
        lines.append(f"  {name:<28} {list(t.shape)}")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("model", help="a .hsm file")
    parser.add_argument("--check-trajectory", metavar="FILE",
                        help="a trajectory JSONL of `hyperservo eval --trajectories` run with this controller")
    parser.add_argument("--tolerance", type=float, default=1e-5, help="largest allowed twist difference")
    args = parser.parse_args(argv)
    try:
        model = load_model(args.model)
    except (OSError, ModelFileError) as e:
        print(f"hyperservo_model: {e}", file=sys.stderr)
        return 2
    if not args.check_trajectory:
        print(_summary(model))
        return 0
    controller = Controller(model)
    worst, steps = 0.0, 0
    with open(args.check_trajectory) as f:
        for line in f:
            step = json.loads(line)
            if step.get("v") is None:
                continue  # the last record, after the episode ended, commands nothing
            ours = controller.velocity(step["s_star"], step["s"])
            worst = max(worst, float(np.max(np.abs(ours - np.asarray(step["v"])))))
            steps += 1
    print(json.dumps({"steps": steps, "max_abs_difference": worst, "tolerance": args.tolerance}))
    return 0 if steps > 0 and worst <= args.tolerance else 1


if __name__ == "__main__":
    sys.exit(main())

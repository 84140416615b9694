"""Stored policies are data: read back as tensors into the configured network, nothing executed."""

import ast
import io
import json
import pickle
import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import SOURCE_FOLDERS, stairbench

from stairbench.benchmark.env import spaces
from stairbench.benchmark.policies import POLICY_FILE, UnsafePolicy
from stairbench.benchmark.store import load_policy, read_manifest, write_files
from stairbench.core.spec import DEFAULT_ROBOT

ROOT = Path(__file__).parents[1]
STORED = ROOT / "results" / "variants" / "ppo-sb3"
SAMPLE = [
    "mujoco/default-none/seed0",
    "mujoco/default-high/seed9",
    "pybullet/nesm-none/seed4",
    "dart/sp-none/seed2",
    "dart/default-medium/seed1",
]


def observations(n: int = 256) -> np.ndarray:
    obs_space, _ = spaces(DEFAULT_ROBOT)
    return np.random.default_rng(0).uniform(obs_space.low, obs_space.high, size=(n, 4)).astype(np.float32)


class Marker:
    """A pickle that, if anything ever un-pickled it, would create a file."""

    def __init__(self, path: Path):
        self.path = path

    def __reduce__(self):
        return (Path.touch, (self.path,))


@pytest.fixture
def old_module_name(monkeypatch):
    """The stored zips pickled their features extractor as ``benchmark.training.BoundsScaler``, the
    package's name before it was installed as ``stairbench``; SB3's own loader, the reference here,
    un-pickles it by that name."""
    import types

    from stairbench.benchmark.networks import BoundsScaler

    monkeypatch.setitem(sys.modules, "benchmark", types.ModuleType("benchmark"))
    monkeypatch.setitem(sys.modules, "benchmark.training", types.SimpleNamespace(BoundsScaler=BoundsScaler))


@pytest.mark.parametrize("run", SAMPLE)
def test_stored_sb3_policies_give_the_actions_that_ppo_load_gives(run, old_module_name):
    """A sample in ``make test``; all 138 stored sb3 policies were checked the same way once."""
    from stable_baselines3 import PPO

    reference = PPO.load(STORED / run / "policy.zip", device="cpu")  # our own file: trusted here only
    obs = observations()
    assert np.array_equal(
        load_policy(STORED / run).predict(obs, deterministic=True)[0], reference.predict(obs, deterministic=True)[0]
    )


@pytest.mark.slow
def test_every_stored_sb3_policy_gives_the_actions_that_ppo_load_gives(old_module_name):
    """All of them (``make test-all``): every policy.zip under results/."""
    from stable_baselines3 import PPO

    obs, differ = observations(512), []
    zips = sorted((ROOT / "results").rglob("policy.zip"))
    for path in zips:
        reference = PPO.load(path, device="cpu").predict(obs, deterministic=True)[0]
        if not np.array_equal(load_policy(path.parent).predict(obs, deterministic=True)[0], reference):
            differ.append(str(path))
    assert len(zips) >= 138 and differ == []


@pytest.fixture
def copied(tmp_path):
    """A copy of one stored run, to be tampered with."""
    run = tmp_path / "mujoco/default-none/seed0"
    shutil.copytree(STORED / "mujoco/default-none/seed0", run)
    return run


def rezip(run: Path, change) -> None:
    """Rewrite the run's policy.zip through ``change(entries)`` and its manifest record, as someone
    who sends a tree controls both."""
    with zipfile.ZipFile(run / "policy.zip") as z:
        entries = {n: z.read(n) for n in z.namelist()}
    change(entries)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data)
    write_files(run, read_manifest(run), {"policy.zip": buffer.getvalue()})


def serialized(obj) -> dict:
    import base64

    return {":type:": "<class 'object'>", ":serialized:": base64.b64encode(pickle.dumps(obj)).decode()}


def test_a_booby_trapped_serialized_policy_class_is_never_unpickled(copied, tmp_path):
    marker = tmp_path / "pwned"
    original = load_policy(copied).predict(observations(), deterministic=True)[0]

    def trap(entries):
        data = json.loads(entries["data"])
        data["policy_class"] = serialized(Marker(marker))
        entries["data"] = json.dumps(data).encode()

    rezip(copied, trap)
    assert np.array_equal(load_policy(copied).predict(observations(), deterministic=True)[0], original)
    stairbench("render", str(copied), "--stair", "small", "--out", str(tmp_path / "x.gif"))
    assert not marker.exists()


@pytest.mark.parametrize(
    "tamper,message",
    [
        (lambda e, m: e.__setitem__("extra.py", b"print('hi')"), "unexpected entries \\['extra.py'\\]"),
        (
            lambda e, m: e.__setitem__(
                "data", json.dumps({**json.loads(e["data"]), "payload": serialized(Marker(m))}).encode()
            ),
            "unexpected serialized objects \\['payload'\\]",
        ),
        (
            lambda e, m: e.__setitem__("policy.pth", pickle.dumps(Marker(m))),
            "refused by torch.load\\(weights_only=True\\)",
        ),
        (
            lambda e, m: e.__setitem__("policy.pth", torch_bytes(wrong_shape(e))),
            "tensor action_net.weight has shape \\(3, 32\\)",
        ),
        (lambda e, m: e.pop("policy.pth"), "no policy.pth"),
    ],
)
def test_a_tampered_policy_is_refused_with_a_reason_and_nothing_runs(copied, tmp_path, tamper, message):
    marker = tmp_path / "pwned"
    rezip(copied, lambda entries: tamper(entries, marker))
    with pytest.raises(UnsafePolicy, match=message) as err:
        load_policy(copied)
    assert str(copied) in str(err.value)
    assert not marker.exists()


def torch_bytes(obj) -> bytes:
    buffer = io.BytesIO()
    torch.save(obj, buffer)
    return buffer.getvalue()


def wrong_shape(entries) -> dict:
    state = torch.load(io.BytesIO(entries["policy.pth"]), weights_only=True)
    state["action_net.weight"] = torch.zeros(3, 32)
    return state


def test_evaluate_refuses_a_trapped_run_and_goes_on_with_the_others(tmp_path):
    tree = tmp_path / "tree"
    for run in ("mujoco/default-none/seed0", "mujoco/default-none/seed1"):
        shutil.copytree(STORED / run, tree / run)
    trapped, marker = tree / "mujoco/default-none/seed0", tmp_path / "pwned"
    rezip(trapped, lambda e: e.__setitem__("policy.pth", pickle.dumps(Marker(marker))))
    out = stairbench("evaluate", str(tree), "--backend", "mujoco", "--replace", check=False)
    assert out.returncode == 1 and "refused" in out.stdout and "seed0" in out.stdout
    assert "evaluated 1 runs" in out.stdout.replace("\n", " ")
    assert not marker.exists()


def test_new_runs_store_tensors_and_json_only(smoke):
    """A run's policy is safetensors: a JSON header and raw tensors, read back without un-pickling."""
    import struct

    runs, _ = smoke
    run = runs / "mujoco/default-none/seed0"
    data = (run / POLICY_FILE).read_bytes()
    header = json.loads(data[8 : 8 + struct.unpack("<Q", data[:8])[0]])
    assert header["__metadata__"]["format"] == "stairbench-policy/1"
    assert "action_net.weight" in header and not (run / "policy.zip").exists()
    assert load_policy(run).predict(observations(4), deterministic=True)[0].shape == (4, 2)


def unsafe_calls(source: str) -> list[str]:
    """Calls that could execute code from a file: pickle/cloudpickle loading, torch.load without
    weights_only=True, PPO.load without custom_objects, yaml.load, eval/exec, allow_pickle=True."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] + ([node.module] if isinstance(node, ast.ImportFrom) else [])
            found += [f"import {n}" for n in names if n and n.split(".")[0] in ("pickle", "cloudpickle", "dill")]
        if not isinstance(node, ast.Call):
            continue
        func = ast.unparse(node.func)
        keywords = {k.arg: ast.unparse(k.value) for k in node.keywords}
        if func in ("eval", "exec") or func.endswith(("pickle.load", "pickle.loads", "yaml.load", "yaml.unsafe_load")):
            found.append(func)
        if func.endswith("torch.load") and keywords.get("weights_only") != "True":
            found.append("torch.load without weights_only=True")
        if func.endswith("PPO.load") and "custom_objects" not in keywords:
            found.append("PPO.load without custom_objects")
        if keywords.get("allow_pickle") == "True":
            found.append(f"{func}(allow_pickle=True)")
    return found


def test_the_scan_catches_each_unsafe_call():
    for line in (
        "import pickle",
        "import cloudpickle",
        "torch.load(f)",
        "torch.load(f, weights_only=False)",
        "PPO.load(f)",
        "yaml.load(t)",
        "eval(t)",
        "np.load(f, allow_pickle=True)",
    ):
        assert unsafe_calls(line), line
    assert not unsafe_calls("torch.load(f, weights_only=True); PPO.load(f, custom_objects={}); yaml.safe_load(t)")


def test_no_package_code_unpickles_or_evaluates_a_file():
    found = {
        str(p.relative_to(ROOT)): unsafe_calls(p.read_text())
        for folder in SOURCE_FOLDERS.values()
        for p in (ROOT / folder).rglob("*.py")
    }
    assert {k: v for k, v in found.items() if v} == {}

"""The policy network a config describes, and a stored policy read back as data: its tensors.

A run's ``manifest.json`` holds the config (JSON) that fixes the policy network: its learner, its
layers, its activation, the observation scaler, and the robot whose observation and action spaces
it maps.  So
nothing needs to be read from the policy file but tensors:

* ``policy.safetensors`` (what runs write): the policy network's tensors in the safetensors format,
  a JSON header and raw numbers, which no loader can execute;
* ``policy.zip`` (stable-baselines3's format, as older runs stored it): only its ``policy.pth`` is
  read, with ``torch.load(weights_only=True)``, which refuses anything but tensors.  Its ``data``
  entry, whose ``:serialized:`` fields SB3 would un-pickle, is parsed as JSON and never un-pickled;
  a zip with an entry or a serialized field that SB3 does not write for PPO is refused.

Either way every tensor's name and shape must be the network's, or the run is refused with an
error that names it.  Nothing large is built or read on a file's word: the config's network must be
within :data:`~stairbench.benchmark.networks.MAX_WIDTH` and
:data:`~stairbench.benchmark.networks.MAX_LAYERS` before it is built, a safetensors header within
:data:`MAX_HEADER` bytes and naming the network's shapes before any tensor is read, and a zip's
entries within :data:`MAX_ENTRY` bytes before one is decompressed.  The rebuilt policy is the
learner's own network (:mod:`stairbench.benchmark.learners`; for PPO, SB3's ``ActorCriticPolicy``),
so ``predict`` gives the same actions as the trained one did.
"""

from __future__ import annotations

import io
import json
import struct
import zipfile

import torch
from safetensors import SafetensorError
from safetensors.torch import load as load_tensors
from safetensors.torch import save as save_tensors

from stairbench.benchmark.env import spaces
from stairbench.benchmark.tasks import DEFAULT_TASK
from stairbench.core.spec import RobotSpec

POLICY_FILE = "policy.safetensors"
SB3_FILE = "policy.zip"
FORMAT = "stairbench-policy/1"
SB3_ENTRIES = {
    "data",
    "pytorch_variables.pth",
    "policy.pth",
    "policy.optimizer.pth",
    "_stable_baselines3_version",
    "system_info.txt",
}
# the fields stable-baselines3 2.x serialises with cloudpickle in a PPO's ``data``; none is read
SB3_SERIALIZED = {
    "policy_class",
    "policy_kwargs",
    "_last_obs",
    "_last_episode_starts",
    "_last_original_obs",
    "ep_info_buffer",
    "ep_success_buffer",
    "observation_space",
    "action_space",
    "rollout_buffer_class",
    "clip_range",
    "clip_range_vf",
    "lr_schedule",
    "learning_rate",
    "action_noise",
}


# what a policy file may hold before anything is read: far above a 2 x 32 policy's 17 kB of tensors
MAX_HEADER = 1 << 20
MAX_ENTRY = 64 << 20


class UnsafePolicy(ValueError):
    """A stored policy that is not what its run's config says: refused, nothing executed."""


def build_policy(config: dict, where: str = "policy") -> torch.nn.Module:
    """The untrained network the config describes, built by the config's learner (``ppo`` where the
    config names none) on the spaces of the config's robot; a config that does not describe a
    network within the bounds, or names no registered learner, is refused."""
    from stairbench.benchmark.learners import DEFAULT_LEARNER, get_learner

    try:
        learner = get_learner(config.get("learner", DEFAULT_LEARNER))
        robot = RobotSpec.from_config(config["robot"])
        observation_space, action_space = spaces(robot, config.get("task", DEFAULT_TASK))
        policy = learner.build_policy(config, observation_space, action_space)
    except (KeyError, TypeError, ValueError) as err:
        raise UnsafePolicy(f"{where}: its run's config does not describe a policy network: {err}") from None
    return policy.to("cpu").eval()


def policy_to_bytes(policy: torch.nn.Module) -> bytes:
    """The policy's tensors as safetensors bytes.  SB3 shares one observation scaler between the
    actor and the critic, so its tensors appear under several names; each is stored on its own."""
    state = {name: tensor.detach().cpu().contiguous().clone() for name, tensor in policy.state_dict().items()}
    return save_tensors(state, metadata={"format": FORMAT})


def load_state(policy: torch.nn.Module, state: dict, where: str) -> torch.nn.Module:
    """Copy ``state`` into ``policy`` after checking that it holds exactly the network's tensors."""
    expected = policy.state_dict()
    missing, extra = sorted(set(expected) - set(state)), sorted(set(state) - set(expected))
    if missing or extra:
        raise UnsafePolicy(
            f"{where}: the tensors are not the configured network's (missing {missing}, unexpected {extra})"
        )
    for name, tensor in state.items():
        if not isinstance(tensor, torch.Tensor):
            raise UnsafePolicy(f"{where}: {name} is a {type(tensor).__name__}, not a tensor")
        if tensor.shape != expected[name].shape or tensor.dtype != expected[name].dtype:
            raise UnsafePolicy(
                f"{where}: tensor {name} has shape {tuple(tensor.shape)} and {tensor.dtype}; the "
                f"configured network has {tuple(expected[name].shape)} and {expected[name].dtype}"
            )
    policy.load_state_dict(state, strict=True)
    return policy


DTYPES = {
    "F32": torch.float32,
    "F64": torch.float64,
    "F16": torch.float16,
    "BF16": torch.bfloat16,
    "I64": torch.int64,
    "I32": torch.int32,
    "I16": torch.int16,
    "I8": torch.int8,
    "U8": torch.uint8,
    "BOOL": torch.bool,
}


def safetensors_header(data: bytes, where: str) -> dict:
    """The JSON header of safetensors bytes, read within :data:`MAX_HEADER` and the data's length."""
    if len(data) < 8:
        raise UnsafePolicy(f"{where}: not a safetensors file ({len(data)} bytes)")
    (length,) = struct.unpack("<Q", data[:8])
    if length > min(MAX_HEADER, len(data) - 8):
        raise UnsafePolicy(
            f"{where}: its header claims {length} bytes, over the {MAX_HEADER} a policy's may have "
            f"or the {len(data) - 8} the file holds"
        )
    try:
        header = json.loads(data[8 : 8 + length])
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise UnsafePolicy(f"{where}: its header is not JSON ({err})") from None
    if not isinstance(header, dict):
        raise UnsafePolicy(f"{where}: its header is not a JSON object")
    return header


def check_header(header: dict, expected: dict, where: str) -> None:
    """The header's tensors are the network's, by name, shape and dtype, before any is read."""
    names = set(header) - {"__metadata__"}
    missing, extra = sorted(set(expected) - names), sorted(names - set(expected))
    if missing or extra:
        raise UnsafePolicy(
            f"{where}: the tensors are not the configured network's (missing {missing}, unexpected {extra})"
        )
    for name in names:
        entry = header[name]
        shape, dtype = None, None
        if isinstance(entry, dict):
            shape, dtype = entry.get("shape"), DTYPES.get(str(entry.get("dtype")))
        if shape != list(expected[name].shape) or dtype != expected[name].dtype:
            raise UnsafePolicy(
                f"{where}: tensor {name} is recorded as {entry!r}; the configured network has "
                f"{tuple(expected[name].shape)} and {expected[name].dtype}"
            )


def policy_from_tensors(data: bytes, config: dict, where: str = "policy") -> torch.nn.Module:
    """A policy from ``policy.safetensors`` bytes."""
    policy = build_policy(config, where)
    check_header(safetensors_header(data, where), policy.state_dict(), where)
    try:
        state = load_tensors(data)
    except (SafetensorError, ValueError, OSError) as err:
        raise UnsafePolicy(f"{where}: not a readable safetensors file ({err})") from None
    return load_state(policy, state, where)


def read_entry(archive: zipfile.ZipFile, name: str, where: str) -> bytes:
    """One entry of a zip, refused unread if it would decompress to more than :data:`MAX_ENTRY`."""
    size = archive.getinfo(name).file_size
    if size > MAX_ENTRY:
        raise UnsafePolicy(
            f"{where}: its {name} entry decompresses to {size} bytes, over the {MAX_ENTRY} a policy's may"
        )
    return archive.read(name)


def policy_from_sb3_zip(data: bytes, config: dict, where: str = "policy.zip") -> torch.nn.Module:
    """A policy from stable-baselines3's ``policy.zip``, reading its tensors only (see the module docstring)."""
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
        names = set(archive.namelist())
    except zipfile.BadZipFile as err:
        raise UnsafePolicy(f"{where}: not a zip archive ({err})") from None
    if names - SB3_ENTRIES or "policy.pth" not in names:
        raise UnsafePolicy(
            f"{where}: unexpected entries {sorted(names - SB3_ENTRIES)}"
            + ("" if "policy.pth" in names else " and no policy.pth")
            + f"; stable-baselines3 writes {sorted(SB3_ENTRIES)}"
        )
    if "data" in names:
        try:
            fields = json.loads(read_entry(archive, "data", where))
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise UnsafePolicy(f"{where}: its data entry is not JSON ({err})") from None
        serialized = {k for k, v in fields.items() if isinstance(v, dict) and ":serialized:" in v}
        if serialized - SB3_SERIALIZED:
            raise UnsafePolicy(
                f"{where}: unexpected serialized objects {sorted(serialized - SB3_SERIALIZED)} in its "
                "data entry (never un-pickled)"
            )
    try:
        state = torch.load(io.BytesIO(read_entry(archive, "policy.pth", where)), map_location="cpu", weights_only=True)
    except Exception as err:  # torch's restricted unpickler raises several types; each means "not just tensors"
        raise UnsafePolicy(
            f"{where}: policy.pth holds more than tensors, refused by torch.load(weights_only=True): "
            f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}"
        ) from None
    if not isinstance(state, dict):
        raise UnsafePolicy(f"{where}: policy.pth holds a {type(state).__name__}, not a dict of tensors")
    return load_state(build_policy(config, where), state, where)

"""Sensor-noise levels of paper IV-B: p_hat_i ~ N(p_i, sigma_i), sigma_i = xi * V_max,i on p_x and p_y."""

from __future__ import annotations

from stairbench.core.entry_points import load_entry_points
from stairbench.core.registry import Registry, caller_module, check_name

NOISE_LEVELS: Registry[float] = Registry("noise level", describe=lambda xi: f" (xi={xi})")


def register_noise(name: str, xi: float) -> None:
    """Add a noise level; ``xi`` scales each observed distance's largest value to its std."""
    check_name("noise level", name)
    if not (isinstance(xi, (int, float)) and xi >= 0):
        raise ValueError(f"noise level {name!r}: xi must be a number >= 0, got {xi!r}")
    NOISE_LEVELS.add(name, float(xi), caller_module())


def noise_xi(name: str) -> float:
    return NOISE_LEVELS[name]


for _name, _xi in (("none", 0.0), ("low", 0.1), ("medium", 0.3), ("high", 1.0)):
    register_noise(_name, _xi)

load_entry_points("stairbench.noise")

"""Sensor-noise levels of paper IV-B: p_hat_i ~ N(p_i, sigma_i), sigma_i = xi * V_max,i on p_x and p_y."""

from __future__ import annotations

import sys

from stairbench.rewards.registry import check_name

NOISE_LEVELS: dict[str, float] = {}
NOISE_ORIGINS: dict[str, str] = {}  # name -> the module that registered it


def register_noise(name: str, xi: float) -> None:
    """Add a noise level; ``xi`` scales each observed distance's largest value to its std."""
    check_name("noise level", name)
    if not (isinstance(xi, (int, float)) and xi >= 0):
        raise ValueError(f"noise level {name!r}: xi must be a number >= 0, got {xi!r}")
    module = sys._getframe(1).f_globals.get("__name__", "?")
    if name in NOISE_LEVELS and (NOISE_LEVELS[name] != xi or NOISE_ORIGINS[name] != module):
        from stairbench.benchmark.provenance import origin

        raise ValueError(f"noise level {name!r} is registered twice: by {origin(NOISE_ORIGINS[name])} "
                         f"(xi={NOISE_LEVELS[name]}) and by {origin(module)} (xi={xi})")
    NOISE_LEVELS[name] = float(xi)
    NOISE_ORIGINS[name] = module


def noise_xi(name: str) -> float:
    if name not in NOISE_LEVELS:
        raise ValueError(f"unknown noise level {name!r}; valid noise levels: {sorted(NOISE_LEVELS)}")
    return NOISE_LEVELS[name]


for _name, _xi in (("none", 0.0), ("low", 0.1), ("medium", 0.3), ("high", 1.0)):
    register_noise(_name, _xi)


def _load_plugins() -> None:
    from stairbench.benchmark.entry_points import load_entry_points

    load_entry_points("stairbench.noise")


_load_plugins()

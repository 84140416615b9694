"""Sensor-noise levels of paper IV-B: p_hat_i ~ N(p_i, sigma_i), sigma_i = xi * V_max,i on p_x and p_y."""

from __future__ import annotations

NOISE_LEVELS: dict[str, float] = {}


def register_noise(name: str, xi: float) -> None:
    """Add a noise level; ``xi`` scales each observed distance's largest value to its std."""
    if not (xi >= 0):
        raise ValueError(f"noise level {name!r}: xi must be >= 0, got {xi!r}")
    if name in NOISE_LEVELS and NOISE_LEVELS[name] != xi:
        raise ValueError(f"noise level {name!r} is already registered with xi={NOISE_LEVELS[name]}")
    NOISE_LEVELS[name] = float(xi)


def noise_xi(name: str) -> float:
    if name not in NOISE_LEVELS:
        raise ValueError(f"unknown noise level {name!r}; valid noise levels: {sorted(NOISE_LEVELS)}")
    return NOISE_LEVELS[name]


for _name, _xi in (("none", 0.0), ("low", 0.1), ("medium", 0.3), ("high", 1.0)):
    register_noise(_name, _xi)

"""The paper's three rewards (section III-B)."""

from stairbench.rewards.registry import StepMeasures, register_reward


@register_reward("default")
def distance(m: StepMeasures) -> dict[str, float]:
    """r_t = Delta x_t / ||D_max||: the return lies in [0, 1] and is 1 on success."""
    return {"progress": m.progress}


@register_reward("nesm")
def nesm(m: StepMeasures) -> dict[str, float]:
    """r_t = Delta x_t / ||D_max|| - I / 1 m, I counted while G is over the incline."""
    return {"progress": m.progress, "nesm": -m.instability / 1.0}


@register_reward("sp")
def support_polygon(m: StepMeasures) -> dict[str, float]:
    """r_t = Delta x_t / ||D_max|| - (P_max - P) / P_max."""
    return {"progress": m.progress, "sp": -(1.0 - m.projection)}

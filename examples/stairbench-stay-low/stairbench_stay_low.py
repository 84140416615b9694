"""An example plugin: a reward that keeps the centroid low, and a fainter noise level.

Installed (``pip install -e examples/stairbench-stay-low``), its entry points make both names
known to every stairbench command and worker: ``stairbench run --conditions stay-low-very-low``.
"""

from stairbench.benchmark.noise import register_noise
from stairbench.rewards import StepMeasures, register_reward


@register_reward("stay-low")
def stay_low(m: StepMeasures) -> dict[str, float]:
    """The distance reward with ten times NESM's instability penalty."""
    return {"progress": m.progress, "low": -10.0 * m.instability}


register_noise("very-low", 0.05)

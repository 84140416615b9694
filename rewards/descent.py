"""The follow-up's descent reward, "Ang" (Mitriakov et al., IEEE RAM 2021), as ``pitch-rate``.

r_t = Delta x_t / ||D_max|| - K_Omega * |Omega_t| while G lies between the first and the last
nosing, and -1 more on the step that tips the robot over.  Omega_t is the chassis's pitch angular
velocity averaged in magnitude over the control period's physics substeps
(``StepMeasures.pitch_rate``): a shock is shorter than the period, and a reading at the step alone
would see it or not by where the step falls.

K_OMEGA was fixed before any descent training by a rule written down first (REPRODUCE.md,
"Descent"): flat flippers' summed penalty over a descent is a quarter of the progress return, on
average over the tuning staircases (seeds 0-99) in MuJoCo, where it measured 6.96 rad/s summed
over 10.3 steps on the incline (0.25 / 6.96 = 0.036, rounded to 0.04 s/rad).  So the penalty shapes
the posture but stays below the -1 of a tip-over, which is then never worth taking, and below the
progress a descent earns.  The authors' code clips |Omega| to [0.1, 1] rad/s; we do not, because
every fixed posture peaks above 1 rad/s and the clip would make them all alike.
"""

from stairbench.rewards.registry import StepMeasures, register_reward

K_OMEGA = 0.04  # s/rad
TIP_OVER = -1.0


@register_reward("pitch-rate")
def pitch_rate(m: StepMeasures) -> dict[str, float]:
    """r_t = Delta x_t / ||D_max|| - K_Omega |Omega_t| (G over the incline), -1 on a tip-over."""
    return {"progress": m.progress,
            "pitch_rate": -K_OMEGA * m.pitch_rate if m.on_incline else 0.0,
            "tip_over": TIP_OVER if m.tipped_over else 0.0}

"""Descent's rewards: the follow-up's "Ang" (Mitriakov et al., IEEE RAM 2021) as ``pitch-rate``, and
``shock``, aimed at the shocks themselves.  Both read the chassis's pitch rate Omega as the IMU
reads it (``StepMeasures.pitch_rate`` and ``peak_pitch``); their constants were fixed before any
descent training by the rules of docs/descent-preregistration.md, on the tuning staircases in
MuJoCo (``stairbench calibrate --task descent`` stores the rules' figures).

``pitch-rate``: r_t = Delta x_t / ||D_max|| - K_Omega * |Omega_t| while G lies between the first
and the last nosing, and -1 more on the step that tips the robot over; |Omega_t| is the mean over
the control period's IMU samples.  K_OMEGA: flat flippers' summed penalty over a descent is a
quarter of the progress return, on average over the tuning staircases.  The authors' code clips
|Omega| to [0.1, 1] rad/s; we do not, because every fixed posture peaks above 1 rad/s and the clip
would make them all alike.

``shock``: r_t = Delta x_t / ||D_max|| - K_S * max(0, peak |Omega_t| - OMEGA_0)^2 on every step of
the episode, the last drop included, and -1 on a tip-over.  The square grows with the pitch's
kinetic energy; the threshold leaves rolling and small bumps free.  OMEGA_0 was the candidate whose
returns rank the 25 fixed postures as their peaks do (Spearman rho), K_S the quarter rule's.
"""

from stairbench.rewards.registry import StepMeasures, register_reward

K_OMEGA = 0.04  # s/rad
OMEGA_0 = 2.0  # rad/s
K_SHOCK = 0.04  # s^2/rad^2
TIP_OVER = -1.0


@register_reward("pitch-rate", reads_motion=True)
def pitch_rate(m: StepMeasures) -> dict[str, float]:
    """r_t = Delta x_t / ||D_max|| - K_Omega |Omega_t| (G over the incline), -1 on a tip-over."""
    return {
        "progress": m.progress,
        "pitch_rate": -K_OMEGA * m.pitch_rate if m.on_incline else 0.0,
        "tip_over": TIP_OVER if m.tipped_over else 0.0,
    }


def shock_excess(peak_pitch: float, omega_0: float = OMEGA_0) -> float:
    """max(0, peak |Omega| - Omega_0)^2: what ``shock`` charges a step, before K_S."""
    return max(0.0, peak_pitch - omega_0) ** 2


@register_reward("shock", reads_motion=True)
def shock(m: StepMeasures) -> dict[str, float]:
    """r_t = Delta x_t / ||D_max|| - K_S max(0, peak |Omega_t| - Omega_0)^2, -1 on a tip-over."""
    return {
        "progress": m.progress,
        "shock": -K_SHOCK * shock_excess(m.peak_pitch),
        "tip_over": TIP_OVER if m.tipped_over else 0.0,
    }

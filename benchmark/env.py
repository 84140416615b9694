"""The stair-traversal tasks as one Gymnasium env, written once above every physics backend.

======================  ====================================================================
argument                meaning
======================  ====================================================================
task                    a registered task's name (:mod:`stairbench.benchmark.tasks`: the paper's
                        ascent, the default, and the follow-up's descent)
backend                 registered physics backend name ("mujoco", "pybullet", "dart", ...)
reward                  registered reward name ("default", "nesm", "sp", ...)
noise                   registered noise level ("none", "low", "medium", "high", ...)
stair                   a fixed StairSpec (evaluation); None samples the paper's generator
robot                   a registered robot's name (:mod:`stairbench.core.robots`: "default", our
                        Absolem-class robot, "absolem" or "jaguar") or a RobotSpec
control_period          seconds of physics per action; 0.3 s
max_steps               truncation horizon; the paper's 100 control steps
render_mode             None or "rgb_array" (backends that implement ``render``)
======================  ====================================================================

``reset(options={"stair": StairSpec})`` runs one episode on that staircase whatever ``stair`` says;
the task decides whether it is climbed or descended (``Task.stair``).

Observation ``(p_x, p_y, phi_front, phi_rear)``: the chassis origin's distances to the next nosing
ahead in the direction of travel (x forward, y up; past the last nosing, the last one) and the
measured flipper angles, within the task's bounds.  The robot's position is its chassis origin O,
the pose a localisation system reports; the instability I is taken at the centroid G, the whole
robot's centre of mass (``stairbench.benchmark.metrics``).  Noise, when asked for, corrupts p_x and
p_y only.  Action: ``(psi_front, psi_rear)`` normalised to [-1, 1] and mapped linearly to
[psi_min, psi_max].

Episode rules (paper IV): the robot starts D1 + D2 before the first nosing and earns reward once
within D2; success (terminated) by the task's rule (``Task.succeeded``; ascent: O is D4 beyond the
last nosing, on the upper landing); stuck (terminated) when the std of the last 25 x positions is
below 0.01 m; a tip-over (the chassis's z axis pointing down, forwards or backwards) or a
non-finite state terminates with a flag in ``info``; truncation at ``max_steps``.

Every step's ``info`` reports each term of the env's reward (``reward_<term>``), the chassis's
pose, I and P / P_max, and the episode's flags.  Where the task or the reward reads the chassis's
motion (descent, ``pitch-rate``, ``shock``), it adds the motion over the control period as the IMU
reads it (:class:`~stairbench.backends.base.Motion`): ``pitch_rate`` at the step,
``pitch_rate_mean`` and ``pitch_rate_peak`` of its magnitude, and ``vertical_accel_peak``; elsewhere
the engine does not read it at all.  The reset's and the last step's ``info`` name the staircase
(``stair_rise``, ``stair_angle``); the last step's adds ``episode_stats``, the quantities the paper
aggregates (with the motion: the episode's peaks, and G's x at the pitch rate's peak).

Registered by ``import stairbench`` under each task's id: ``StairClimb-v1`` (ascent) and
``StairDescent-v1`` (descent, whose history is in :mod:`stairbench.benchmark.tasks.descent`).
Version history of ``StairClimb`` (a change that can move learning results gets a new version, as
in Gymnasium):

* v1: the instability I at the centroid G, the whole robot's centre of mass in each engine (the
  NESM reward reads it; the chassis origin's reading is reported beside it as
  ``instability_chassis``); PyBullet's hull and flipper masses at their inertial frames, where the
  other engines put them.
* v0: I at the chassis origin O; PyBullet's link masses at the link frames (the hull's at O, each
  flipper pair's at its pivot), so Bullet's centroid sat 7.6 mm lower flat.  Removed: asking for it
  raises Gymnasium's ``DeprecatedEnv``, which names ``StairClimb-v1``.
"""

from __future__ import annotations

import bisect
import math
import time
from collections import deque

import gymnasium as gym
import numpy as np

from stairbench.backends import Pose, make_backend
from stairbench.backends.base import Motion
from stairbench.benchmark.metrics import chassis_instability, footprint_points, footprint_ratio, instability
from stairbench.benchmark.noise import noise_xi
from stairbench.benchmark.tasks import DEFAULT_TASK, get_task
from stairbench.core.robots import robot_named
from stairbench.core.spec import DEFAULT_ROBOT, Layout, RobotSpec, StairSpec, sample_staircase
from stairbench.rewards import StepMeasures, make_reward, reads_motion

STUCK_WINDOW = 25
STUCK_STD = 0.01
TIPPED_UP_COMPONENT = 0.0
AT_REST = Motion(0.0, 0.0, 0.0, 0.0)
UNREAD = Motion(math.nan, math.nan, math.nan, math.nan)  # the motion of a task and reward that do not read it
MOTION_INFO = ("pitch_rate", "pitch_rate_mean", "pitch_rate_peak", "vertical_accel_peak")
NOTHING_MEASURED = StepMeasures(0.0, 0.0, 1.0, False)


def spaces(robot: RobotSpec, task: str = DEFAULT_TASK) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    """The observation space (p_x, p_y, phi_front, phi_rear) and the normalised action space; a
    stored policy is rebuilt on them without an engine."""
    low, high = get_task(task).observation_bounds(robot)
    return (
        gym.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32),
        gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32),
    )


class NonFiniteAction(ValueError):
    """An action with a NaN or an infinity: the policy that gave it has diverged."""


class TraversalEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}  # noqa: RUF012  (Gymnasium's own attribute)
    layout: Layout  # the episode's distances, set by reset()

    def __init__(
        self,
        backend: str = "mujoco",
        reward: str = "default",
        noise: str = "none",
        stair: StairSpec | None = None,
        robot: str | RobotSpec = DEFAULT_ROBOT,
        control_period: float = 0.3,
        max_steps: int = 100,
        render_mode: str | None = None,
        task: str = DEFAULT_TASK,
    ):
        self.task = get_task(task)
        if stair is not None and not isinstance(stair, StairSpec):
            raise ValueError(f"stair must be a StairSpec or None, got {type(stair).__name__}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.reward_name, self.noise_name = reward, noise
        self.reward_fn = make_reward(reward)
        self.xi = noise_xi(noise)
        robot = robot_named(robot)
        self.robot, self.fixed_stair = robot, stair
        self.max_steps, self.render_mode = max_steps, render_mode
        self.backend = make_backend(backend, robot, control_period)
        self.reads_motion = self.task.reads_motion or reads_motion(reward)
        self.backend.read_motion = self.reads_motion
        self._zero_terms = {f"reward_{term}": 0.0 for term in self.reward_fn(NOTHING_MEASURED)}
        self.physics_seconds = 0.0  # wall time spent inside the engine, for the runner's report

        self._obs_lo, self._obs_hi = self.task.observation_bounds(robot)
        self._sigma = self.xi * np.array([1.0, robot.h_critical])
        self.observation_space, self.action_space = spaces(robot, task)
        self.measures = NOTHING_MEASURED  # the last step's StepMeasures, which the calibration's tallies read

    # ---- mapping between the normalised action and flipper angles -------------------------
    def action_to_angles(self, action: np.ndarray) -> np.ndarray:
        lo, hi = self.robot.psi_min, self.robot.psi_max
        return lo + (np.clip(action, -1.0, 1.0) + 1.0) * 0.5 * (hi - lo)

    def angles_to_action(self, angles: np.ndarray) -> np.ndarray:
        lo, hi = self.robot.psi_min, self.robot.psi_max
        return (2.0 * (np.asarray(angles, dtype=np.float64) - lo) / (hi - lo) - 1.0).astype(np.float32)

    def _angle(self, a: float) -> float:
        """One normalised action component to its flipper angle; plain floats on the hot path."""
        lo, hi = self.robot.psi_min, self.robot.psi_max
        return lo + (min(max(a, -1.0), 1.0) + 1.0) * 0.5 * (hi - lo)

    def _validated(self, action) -> tuple[float, float]:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,) = (psi_front, psi_rear), got shape {a.shape}")
        front, rear = float(a[0]), float(a[1])
        if not (math.isfinite(front) and math.isfinite(rear)):
            raise NonFiniteAction(f"action must be finite, got {a.tolist()}")
        return front, rear

    # ---- gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        stair = (options or {}).get("stair") or self.fixed_stair or sample_staircase(self.np_random, self.robot)
        stair = self.task.stair(stair)
        self.layout = Layout(self.robot, stair)
        self.backend.build(stair)
        self.backend.reset(self.layout.start_x, (0.0, 0.0))
        self._t = 0
        self.measures = NOTHING_MEASURED
        self._covered = self.layout.reward_start_x
        self._xs: deque[float] = deque(maxlen=STUCK_WINDOW)
        self._return = 0.0
        self._sum_i = self._n_i = 0.0
        self._sum_i_chassis = self._n_i_chassis = 0.0
        self._sum_p = self._sum_p_incline = 0.0
        self._peak_pitch_rate = self._peak_vertical_accel = 0.0
        self._peak_at = math.nan
        chassis = self.backend.chassis_pose()
        info = self._info(chassis, {}, instab=0.0, instab_chassis=0.0, proj=1.0, flags={}, motion=AT_REST)
        info.update(self._stair_info())
        return self._observe(chassis), info

    def step(self, action):
        front_action, rear_action = self._validated(action)
        self.backend.set_flippers(self._angle(front_action), self._angle(rear_action))
        started = time.perf_counter()
        self.backend.step()
        self.physics_seconds += time.perf_counter() - started
        self._t += 1
        motion = self.backend.motion() if self.reads_motion else UNREAD

        chassis = self.backend.chassis_pose()
        front, rear = self.backend.flipper_poses()
        centroid = self.backend.centre_of_mass()
        footprint = footprint_points(self.robot, chassis, front, rear)
        # every component of the three poses enters the footprint (0 * nan is nan), so one check
        # covers them; the centre of mass is a weighted sum of engine positions and gets its own
        if not (np.isfinite(footprint).all() and np.isfinite(centroid).all()):
            flags = {"physics_blowup": True}
            self.measures = NOTHING_MEASURED
            info = self._info(chassis, {}, instab=0.0, instab_chassis=0.0, proj=0.0, flags=flags, motion=AT_REST)
            return self._obs_lo.astype(np.float32), 0.0, True, False, self._finish(info)

        x = float(chassis.pos[0])
        g_x = float(centroid[0])
        progress = self._advance(x)
        instab = instability(self.layout, centroid)
        instab_chassis = chassis_instability(self.layout, chassis.pos)
        proj = footprint_ratio(self.layout, footprint, g_x)
        on_incline = self.layout.on_incline(g_x)
        tipped_over = float(chassis.rot[2, 2]) < TIPPED_UP_COMPONENT
        self.measures = StepMeasures(
            progress, instab, proj, on_incline, motion.mean_pitch_rate, tipped_over, motion.peak_pitch_rate
        )
        terms = self.reward_fn(self.measures)
        reward = float(sum(terms.values()))
        if not math.isfinite(reward):
            raise ValueError(
                f"reward {self.reward_name!r} gave {reward} ({terms}); a reward that reads the motion "
                "(pitch_rate, peak_pitch) is registered with reads_motion=True"
            )
        if self.reads_motion:  # the episode's peaks, which episode_stats reports only then
            if motion.peak_pitch_rate > self._peak_pitch_rate:
                self._peak_pitch_rate, self._peak_at = motion.peak_pitch_rate, g_x
            self._peak_vertical_accel = max(self._peak_vertical_accel, motion.peak_vertical_accel)

        self._return += reward
        self._sum_p += proj
        if on_incline:
            self._sum_i += instab
            self._sum_p_incline += proj
            self._n_i += 1
        if self.layout.on_incline(x):
            self._sum_i_chassis += instab_chassis
            self._n_i_chassis += 1
        self._xs.append(x)

        arrived = not tipped_over and self.task.succeeded(self.layout, chassis, footprint, self.backend, motion)
        flags = {"success": arrived, "tipped_over": tipped_over, "stuck": self._stuck()}
        terminated = any(flags.values())
        truncated = not terminated and self._t >= self.max_steps
        info = self._info(
            chassis, terms, instab=instab, instab_chassis=instab_chassis, proj=proj, flags=flags, motion=motion
        )
        if terminated or truncated:
            info = self._finish(info)
        return self._observe(chassis), reward, terminated, truncated, info

    # ---- helpers --------------------------------------------------------------------------------
    def _stuck(self) -> bool:
        """Std of the last STUCK_WINDOW x positions below STUCK_STD (in plain floats: 25 values)."""
        if len(self._xs) < STUCK_WINDOW:
            return False
        mean = sum(self._xs) / STUCK_WINDOW
        return math.sqrt(sum((v - mean) ** 2 for v in self._xs) / STUCK_WINDOW) < STUCK_STD

    def _advance(self, x: float) -> float:
        """Delta x / ||D_max|| over ground not rewarded before."""
        lay = self.layout
        reached = min(max(x, self._covered), lay.goal_x)
        gained = (reached - lay.reward_start_x) / lay.d_max - (self._covered - lay.reward_start_x) / lay.d_max
        self._covered = reached
        return gained

    def true_observation(self, chassis: Pose | None = None) -> np.ndarray:
        """The noiseless observation (p_x, p_y, phi_front, phi_rear) as float64."""
        g = (chassis or self.backend.chassis_pose()).pos
        x, z = float(g[0]), float(g[2])
        nosing_x, nosing_z = self.layout.nosings_xz
        k = min(bisect.bisect_right(nosing_x, x), len(nosing_x) - 1)
        front, rear = self.backend.flipper_angles()
        return np.array([nosing_x[k] - x, nosing_z[k] - z, front, rear])

    def _observe(self, chassis: Pose) -> np.ndarray:
        obs = self.true_observation(chassis)
        if self.xi > 0:
            obs[:2] += self.np_random.normal(0.0, self._sigma)
        return np.clip(obs, self._obs_lo, self._obs_hi).astype(np.float32)

    def _info(
        self,
        pose: Pose,
        terms: dict[str, float],
        instab: float,
        instab_chassis: float,
        proj: float,
        flags: dict,
        motion: Motion,
    ) -> dict:
        lay = self.layout
        info = {
            "progress": (self._covered - lay.reward_start_x) / lay.d_max,
            "x": float(pose.pos[0]),
            "z": float(pose.pos[2]),
            "pitch": float(math.atan2(pose.rot[2, 0], pose.rot[0, 0])),
            "instability": instab,
            "instability_chassis": instab_chassis,
            "projection": proj,
            "success": False,
            "tipped_over": False,
            "stuck": False,
            "physics_blowup": False,
        }
        if self.reads_motion:
            info.update(zip(MOTION_INFO, (motion.pitch_rate, motion.mean_pitch_rate, motion.peak_pitch_rate,
                                          motion.peak_vertical_accel)))  # fmt: skip
        info.update(flags)
        info.update(self._zero_terms)
        info.update({f"reward_{k}": v for k, v in terms.items()})
        return info

    def _stair_info(self) -> dict:
        return {"stair_rise": self.layout.stair.rise, "stair_angle": self.layout.stair.angle}

    def _finish(self, info: dict) -> dict:
        """Add the staircase and the episode's summary, the quantities the paper aggregates."""
        info.update(self._stair_info())
        info["episode_stats"] = {
            "return": self._return,
            "length": self._t,
            "success": bool(info["success"]),
            "progress": info["progress"],
            "instability": self._sum_i / self._n_i if self._n_i else 0.0,
            "instability_chassis": self._sum_i_chassis / self._n_i_chassis if self._n_i_chassis else 0.0,
            "projection": self._sum_p / self._t if self._t else 1.0,
            # over I's window only; an episode that never brings G over the incline has no such mean
            "projection_incline": self._sum_p_incline / self._n_i if self._n_i else math.nan,
            "tipped_over": bool(info["tipped_over"]),
        }
        if self.reads_motion:
            info["episode_stats"].update(
                {
                    "peak_pitch_rate": self._peak_pitch_rate,
                    # G's x at the control step whose period held the peak: where in the traversal it fell
                    "peak_pitch_rate_x": self._peak_at,
                    "peak_vertical_accel": self._peak_vertical_accel,
                }
            )
        return info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.backend.render()

    def close(self):
        self.backend.close()

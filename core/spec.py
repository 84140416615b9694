"""Backend-agnostic geometry of the task: the robot, the staircase and the paper's derived quantities.

Every physics backend builds its world from these two frozen dataclasses and nothing else, so the
MuJoCo, PyBullet and DART worlds cannot drift apart.  Frame conventions shared by all backends:

* x points along the staircase in the direction of travel, z up, y to the robot's left; the robot
  drives along +x, up an ascending staircase and down a descending one (``StairSpec.descending``).
* The robot's position is its chassis frame origin O, the midpoint of the main-track axle line:
  the observation, the progress and success are measured there.  The robot *centroid* G of the
  instability I is the whole robot's centre of mass (``stairbench.backends.geometry.centre_of_mass``).
* Flipper angle phi is measured in the flipper's own frame: 0 = collinear with the main track,
  positive = tip raised above the track plane, for the front and the rear flipper alike.
* Ascending, the first riser stands at x = 0; the nosing of step k (k = 1..n_steps) is at
  (x, z) = ((k - 1) * tread, k * rise).  The top of step ``n_steps`` is the upper landing.
* Descending (the task decides, ``stairbench.benchmark.tasks``), the same staircase is mirrored
  about x = 0 and shifted by its last nosing, so that the robot keeps its heading: the upper landing
  lies before x = 0, the nosings are met in travel order at
  (x, z) = ((k - 1) * tread, (n_steps - k + 1) * rise), and the last riser, under the last nosing,
  drops to the ground.  The first and the last nosing keep their x, so the episode's distances
  (``Layout``) are the same both ways.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import cached_property

import numpy as np

PAIRS = ("front", "rear")


@dataclass(frozen=True)
class RobotSpec:
    """An articulated tracked vehicle with front and rear flippers (Absolem/NIFTi class).

    Default dimensions follow the NIFTi UGV "Absolem" (BlueBotics, used in the EU NIFTi and TRADR
    projects): main tracks about 0.50 m between axles with wheels of about 0.09 m radius, four
    flippers of about 0.33 m, roughly 0.40 m wide and 20-25 kg (Kruijff et al., "Designing,
    developing, and deploying systems to support human-robot teams in disaster response",
    Advanced Robotics 28(23), 2014; Pecka et al., "Controlling robot morphology from incomplete
    measurements", IEEE TIE 64(2), 2017).  The front flippers are driven together, as are the rear
    ones, because the paper commands one angle per flipper pair.

    ==========================  =====================================================  ========
    field                       meaning                                                unit
    ==========================  =====================================================  ========
    track_length                l: distance between the main track's end axles         m
    flipper_length              d: flipper pivot (main end axle) to flipper tip axle   m
    height                      h in H_critical = h + d sin(pi/4): track height 2r     m
    width                       outer width over the flipper tracks                    m
    track_width                 width of one main track                                m
    flipper_track_width         width of one flipper track (the front pair's, and the  m
                                rear pair's unless ``rear_flipper_track_width``)
    wheel_radius                radius of the main-track wheels and flipper root       m
    flipper_tip_radius          radius of the flipper's tip wheel (flippers taper;     m
                                the rear's too unless ``rear_flipper_tip_radius``)
    wheel_spacing_max           largest axle spacing; sets the depth of the notches    m
                                between neighbouring wheels (``track_notch_depth``)
    chassis_mass                chassis with batteries and main-track wheels' frame    kg
    flipper_mass                one flipper pair (left + right) without wheels         kg
    wheels_mass                 all wheels together, split equally over the axles      kg
                                unless ``flipper_axle_mass``
    phi_min, phi_max            flipper joint range                                    rad
    psi_min, psi_max            commanded flipper range, strictly inside the joints    rad
    track_speed                 belt speed the track servos aim for                    m/s
    wheel_torque_max            effort cap of each axle's drive                        N m
    flipper_torque_max          effort cap of each flipper-pair servo                  N m
    flipper_speed_max           fastest a flipper servo turns (gear-limited)           rad/s
    track_gap                   lateral gap between a main track and its flipper       m
    hull                        the hull box's (length, width, height), or None: the   m
                                track length, the width between the main tracks less
                                2 cm, 0.14 m
    hull_z                      the hull box's centre above the main axle line         m
    hull_x                      the hull box's centre ahead of the axles' midpoint     m
    hull_mass_centre            (x, z) of the hull's mass in the chassis frame, or     m
                                None: the box's centre
    rear_flipper_track_width    the rear pair's track width, or None: the front's      m
    rear_flipper_tip_radius     the rear pair's tip wheel radius, or None: the front's m
    flipper_axle_mass           one flipper axle's wheels, or None: every axle the     kg
                                same share of ``wheels_mass``
    ==========================  =====================================================  ========

    Each flipper pair's outer face is at ``width / 2``; the narrower pair sits ``track_gap``
    outboard of the main tracks, and a wider one reaches inboard over them (the robot's parts
    touch the terrain only, never each other).

    The fields from ``track_gap`` on came with the second and third robots; at their defaults the
    robot is what it was before, and :meth:`hash_fields` leaves them out, so that no stored run's
    config hash moves.  Named presets are in :mod:`stairbench.core.robots`.
    """

    track_length: float = 0.50
    flipper_length: float = 0.33
    height: float = 0.18
    width: float = 0.43
    track_width: float = 0.08
    flipper_track_width: float = 0.05
    wheel_radius: float = 0.09
    flipper_tip_radius: float = 0.06
    wheel_spacing_max: float = 0.06
    chassis_mass: float = 18.0
    flipper_mass: float = 1.0
    wheels_mass: float = 3.75
    phi_min: float = -math.pi / 4 - 0.15
    phi_max: float = math.pi / 2 + 0.15
    psi_min: float = -math.pi / 4
    psi_max: float = math.pi / 2
    track_speed: float = 0.6
    wheel_torque_max: float = 10.0
    flipper_torque_max: float = 120.0
    flipper_speed_max: float = 0.55
    track_gap: float = 0.005
    hull: tuple[float, float, float] | None = None
    hull_z: float = 0.01
    hull_x: float = 0.0
    hull_mass_centre: tuple[float, float] | None = None
    rear_flipper_track_width: float | None = None
    rear_flipper_tip_radius: float | None = None
    flipper_axle_mass: float | None = None

    def __post_init__(self) -> None:
        positive = (
            "track_length",
            "flipper_length",
            "height",
            "width",
            "track_width",
            "flipper_track_width",
            "wheel_radius",
            "flipper_tip_radius",
            "wheel_spacing_max",
            "chassis_mass",
            "flipper_mass",
            "wheels_mass",
            "track_speed",
            "wheel_torque_max",
            "flipper_torque_max",
            "flipper_speed_max",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"RobotSpec.{name} must be a finite number > 0, got {value!r}")
        if not (self.phi_min < self.psi_min < self.psi_max < self.phi_max):
            raise ValueError(
                "RobotSpec needs phi_min < psi_min < psi_max < phi_max, got "
                f"{self.phi_min:.3f}, {self.psi_min:.3f}, {self.psi_max:.3f}, {self.phi_max:.3f}"
            )
        for name in ("rear_flipper_track_width", "rear_flipper_tip_radius", "flipper_axle_mass"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"RobotSpec.{name} must be None or a finite number > 0, got {value!r}")
        if max(self.tip_radius_of(pair) for pair in PAIRS) > self.wheel_radius:
            raise ValueError("RobotSpec's flipper tip radii must not exceed wheel_radius (flippers taper)")
        if self.wheel_spacing_max >= 2 * self.smallest_tip_radius:
            raise ValueError(
                "RobotSpec.wheel_spacing_max must be below twice the smaller flipper tip radius so that the "
                f"wheels of every track overlap, got {self.wheel_spacing_max} >= {2 * self.smallest_tip_radius}"
            )
        if 2 * (self.track_width + self.narrower_flipper_width) >= self.width:
            raise ValueError("RobotSpec.width must exceed the two main tracks plus the two flipper tracks")
        if self.flipper_axle_mass is not None:
            main = self.wheels_mass - 2 * len(self.flipper_wheel_s) * self.flipper_axle_mass
            if main <= 0:
                raise ValueError(
                    f"RobotSpec.flipper_axle_mass {self.flipper_axle_mass} kg leaves no mass of wheels_mass "
                    f"{self.wheels_mass} kg for the main track's {len(self.main_wheel_x)} axles"
                )
        if self.hull_mass_centre is not None and not (
            isinstance(self.hull_mass_centre, tuple)
            and len(self.hull_mass_centre) == 2
            and all(math.isfinite(v) for v in self.hull_mass_centre)
        ):
            raise ValueError(
                f"RobotSpec.hull_mass_centre must be None or a tuple (x, z) in m, got {self.hull_mass_centre!r}"
            )
        if not (math.isfinite(self.track_gap) and 0 <= self.track_gap):
            raise ValueError(f"RobotSpec.track_gap must be a finite number >= 0 m, got {self.track_gap!r}")
        if self.hull is not None:
            if not (
                isinstance(self.hull, tuple)
                and len(self.hull) == 3
                and all(math.isfinite(v) and v > 0 for v in self.hull)
            ):
                raise ValueError(
                    f"RobotSpec.hull must be None or a tuple (length, width, height) > 0 m, got {self.hull!r}"
                )
            if self.hull[1] / 2 >= self.main_track_y - self.track_width / 2:
                raise ValueError(
                    f"RobotSpec.hull's width {self.hull[1]} m must fit between the main tracks' inner "
                    f"edges, {2 * (self.main_track_y - self.track_width / 2):.3f} m apart"
                )
        for name in ("hull_z", "hull_x"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"RobotSpec.{name} must be a finite number, got {getattr(self, name)!r}")

    @classmethod
    def from_config(cls, fields: dict) -> RobotSpec:
        """The spec a run's config records: JSON stores the hull's tuples as lists."""
        parsed: dict = {name: tuple(v) if isinstance(v, list) else v for name, v in fields.items()}
        return cls(**parsed)

    def hash_fields(self) -> dict:
        """The fields a run's config hash is of: every field, except those added with the other robots
        while they keep their defaults (so that the default robot's runs keep their hashes)."""
        fields = asdict(self)
        for name in ADDED_FIELDS:
            if fields[name] == RobotSpec.__dataclass_fields__[name].default:
                del fields[name]
        return fields

    @property
    def total_mass(self) -> float:
        return self.chassis_mass + 2 * self.flipper_mass + self.wheels_mass

    @property
    def n_axles(self) -> int:
        return len(self.main_wheel_x) + 2 * len(self.flipper_wheel_s)

    @property
    def axle_mass(self) -> float:
        """One main-track axle's wheel pair: how finely a track is discretised must not change the
        robot's mass."""
        if self.flipper_axle_mass is None:
            return self.wheels_mass / self.n_axles
        return (self.wheels_mass - 2 * len(self.flipper_wheel_s) * self.flipper_axle_mass) / len(self.main_wheel_x)

    @property
    def flipper_wheel_mass(self) -> float:
        """One flipper axle's wheel pair."""
        return self.axle_mass if self.flipper_axle_mass is None else self.flipper_axle_mass

    def flipper_width_of(self, pair: str) -> float:
        """The ``front`` or ``rear`` flipper pair's track width."""
        rear = self.rear_flipper_track_width
        return rear if pair == "rear" and rear is not None else self.flipper_track_width

    def tip_radius_of(self, pair: str) -> float:
        """The ``front`` or ``rear`` flipper pair's tip wheel radius."""
        rear = self.rear_flipper_tip_radius
        return rear if pair == "rear" and rear is not None else self.flipper_tip_radius

    @property
    def narrower_flipper_width(self) -> float:
        return min(self.flipper_width_of(pair) for pair in PAIRS)

    @property
    def smallest_tip_radius(self) -> float:
        return min(self.tip_radius_of(pair) for pair in PAIRS)

    @property
    def track_notch_depth(self) -> float:
        """Deepest notch between two neighbouring wheels, below their common tangent.

        A real belt has none; a stair nosing caught in such a notch wedges the robot (the wheels on
        either side push against each other) until the flippers shake it free, so the notches must
        stay small against the nosing (REPRODUCE.md).  Flipper wheels taper, so their notch is
        bounded with the tip radius.
        """

        def notch(spacing: float, radius: float) -> float:
            return radius - math.sqrt(radius**2 - (spacing / 2) ** 2)

        main = notch(float(np.diff(self.main_wheel_x).max()), self.wheel_radius)
        flipper = notch(float(np.diff((0.0, *self.flipper_wheel_s)).max()), self.smallest_tip_radius)
        return max(main, flipper)

    @property
    def main_wheel_x(self) -> tuple[float, ...]:
        """Axle x positions of the main-track wheels in the chassis frame, end axles included."""
        n = math.ceil(self.track_length / self.wheel_spacing_max) + 1
        return tuple(float(x) for x in np.linspace(-self.track_length / 2, self.track_length / 2, n))

    @property
    def flipper_wheel_s(self) -> tuple[float, ...]:
        """Axle distances from the flipper pivot of the flipper wheels (the pivot wheel is the main track's)."""
        n = math.ceil(self.flipper_length / self.wheel_spacing_max)
        return tuple(float(s) for s in np.linspace(self.flipper_length / n, self.flipper_length, n))

    def flipper_wheel_radius(self, s: float, pair: str = "front") -> float:
        """Radius of the flipper wheel at distance s from the pivot: linear taper to the tip."""
        return self.wheel_radius + (self.tip_radius_of(pair) - self.wheel_radius) * s / self.flipper_length

    @property
    def main_track_y(self) -> float:
        """Lateral offset of each main track's centre line: ``track_gap`` inboard of the narrower
        flipper pair."""
        return self.width / 2 - self.narrower_flipper_width - self.track_gap - self.track_width / 2

    def flipper_track_y_of(self, pair: str) -> float:
        """Lateral offset of the ``front`` or ``rear`` flipper track's centre line, its outer face at
        ``width / 2``."""
        return self.width / 2 - self.flipper_width_of(pair) / 2

    @property
    def flipper_track_y(self) -> float:
        """Lateral offset of each front flipper track's centre line (outboard of the main tracks)."""
        return self.flipper_track_y_of("front")

    @property
    def h_critical(self) -> float:
        """H_critical = h + d sin(pi/4): the tallest rise the robot is expected to negotiate."""
        return self.height + self.flipper_length * math.sin(math.pi / 4)

    @property
    def px_bounds(self) -> tuple[float, float]:
        return (0.0, 1.0)

    @property
    def py_bounds(self) -> tuple[float, float]:
        return (-self.flipper_length * math.sin(math.pi / 4), self.h_critical)

    @property
    def d2(self) -> float:
        """D2 = d + l/2: the reward starts this far before the first riser."""
        return self.flipper_length + self.track_length / 2

    @property
    def d4(self) -> float:
        """D4 = d + l/2: success once O is this far beyond the last nosing."""
        return self.d2

    @property
    def d1(self) -> float:
        """D1, the unrewarded run-up before D2.  The paper gives no value; one track length lets the
        tracks reach their speed before the rewarded zone."""
        return self.track_length

    @property
    def rise_range(self) -> tuple[float, float]:
        return (0.5 * self.h_critical, 0.8 * self.h_critical)

    def footprint_length(self) -> float:
        """Length of the flat robot's track footprint: l + 2d."""
        return self.track_length + 2 * self.flipper_length

    @property
    def p_max(self) -> float:
        """P_max: support-polygon area of the flat robot lying on a plane (flippers flat)."""
        return self.footprint_length() * self.width

    def h_max(self, beta: float) -> float:
        """H_max: the largest instability I reachable on an incline of angle beta.

        The paper's printed formula subtracts l*d (m^2) from lengths, so we use its stated meaning:
        G's height over A' when the robot pivots on its lower foothold, the rear flipper tip, with
        phi_rear = phi_min.  G can rise at most the tip-to-G distance above that foothold; cos(beta)
        keeps the paper's incline factor, and the resting height r is subtracted as the chassis
        reading of I subtracts it (``metrics.chassis_instability``).
        """
        tip_x = -self.track_length / 2 - self.flipper_length * math.cos(self.phi_min)
        tip_z = self.flipper_length * math.sin(self.phi_min)
        reach = math.hypot(tip_x, tip_z) + self.tip_radius_of("rear")
        return math.cos(beta) * reach - self.wheel_radius


@dataclass(frozen=True)
class StairSpec:
    """A straight staircase of ``n_steps`` equal steps followed by an upper landing.

    ============  ====================================================  =====
    field         meaning                                               unit
    ============  ====================================================  =====
    rise          H_rise, height of every step                          m
    angle         beta, stair inclination, strictly inside (0, 90) deg  rad
    n_steps       number of steps; the top of the last is the landing   -
    landing       length of the upper landing                           m
    width         lateral width of the staircase                        m
    friction      Coulomb friction of the robot-terrain pair            -
    descending    False: climbed along +x; True: descended along +x     -
    ============  ====================================================  =====
    """

    rise: float
    angle: float
    n_steps: int = 5
    landing: float = 2.5
    width: float = 2.0
    friction: float = 0.9
    descending: bool = False

    def __post_init__(self) -> None:
        if not (isinstance(self.rise, (int, float)) and math.isfinite(self.rise) and self.rise > 0):
            raise ValueError(f"StairSpec.rise must be a finite number > 0 m, got {self.rise!r}")
        if not (isinstance(self.angle, (int, float)) and 0 < self.angle < math.pi / 2):
            raise ValueError(f"StairSpec.angle must be in (0, pi/2) rad, i.e. (0 deg, 90 deg), got {self.angle!r} rad")
        if not (isinstance(self.n_steps, int) and self.n_steps >= 1):
            raise ValueError(f"StairSpec.n_steps must be an integer >= 1, got {self.n_steps!r}")
        for name in ("landing", "width", "friction"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"StairSpec.{name} must be a finite number > 0, got {value!r}")
        if not isinstance(self.descending, bool):
            raise ValueError(f"StairSpec.descending must be True or False, got {self.descending!r}")

    @cached_property
    def tread(self) -> float:
        """D_tread = H_rise / tan(beta)."""
        return self.rise / math.tan(self.angle)

    @cached_property
    def nosings(self) -> np.ndarray:
        """(n_steps, 2) array of nosing positions (x, z), in the order the robot meets them."""
        k = np.arange(1, self.n_steps + 1)
        steps_up = self.n_steps + 1 - k if self.descending else k
        return np.stack([(k - 1) * self.tread, steps_up * self.rise], axis=1)

    @cached_property
    def last_nosing_x(self) -> float:
        return (self.n_steps - 1) * self.tread

    @cached_property
    def top_height(self) -> float:
        return self.n_steps * self.rise

    def surface_height(self, x: float) -> float:
        """Height of the terrain surface at x."""
        if self.descending:
            if x <= 0:
                return self.top_height
            return max(0, self.n_steps - math.ceil(x / self.tread)) * self.rise
        if x < 0:
            return 0.0
        return min(self.n_steps, math.floor(x / self.tread) + 1) * self.rise

    def boxes(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Solid boxes as (centre, half_extents) that make the staircase.

        Each step is one box from the ground to its top that runs on to the end of the landing, so
        boxes overlap rather than abut: there is no seam on a tread for a wheel to catch.  Descending,
        each runs back from its nosing to the start of the upper landing.
        """
        if self.descending:
            start = -self.landing
            return [
                (np.array([(start + x) / 2, 0.0, z / 2]), np.array([(x - start) / 2, self.width / 2, z / 2]))
                for x, z in self.nosings.tolist()
            ]
        end = self.last_nosing_x + self.landing
        out = []
        for k in range(1, self.n_steps + 1):
            x0, top = (k - 1) * self.tread, k * self.rise
            centre = np.array([(x0 + end) / 2, 0.0, top / 2])
            half = np.array([(end - x0) / 2, self.width / 2, top / 2])
            out.append((centre, half))
        return out


@dataclass(frozen=True)
class Layout:
    """Where an episode starts and ends for one robot on one staircase (paper Fig. 2); the
    distances are cached because the env reads them every step."""

    robot: RobotSpec
    stair: StairSpec

    @cached_property
    def start_x(self) -> float:
        """O starts D1 + D2 before the first riser."""
        return -(self.robot.d1 + self.robot.d2)

    @cached_property
    def reward_start_x(self) -> float:
        return -self.robot.d2

    @cached_property
    def goal_x(self) -> float:
        return self.stair.last_nosing_x + self.robot.d4

    @cached_property
    def d_max(self) -> float:
        """||D_max||: rewarded distance, from where reward starts to the goal, so a success returns 1."""
        return self.goal_x - self.reward_start_x

    @cached_property
    def incline_tangent(self) -> np.ndarray:
        """Unit (x, z) direction of the plane A' through the nosings, in the direction of travel."""
        b = -self.stair.angle if self.stair.descending else self.stair.angle
        return np.array([math.cos(b), math.sin(b)])

    @cached_property
    def incline_normal(self) -> np.ndarray:
        """Unit normal (x, z) of the plane A' through the nosings, pointing up (back when climbing,
        forward when descending)."""
        b = -self.stair.angle if self.stair.descending else self.stair.angle
        return np.array([-math.sin(b), math.cos(b)])

    @cached_property
    def nosings_xz(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The nosings' x and z as plain floats, for the observation's lookup every step."""
        return tuple(self.stair.nosings[:, 0].tolist()), tuple(self.stair.nosings[:, 1].tolist())

    def on_incline(self, x: float) -> bool:
        """Whether G's projection lies between the first and the last nosing."""
        return 0.0 <= x <= self.stair.last_nosing_x


ADDED_FIELDS = (
    "track_gap",
    "hull",
    "hull_z",
    "hull_x",
    "hull_mass_centre",
    "rear_flipper_track_width",
    "rear_flipper_tip_radius",
    "flipper_axle_mass",
)


def table_one(robot: RobotSpec = RobotSpec()) -> dict[str, StairSpec]:
    """Table I of the paper: the small, medium and big evaluation staircases for this robot."""
    lo, hi = robot.rise_range
    b_lo, b_hi = BETA_RANGE
    return {
        "small": StairSpec(rise=lo, angle=b_lo),
        "medium": StairSpec(rise=0.5 * (lo + hi), angle=0.5 * (b_lo + b_hi)),
        "big": StairSpec(rise=hi, angle=b_hi),
    }


BETA_RANGE = (math.radians(20.0), math.radians(30.0))
DEFAULT_ROBOT = RobotSpec()
SMALL, MEDIUM, BIG = (table_one(DEFAULT_ROBOT)[k] for k in ("small", "medium", "big"))
TABLE_I = {"small": SMALL, "medium": MEDIUM, "big": BIG}


def sample_staircase(rng: np.random.Generator, robot: RobotSpec = DEFAULT_ROBOT) -> StairSpec:
    """The paper's per-episode generator: rise ~ U[0.5, 0.8] H_critical, beta ~ U[20, 30] deg,
    tread = rise / tan(beta)."""
    rise = float(rng.uniform(*robot.rise_range))
    angle = float(rng.uniform(*BETA_RANGE))
    return StairSpec(rise=rise, angle=angle)


HELD_OUT_GRID = 4


def check_held_out_grid(grid) -> int:
    """An even grid size: an odd one has the ranges' midpoint, the medium Table I staircase, as a cell centre."""
    if not (isinstance(grid, int) and grid >= 2 and grid % 2 == 0):
        raise ValueError(
            f"the held-out grid needs an even integer size >= 2 (an odd one contains the medium "
            f"Table I staircase), got {grid!r}"
        )
    return grid


def held_out_stairs(grid: int = HELD_OUT_GRID, robot: RobotSpec = DEFAULT_ROBOT) -> list[StairSpec]:
    """The centres of a ``grid`` x ``grid`` partition of the generator's rise and angle ranges: they
    span what training sees without containing any Table I staircase (corners and centre)."""
    check_held_out_grid(grid)
    lo, hi = robot.rise_range
    fractions = (np.arange(grid) + 0.5) / grid
    return [
        StairSpec(rise=float(lo + f * (hi - lo)), angle=float(BETA_RANGE[0] + g * (BETA_RANGE[1] - BETA_RANGE[0])))
        for f in fractions
        for g in fractions
    ]

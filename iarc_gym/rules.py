"""Every number of IARC Mission 7, as data.

:class:`MissionRules` is a frozen dataclass whose fields are the constants of the mission
(arena, ground-robot firmware, obstacles, scoring, UAV limits) in SI units: metres,
seconds, radians, metres per second. The simulation kernels receive their numbers from
it (through :meth:`MissionRules.kernel_params`) and hold no literal that a rule could
change.

Where public sources disagree (``docs/rules.md``, "Where the sources disagree"), the
disagreement is a field, the official ground-robot firmware for the iRobot Create 1 is
the default, and the named presets below give the other readings:

=============  =========================================================================
preset         what differs from the default
=============  =========================================================================
``firmware``   the default: Create 1 timings (2.456 s per 180 deg), trajectory noise
               from a wheel-speed offset uniform in [-0.032, 0.031] m/s for 850 ms
               (about +/-12 deg), turns performed as timed spins
``create2``    firmware v2.2 on the Create 2: 2.150 s per 180 deg, 0.235 m wheelbase
``thesis``     chapter 4 of the thesis: every turn instant (the velocity vector is
               rotated, equation 4.1), noise a clockwise turn of up to 20 deg
``rules_text`` the competition's text: noise turn uniform in +/-20 deg over 850 ms
=============  =========================================================================

Frame (see ``docs/architecture.md``)::

            y = +10  green line of UAV 0 (north)
        +---------------------------+
        |                           |
        |             ^ y           |
  white |             |             | white
        |             o---> x       |
        |                           |
        |                           |
        +---------------------------+
            y = -10  red line of UAV 0 (south); green line of UAV 1 in 7b

Headings are counter-clockwise from +x; "clockwise" in the rules is a negative change.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields

import numpy as np

__all__ = ["MissionRules", "PRESETS", "get_rules", "preset_names"]


_BOOL_FIELDS = ("instant_turns", "uav_collision_is_fault", "fault_ends_match")
_INT_FIELDS = ("n_targets", "n_obstacles", "max_faults", "success_herded", "contact_iterations")

_POSITIVE = (
    "arena_size",
    "grid_spacing",
    "time_limit",
    "target_start_radius",
    "obstacle_circle_radius",
    "target_radius",
    "target_height",
    "noise_period",
    "wheelbase",
    "reverse_period",
    "obstacle_radius",
    "ceiling",
)
"""Fields that must be > 0."""
_NON_NEGATIVE = (
    "target_speed",
    "noise_duration",
    "reverse_angle",
    "reverse_duration",
    "touch_angle",
    "touch_duration",
    "obstacle_speed",
    "pole_height_min",
    "pole_height_max",
    "exit_margin",
    "outside_time_allowed",
    "uav_start_inset",
    "uav_collision_height",
    "touch_tolerance",
    "contact_tolerance",
)
"""Fields that must be >= 0."""

_INT_BOUNDS = (
    ("n_targets", 1, 64),
    ("n_obstacles", 0, 32),
    ("max_faults", 1, 2**31 - 1),
    ("contact_iterations", 1, 64),
)
"""Bounds of the counts, so that the world's arrays and a step's work stay bounded (the
contact passes run ``contact_iterations`` times over every pair of bodies)."""


@dataclass(frozen=True)
class MissionRules:
    """The constants of Mission 7 (``docs/rules.md``), SI units throughout.

    Every field is validated on construction; an invalid value raises ``ValueError``
    naming the field. Use :func:`get_rules` or :func:`dataclasses.replace` to derive a
    variant, e.g. ``dataclasses.replace(get_rules("firmware"), max_faults=3)``.
    """

    # --- arena and mission (docs/rules.md, "Arena and mission") ---
    arena_size: float = 20.0
    """Side of the square arena, m. The edges are at +/- arena_size / 2."""
    grid_spacing: float = 1.0
    """Spacing of the floor grid lines, m (drawn only)."""
    time_limit: float = 600.0
    """Length of a run, s (10 minutes)."""
    n_targets: int = 10
    """Number of target ground robots."""
    n_obstacles: int = 4
    """Number of obstacle robots."""
    target_start_radius: float = 1.0
    """Targets start evenly spaced on a circle of this radius about the centre, facing
    outward, m."""
    obstacle_circle_radius: float = 5.0
    """Obstacles start evenly spaced on, and drive clockwise around, a circle of this
    radius about the centre, m."""

    # --- target robot (docs/rules.md, "Target robot") ---
    target_speed: float = 0.33
    """Forward speed of a target, m/s."""
    target_radius: float = 0.17
    """Body radius of a target, m."""
    target_height: float = 0.1
    """Height of a target's top plate (the magnetic switch) above the floor, m."""
    noise_period: float = 5.0
    """Trajectory noise starts every this many seconds, start to start, s."""
    noise_duration: float = 0.85
    """Length of one trajectory-noise interval, s."""
    noise_wheel_offset_min: float = -0.032
    """Lower bound of the wheel-speed offset during noise, m/s (wheels at v +/- offset)."""
    noise_wheel_offset_max: float = 0.031
    """Upper bound of the wheel-speed offset during noise, m/s."""
    wheelbase: float = 0.258
    """Distance between the drive wheels, m (Create 1); turns the offset into a yaw rate
    2 * offset / wheelbase."""
    noise_turn_min: float | None = None
    """If set (with ``noise_turn_max``), the noise is a total turn uniform in
    [noise_turn_min, noise_turn_max] rad instead of the wheel-offset model."""
    noise_turn_max: float | None = None
    """Upper bound of the noise turn, rad (see ``noise_turn_min``)."""
    reverse_period: float = 20.0
    """A timed 180 deg reversal starts every this many seconds, s."""
    reverse_angle: float = math.pi
    """Clockwise turn of a reversal (timed or bumper), rad."""
    reverse_duration: float = 2.456
    """Time a reversal spin takes, s (Create 1: 73.3 deg/s)."""
    touch_angle: float = math.pi / 4
    """Clockwise turn caused by a top touch, rad."""
    touch_duration: float = 0.614
    """Time a top-touch spin takes, s (a quarter of the reversal)."""
    instant_turns: bool = False
    """If true every turn (noise, reversal, touch) is applied instantly, as the thesis'
    simulator rotates the velocity vector (equation 4.1); the durations are ignored."""
    bumper_half_angle: float = math.pi / 2
    """The front bumper spans +/- this angle about the heading, rad (the front half)."""

    # --- obstacle robot (docs/rules.md, "Obstacle robot") ---
    obstacle_speed: float = 0.33
    """Speed of an obstacle robot along its circle, m/s."""
    obstacle_radius: float = 0.17
    """Body radius of an obstacle robot (and of the cylinder its pole sweeps), m."""
    pole_height_min: float = 0.05
    """Lower bound of an obstacle's pole height, m (drawn per obstacle at reset)."""
    pole_height_max: float = 2.0
    """Upper bound of an obstacle's pole height, m."""

    # --- scoring and referee (docs/rules.md, "Scoring and exits") ---
    points_green: float = 2000.0
    """Points for each target that leaves through the team's green line."""
    points_other: float = -1000.0
    """Points for each target that leaves through any other edge."""
    exit_margin: float = 0.0
    """A target is out of play once its centre is this far beyond an edge line, m."""
    success_herded: int = 4
    """Targets across the green line needed for a successful mission."""

    # --- UAV rules (docs/rules.md, "UAV faults" and "UAV interactions") ---
    ceiling: float = 3.0
    """Flying above this altitude is a fault, m."""
    max_faults: int = 1
    """The run ends at this many faults (obstacle or pole contacts, ceiling, leaving the
    arena, UAV-UAV contact); the thesis ends it at the first. In 7b it is the UAV's own
    run unless ``fault_ends_match``."""
    outside_time_allowed: float = 0.0
    """Time the UAV may spend outside the arena before that is a fault, s."""
    uav_start_inset: float = 1.0
    """Each UAV starts on the floor at the middle of the edge opposite its green line,
    this far inside the arena, m."""
    uav_collision_height: float = 0.3
    """Two UAVs whose bodies overlap horizontally collide when their altitudes differ by
    less than this, m (7b)."""
    uav_collision_is_fault: bool = True
    """If true a UAV-UAV collision is a fault of both UAVs (counted toward
    ``max_faults``); if false it is only flagged (``Fault.UAV_COLLISION`` in
    ``uav_fault_flags`` and ``uav_uav_latch``), for envs that penalise it instead."""
    fault_ends_match: bool = False
    """With several UAVs (7b): if true, a UAV that reaches ``max_faults`` ends the run of
    every UAV; if false (each team's own run ends at its fault, as in 7a) it leaves the
    world from the next step on (no contact, touch, block or fault; its side's score
    stays as it was) and the run ends once every UAV has left. One UAV: the same."""

    # --- contact model (docs/rules.md, "Contact model"; thesis chapter 4) ---
    touch_tolerance: float = 0.05
    """The UAV's underside touches a top plate while within this height above it, m."""
    contact_tolerance: float = 1e-3
    """Bodies closer than the sum of their radii plus this are in contact (bumpers), m."""
    contact_iterations: int = 4
    """Passes of the pairwise push-apart projection per step."""

    name: str = field(default="custom", compare=False)
    """The preset this value came from (informational)."""

    def __post_init__(self) -> None:
        self._check_types()
        self._check_ranges()
        self._check_pairs()
        self._check_consistency()

    def _check_types(self) -> None:
        """Every field of its type (``TypeError``) and every number finite (``ValueError``)."""
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "name":
                if not isinstance(v, str):
                    raise TypeError(f"MissionRules.name must be a str, got {type(v).__name__}")
                continue
            if f.name in ("noise_turn_min", "noise_turn_max") and v is None:
                continue
            if f.name in _BOOL_FIELDS:
                if not isinstance(v, (bool, np.bool_)):
                    raise TypeError(f"MissionRules.{f.name} must be a bool, got {type(v).__name__}")
                continue
            if isinstance(v, (bool, np.bool_)):
                raise TypeError(f"MissionRules.{f.name} must be a number, got bool")
            if f.name in _INT_FIELDS and not isinstance(v, (int, np.integer)):
                raise TypeError(f"MissionRules.{f.name} must be an int, got {type(v).__name__}")
            if not isinstance(v, (int, float, np.integer, np.floating)):
                raise TypeError(f"MissionRules.{f.name} must be a number, got {type(v).__name__}")
            if not math.isfinite(float(v)):
                raise ValueError(f"MissionRules.{f.name} must be finite, got {v}")

    def _check_ranges(self) -> None:
        """Every number in its range on its own (``ValueError``)."""
        for name in _POSITIVE:
            if getattr(self, name) <= 0:
                raise ValueError(f"MissionRules.{name} must be > 0, got {getattr(self, name)}")
        for name in _NON_NEGATIVE:
            if getattr(self, name) < 0:
                raise ValueError(f"MissionRules.{name} must be >= 0, got {getattr(self, name)}")
        for name, lo, hi in _INT_BOUNDS:
            v = getattr(self, name)
            if not lo <= v <= hi:
                raise ValueError(f"MissionRules.{name} must be in [{lo}, {hi}], got {v}")

    def _check_pairs(self) -> None:
        """The bounds of each range in order, and what ``instant_turns`` needs (``ValueError``)."""
        if self.noise_wheel_offset_min > self.noise_wheel_offset_max:
            raise ValueError(
                "MissionRules.noise_wheel_offset_min must be <= noise_wheel_offset_max, got "
                f"{self.noise_wheel_offset_min} > {self.noise_wheel_offset_max}"
            )
        if (self.noise_turn_min is None) != (self.noise_turn_max is None):
            raise ValueError("MissionRules.noise_turn_min and noise_turn_max must be set together")
        if self.noise_turn_min is not None and self.noise_turn_min > self.noise_turn_max:
            raise ValueError(
                "MissionRules.noise_turn_min must be <= noise_turn_max, got "
                f"{self.noise_turn_min} > {self.noise_turn_max}"
            )
        if self.pole_height_min > self.pole_height_max:
            raise ValueError(
                "MissionRules.pole_height_min must be <= pole_height_max, got "
                f"{self.pole_height_min} > {self.pole_height_max}"
            )
        if self.noise_duration >= self.noise_period:
            raise ValueError(
                "MissionRules.noise_duration must be shorter than noise_period, got "
                f"{self.noise_duration} >= {self.noise_period}"
            )
        if not self.instant_turns:
            for name in ("reverse_duration", "touch_duration"):
                if getattr(self, name) <= 0:
                    raise ValueError(f"MissionRules.{name} must be > 0 unless instant_turns is set")

    def _check_consistency(self) -> None:
        """Reject values that are valid one by one but not together (``ValueError``
        naming every field involved)."""
        half = self.arena_size / 2
        n, m = self.n_targets, self.n_obstacles
        r_t, r_o = self.target_radius, self.obstacle_radius
        r_ts, r_oc = self.target_start_radius, self.obstacle_circle_radius
        _require(
            self.success_herded <= n,
            ("success_herded", "n_targets"),
            f"success_herded ({self.success_herded}) exceeds n_targets ({n})",
        )
        _require(
            self.success_herded >= 1,
            ("success_herded",),
            f"success_herded must be >= 1, got {self.success_herded}",
        )
        _require(
            self.grid_spacing <= self.arena_size,
            ("grid_spacing", "arena_size"),
            f"grid_spacing ({self.grid_spacing}) exceeds arena_size ({self.arena_size})",
        )
        _require(
            0.0 < self.bumper_half_angle <= math.pi,
            ("bumper_half_angle",),
            f"bumper_half_angle must be in (0, pi], got {self.bumper_half_angle}",
        )
        _require(
            self.ceiling > self.target_height + self.touch_tolerance,
            ("ceiling", "target_height", "touch_tolerance"),
            f"ceiling ({self.ceiling}) must be above the top plates' touch band "
            f"(target_height + touch_tolerance = {self.target_height + self.touch_tolerance})",
        )
        if not self.instant_turns:
            _require(
                self.reverse_duration < self.reverse_period,
                ("reverse_duration", "reverse_period", "instant_turns"),
                f"reverse_duration ({self.reverse_duration}) must be shorter than "
                f"reverse_period ({self.reverse_period}) unless instant_turns is set",
            )
        _require(
            self.uav_start_inset < half,
            ("uav_start_inset", "arena_size"),
            f"uav_start_inset ({self.uav_start_inset}) must be less than half of arena_size "
            f"({half}): the UAV would start at or beyond the centre",
        )
        _require(
            r_ts + r_t < half,
            ("target_start_radius", "target_radius", "arena_size"),
            f"target_start_radius + target_radius ({r_ts + r_t}) puts targets outside the "
            f"arena (half of arena_size: {half})",
        )
        _ring_fits(n, r_ts, r_t, ("n_targets", "target_start_radius", "target_radius"))
        if m >= 1:
            _require(
                r_oc + r_o <= half,
                ("obstacle_circle_radius", "obstacle_radius", "arena_size"),
                f"obstacle_circle_radius + obstacle_radius ({r_oc + r_o}) puts obstacles "
                f"outside the arena (half of arena_size: {half})",
            )
            _require(
                abs(r_oc - r_ts) >= r_t + r_o - 1e-12,
                (
                    "obstacle_circle_radius",
                    "target_start_radius",
                    "obstacle_radius",
                    "target_radius",
                ),
                f"obstacles on obstacle_circle_radius {r_oc} and targets on "
                f"target_start_radius {r_ts} overlap at the start (target 0 and obstacle 0 "
                f"share a ray: {abs(r_oc - r_ts):.4g} m apart, need {r_t + r_o:.4g})",
            )
        _ring_fits(m, r_oc, r_o, ("n_obstacles", "obstacle_circle_radius", "obstacle_radius"))

    # ------------------------------------------------------------------ derived values
    @property
    def half_size(self) -> float:
        """Distance from the centre to each edge line, m."""
        return self.arena_size / 2

    @property
    def noise_turn_range(self) -> tuple[float, float]:
        """(min, max) total heading change of one noise interval, rad (CCW positive).

        Wheel-offset model: yaw rate 2 * offset / wheelbase for ``noise_duration``, so the
        firmware's [-0.032, 0.031] m/s on a 0.258 m wheelbase gives about [-12.1, 11.7] deg.
        """
        if self.noise_turn_min is not None:
            return float(self.noise_turn_min), float(self.noise_turn_max)
        k = 2.0 * self.noise_duration / self.wheelbase
        return k * self.noise_wheel_offset_min, k * self.noise_wheel_offset_max

    @property
    def spin_rate(self) -> float:
        """Yaw rate of a reversal spin, rad/s (magnitude; the spin is clockwise)."""
        if self.instant_turns:
            return math.inf
        return self.reverse_angle / self.reverse_duration

    def replace(self, **changes) -> MissionRules:
        """A copy with ``changes`` applied (validated); the name becomes ``custom``."""
        changes.setdefault("name", "custom")
        return dataclasses.replace(self, **changes)

    def kernel_params(self) -> np.ndarray:
        """These rules as a one-element numpy record for the compiled kernels.

        The record's fields carry the same names as this dataclass (plus the derived
        ``noise_turn_lo``, ``noise_turn_hi``); a kernel reads ``p.target_speed``.
        """
        lo, hi = self.noise_turn_range
        values = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "name"}
        values.pop("noise_turn_min")
        values.pop("noise_turn_max")
        values["noise_turn_lo"] = lo
        values["noise_turn_hi"] = hi
        values["half_size"] = self.half_size
        values["instant_turns"] = 1.0 if self.instant_turns else 0.0
        values["uav_collision_is_fault"] = 1.0 if self.uav_collision_is_fault else 0.0
        values["fault_ends_match"] = 1.0 if self.fault_ends_match else 0.0
        dtype = np.dtype([(k, np.float64) for k in values])
        rec = np.zeros(1, dtype=dtype)
        for k, v in values.items():
            rec[0][k] = float(v)
        return rec


def _ring_fits(count: int, ring: float, radius: float, names: tuple[str, str, str]) -> None:
    """``ValueError`` naming ``names`` (count, ring radius, body radius) when ``count``
    bodies of ``radius`` m spaced evenly on a circle of ``ring`` m overlap their
    neighbours (chord 2 ring sin(pi / count) < 2 radius)."""
    if count < 2:
        return
    chord = 2.0 * ring * math.sin(math.pi / count)
    _require(
        chord >= 2.0 * radius - 1e-12,
        names,
        f"{count} bodies of {names[2]} {radius} overlap on a circle of {names[1]} {ring} "
        f"(neighbours {chord:.4g} m apart, need {2 * radius:.4g})",
    )


def _require(ok: bool, names: tuple[str, ...], why: str) -> None:
    """Raise ``ValueError`` naming the MissionRules fields ``names`` unless ``ok``."""
    if not ok:
        raise ValueError(f"MissionRules ({', '.join(names)}): {why}")


_FIRMWARE = MissionRules(name="firmware")

PRESETS: dict[str, MissionRules] = {
    "firmware": _FIRMWARE,
    "create2": dataclasses.replace(
        _FIRMWARE,
        name="create2",
        reverse_duration=2.150,
        touch_duration=2.150 / 4,
        wheelbase=0.235,
    ),
    "thesis": dataclasses.replace(
        _FIRMWARE,
        name="thesis",
        instant_turns=True,
        noise_turn_min=-math.radians(20.0),
        noise_turn_max=0.0,
    ),
    "rules_text": dataclasses.replace(
        _FIRMWARE,
        name="rules_text",
        noise_turn_min=-math.radians(20.0),
        noise_turn_max=math.radians(20.0),
    ),
}
"""The named rule sets; see the module docstring."""


def preset_names() -> list[str]:
    """Names accepted by :func:`get_rules`."""
    return list(PRESETS)


def get_rules(rules: str | MissionRules | None = None) -> MissionRules:
    """Resolve a preset name, a :class:`MissionRules`, or ``None`` (the default preset).

    Raises ``ValueError`` listing the valid names for an unknown preset and ``TypeError``
    for anything else.

    >>> get_rules().name, get_rules("thesis").name
    ('firmware', 'thesis')
    >>> get_rules("firmware").replace(max_faults=3).max_faults
    3
    >>> get_rules("fast")
    Traceback (most recent call last):
        ...
    ValueError: unknown rules preset 'fast'; valid presets: firmware, create2, thesis, rules_text
    """
    if rules is None:
        return _FIRMWARE
    if isinstance(rules, MissionRules):
        return rules
    if isinstance(rules, str):
        try:
            return PRESETS[rules]
        except KeyError:
            raise ValueError(
                f"unknown rules preset {rules!r}; valid presets: {', '.join(PRESETS)}"
            ) from None
    raise TypeError(f"rules must be a preset name or a MissionRules, got {type(rules).__name__}")

"""The Monte Carlo campaign spec: a dataclass loadable with ``yaml_load_typed``.

A campaign draws ``samples`` initial camera poses (relative to the goal camera) and
perturbations from the distributions below, with ``seed``; every sample is run for each of
``controllers`` on the same base scenario. Ranges are ``[low, high]`` and drawn uniformly
(``low == high`` fixes the value). See :mod:`nfvs_drake.campaigns.sampling` for how a
sample is drawn and when a start is rejected, and the README's *Monte Carlo campaigns*.

Like the scenario schema this module does not use ``from __future__ import annotations``:
``yaml_load_typed`` reads the fields' types at run time.
"""

import dataclasses as dc


class PoseMode:
    """How the initial rotation is applied (``initial_pose.mode``)."""

    ORBIT = "orbit"  # the camera turns about the target centroid: it keeps looking at the target
    FREE = "free"  # the camera turns about its own centre
    ALL = (ORBIT, FREE)


class AxisDistribution:
    """How the rotation axis is drawn (``initial_pose.axis``)."""

    UNIFORM = "uniform"  # uniform on the unit sphere (goal camera frame)
    OPTICAL_AXIS = "optical_axis"  # ±z of the goal camera
    FIXED = "fixed"  # ``initial_pose.fixed_axis``
    ALL = (UNIFORM, OPTICAL_AXIS, FIXED)


@dc.dataclass
class InitialPoseDistribution:
    """The initial camera pose X_GC(0) relative to the goal camera F*."""

    # ``orbit``: turn about the target centroid (the camera keeps facing the target);
    # ``free``: turn about the camera centre.
    mode: str = PoseMode.ORBIT
    # Rotation angle θ of X_GC(0), drawn uniformly in [low, high], deg (0 .. 180).
    rotation_deg: list[float] = dc.field(default_factory=lambda: [0.0, 150.0])
    # Rotation axis: ``uniform`` (on the sphere), ``optical_axis`` (±z) or ``fixed``.
    axis: str = AxisDistribution.UNIFORM
    # The axis for ``axis: fixed`` (goal camera frame; normalised).
    fixed_axis: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Translation added after the rotation, in the goal camera frame: component i is drawn
    # uniformly in [-translation_m[i], translation_m[i]], m.
    translation_m: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    # A start is feasible when every feature is at least this far inside the image bounds, px
    # (and every point in front of the camera, the camera on the board's printed side, inside
    # the workspace bound, and for the iiwa reachable).
    feature_margin_px: float = 10.0
    # A start is rejected (``oblique_view``) when the line of sight to the target's centroid
    # makes more than this angle with the board's normal, deg: a rendered tag seen more
    # obliquely is not detected. 90 = no limit.
    max_view_angle_deg: float = 90.0
    # Draws per sample before the campaign gives up (the spec's distributions are then
    # mostly infeasible: an error says so).
    max_attempts: int = 2000


@dc.dataclass
class PerturbationConfig:
    """What the planner and controller do not know exactly, per sample."""

    # Standard deviation σ of the pixel noise on every measured coordinate, px; σ > 0 makes
    # the camera a sampled one (camera.frame_rate_hz, sample-and-hold).
    pixel_noise_px: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    # Relative error of the focal lengths f·k_u and f·k_v in the controller's A (each drawn
    # independently), -.
    focal_length_error: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    # Offset of the controller's principal point, px (u and v drawn independently).
    principal_point_offset_px: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    # Relative error of the initial depth estimate: ẑ1*(0) = z1* (1 + e) (the baselines'
    # fixed depth estimate gets the same value). The default is the paper's tasks' 0.3 m for
    # z1* = 0.4 m.
    z1_hat_error: list[float] = dc.field(default_factory=lambda: [-0.25, -0.25])
    # Tilt of the board about a random axis in its plane through its centroid, deg; the prior
    # n* is not told (it stays the base scenario's).
    board_tilt_deg: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    # Discrete noise levels σ (px): when given, sample i uses level (i // variants) % levels
    # (an even sweep) and pixel_noise_px must stay [0, 0].
    pixel_noise_levels_px: list[float] = dc.field(default_factory=list)
    # Probability that a tag of an AprilTag board is missed in a frame (ideal camera), -.
    tag_dropout: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    # Frame rate of the camera, Hz; empty = camera_frame_rate_hz for every sample.
    frame_rate_hz: list[float] = dc.field(default_factory=list)
    # Size of the target: its points (or the board's tags, gaps and margin) scaled about the
    # target frame's origin by this factor, -.
    target_scale: list[float] = dc.field(default_factory=lambda: [1.0, 1.0])


@dc.dataclass
class CampaignVariant:
    """One setup a campaign compares (``variants``): a base scenario and an overlay on it."""

    # Short name (the ``variant`` column of results.csv, the summary's rows).
    name: str = "variant"
    # The base scenario: a built-in name or a scenario YAML (relative to the spec file);
    # empty = the spec's ``scenario``.
    scenario: str = ""
    # YAML mapping applied after the spec's overlay (e.g. the target kind, a filter), as text.
    overlay: str = ""


@dc.dataclass
class CampaignSpec:
    """One Monte Carlo campaign (see the module docstring)."""

    # Short name: output tables and the samples' scenario names.
    name: str = "campaign"
    # Free text: what the campaign asks.
    description: str = ""
    # The base scenario: a built-in name or a scenario YAML (relative to the spec file).
    scenario: str = "task4"
    # YAML mapping applied on top of the base scenario (e.g. speed limits, gains), as text.
    overlay: str = ""
    # Servo laws run on every sample: nf, ibvs, pbvs, 2.5d.
    controllers: list[str] = dc.field(default_factory=lambda: ["nf"])
    # What carries the camera: free_flying (ideal camera) or iiwa.
    robot: str = "free_flying"
    # Number of samples and the seed they are drawn with (sample i uses the generator
    # seeded by (seed, i): the same whatever the number of workers or the engine).
    samples: int = 100
    seed: int = 0
    # Simulated time of every run, s (large rotations need 12–16 s with the task-4 gains).
    duration_s: float = 20.0
    # Success: the true feature error (max over the 8 coordinates, px) ends and stays below this.
    success_threshold_px: float = 1.0
    # Workspace bound on the camera's distance from the goal camera, m (0 = none): a run
    # that leaves it ends as ``workspace_exceeded``.
    workspace_max_distance_m: float = 0.0
    # Measure the ideal camera's features at camera_frame_rate_hz with sample-and-hold even
    # without noise (always so when pixel noise can be > 0).
    sampled_camera: bool = False
    # Frame rate of the sampled camera, Hz.
    camera_frame_rate_hz: float = 30.0
    initial_pose: InitialPoseDistribution = dc.field(default_factory=InitialPoseDistribution)
    perturbations: PerturbationConfig = dc.field(default_factory=PerturbationConfig)
    # Setups to compare on the same distributions: sample i runs variant i % len(variants)
    # (each with every controller) on the draws of sample i // (variants × noise levels), so
    # that the variants see the same starts; empty = the one setup of ``scenario`` and ``overlay``.
    variants: list[CampaignVariant] = dc.field(default_factory=list)

    def is_sampled(self) -> bool:
        q = self.perturbations
        return (self.sampled_camera or max(q.pixel_noise_px) > 0 or max(q.pixel_noise_levels_px, default=0.0) > 0
                or max(q.tag_dropout) > 0 or bool(q.frame_rate_hz))

    def variant_of(self, index: int) -> CampaignVariant | None:
        """The variant sample ``index`` runs (None without variants)."""
        return self.variants[index % len(self.variants)] if self.variants else None

    def draw_index_of(self, index: int) -> int:
        """The index whose random draws sample ``index`` uses: the cells of a sweep (every
        variant × noise level) share their draws — the same starts and noise seeds — so the
        setups are compared on paired samples; ``index`` itself without a sweep."""
        return index // (max(len(self.variants), 1) * max(len(self.perturbations.pixel_noise_levels_px), 1))

    def noise_level_of(self, index: int) -> float | None:
        """The noise level of sample ``index`` (None without ``pixel_noise_levels_px``)."""
        levels = self.perturbations.pixel_noise_levels_px
        if not levels:
            return None
        return float(levels[(index // max(len(self.variants), 1)) % len(levels)])


__all__ = ["AxisDistribution", "CampaignSpec", "CampaignVariant", "InitialPoseDistribution", "PerturbationConfig", "PoseMode"]

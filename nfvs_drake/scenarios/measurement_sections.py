"""The measurement-side sections of a scenario: the feature filter between camera and
controller, and the n* estimator that decides the NF controller's re-plans. Dataclasses
loadable with ``pydrake.common.yaml.yaml_load_typed``, used by
:class:`~nfvs_drake.scenarios.schema.Scenario`.

No ``from __future__ import annotations``: ``yaml_load_typed`` reads the fields' types at run time.
"""

import dataclasses as dc

from ..core.normal_estimator_model import NormalEstimatorSettings
from ..kinds import FilterKind

_SETTINGS = NormalEstimatorSettings  # the estimator's defaults, defined once there


@dc.dataclass
class MeasurementFilterConfig:
    """The measurement filter (nfvs_drake.systems.FeatureKalmanFilter) between the camera's
    features and the servo controller; needs a camera measuring at its frame rate."""

    # ``none``: the controller sees every frame as measured; ``kalman``: a Kalman filter on
    # the 8 features, predicted with the commanded twist (uses the target's metric size).
    kind: str = FilterKind.NONE.value
    # Process noise q of the prediction (how far the features stray from the twist model), px²/s.
    process_noise_px2_per_s: float = 1.0
    # Standard deviation r of one frame's feature measurement, px.
    measurement_noise_px: float = 0.5


@dc.dataclass
class NormalEstimatorConfig:
    """The estimate of the plane normal n* fused over frames (nfvs_drake.core.normal_estimation):
    when the planner re-plans and with which normal."""

    # σ of each measured feature coordinate the estimator assumes when camera.pixel_noise_px is 0
    # (a noise-free simulation, or a real camera whose noise the scenario does not state), px.
    pixel_noise_px: float = _SETTINGS.pixel_noise_px
    # Confidence in n_star_prior: the 95 % cone about it, deg.
    prior_cone_deg: float = _SETTINGS.prior_cone_deg
    # A continuously measuring camera is fused at most once per this interval, s (a frame camera: every frame).
    continuous_frame_interval_s: float = 0.0333333333333
    # Frames whose best-determined decomposition has a wider 95 % cone than this are not fused, deg.
    max_frame_cone_deg: float = _SETTINGS.max_frame_cone_deg
    # Sequential test: allowance δ per frame and threshold τ of the evidence against the branch in use.
    evidence_allowance: float = _SETTINGS.evidence_allowance
    evidence_threshold: float = _SETTINGS.evidence_threshold
    # A re-plan within a branch: the plan's normal lies outside the estimate's region of this
    # χ²₂ level (18.42: probability 1e-4) and more than min_replan_deg from it.
    replan_chi2: float = _SETTINGS.replan_chi2
    min_replan_deg: float = _SETTINGS.min_replan_deg
    # Off by default: with an intrinsics error a pure rotation decomposes into a fictitious normal
    # that drifts slowly and looks precise (task 1 with a 3 % focal error re-planned with it and timed out).
    replan_within_branch: bool = _SETTINGS.replan_within_branch
    # ... and needs at least this many frames fused (one frame cannot show a constant normal).
    min_replan_frames: int = _SETTINGS.min_replan_frames
    # The calibration's 1σ uncertainty (relative focal lengths; principal point, px): a bias common
    # to successive frames' normals, added to the estimate's covariance in the re-plan test.
    focal_uncertainty: float = _SETTINGS.focal_uncertainty
    principal_point_uncertainty_px: float = _SETTINGS.principal_point_uncertainty_px


    def settings(self, pixel_noise_px: float, frame_interval_s: float) -> NormalEstimatorSettings:
        """The estimator's settings: this section's fields of the same names, with the pixel noise
        σ (px; 0 = exact features) and fusion interval (s) that the camera implies. Raises
        ValueError naming the field for a bad value."""
        derived = {"pixel_noise_px", "frame_interval_s"}
        shared = ({f.name for f in dc.fields(NormalEstimatorSettings)} & {f.name for f in dc.fields(self)}) - derived
        return NormalEstimatorSettings(**{name: getattr(self, name) for name in shared},
                                       pixel_noise_px=pixel_noise_px, frame_interval_s=frame_interval_s)

__all__ = ["MeasurementFilterConfig", "NormalEstimatorConfig"]

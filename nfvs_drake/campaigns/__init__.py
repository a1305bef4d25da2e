"""Monte Carlo campaigns: many runs of one base scenario over sampled initial poses and
perturbations (pixel noise, calibration error, ẑ1*(0) error, board tilt), for several
controllers, on local worker processes or a Dask cluster; success rates with Wilson
intervals. Entry point: ``nfvs-drake montecarlo SPEC.yaml --out DIR`` or :func:`run_campaign`."""

from .campaign import CampaignOutcome, run_campaign
from .dask_engine import DaskEngine
from .engine_error import CampaignEngineError
from .local_engine import LocalEngine
from .spec import CampaignSpec, InitialPoseDistribution, PerturbationConfig
from .spec_io import CampaignSpecError, load_spec
from .statistics import wilson_interval

__all__ = ["CampaignEngineError", "CampaignOutcome", "CampaignSpec", "CampaignSpecError", "DaskEngine",
           "InitialPoseDistribution", "LocalEngine", "PerturbationConfig", "load_spec", "run_campaign",
           "wilson_interval"]

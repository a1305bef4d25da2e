"""The error of an engine that cannot be used."""


class CampaignEngineError(RuntimeError):
    """The engine cannot be used (missing extra, unreachable scheduler, workers that cannot
    start); the message says why and what to do."""


__all__ = ["CampaignEngineError"]

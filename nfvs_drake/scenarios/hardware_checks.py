"""Checks of a scenario's ``hardware`` section (the LCM interface to a robot and a camera)."""

from __future__ import annotations

from .schema import Scenario

LCM_SCHEMES = ("udpm://", "memq://", "tcpq://")


def lcm_url_problem(url: str, where: str) -> str | None:
    """A one-line problem with the LCM URL ``url`` (named ``where``), else None."""
    if not isinstance(url, str) or not url.startswith(LCM_SCHEMES):
        return (f"{where} must be an LCM URL starting with {', '.join(LCM_SCHEMES)}, got {url!r} "
                "(e.g. udpm://239.241.129.92:20185?ttl=0, or memq:// within one process)")
    return None


def check_hardware(s: Scenario) -> str | None:
    h = s.hardware
    problem = lcm_url_problem(h.lcm_url, "hardware.lcm_url")
    if problem:
        return problem
    names = {"status_channel": h.status_channel, "command_channel": h.command_channel,
             "image_channel": h.image_channel}
    for field, name in names.items():
        if not isinstance(name, str) or not name.strip() or any(c.isspace() for c in name):
            return f"hardware.{field} must be a channel name without spaces, got {name!r}"
    if len(set(names.values())) < 3:
        return "hardware.status_channel, command_channel and image_channel must be three different channels"
    for field in ("command_period_s", "start_guard_s", "status_timeout_periods", "image_timeout_frames",
                  "joint_acceleration_limit_radps2", "first_message_timeout_s"):
        if not getattr(h, field) > 0:
            return f"hardware.{field} must be positive"
    if not 1.0 <= h.command_reach_periods <= 5.0:
        return ("hardware.command_reach_periods must be in [1, 5] (control periods of the velocity limit a command "
                "may lead the measured position)")
    if h.start_guard_s < 0.25:
        return ("hardware.start_guard_s must be >= 0.25 s: drake-iiwa-driver aborts on a command within 250 ms "
                "of its first status")
    if not h.max_image_bytes >= 1024:
        return "hardware.max_image_bytes must be >= 1024 (bytes)"
    return None


__all__ = ["LCM_SCHEMES", "check_hardware", "lcm_url_problem"]

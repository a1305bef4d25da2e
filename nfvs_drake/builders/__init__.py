"""Diagram builders: stations (what carries and measures the camera), the servo
controller, the loop that joins them by port name (see ``ports.py``), and the fused
free-flying loop that ``run`` simulates when it stands for that loop (``fused_loop.py``)."""

from .free_camera_scene import FreeCameraScene
from .free_flying_station import FreeFlyingStation, build_free_flying_station
from .fused_loop import FusedServoLoop, build_fused_loop, build_run_loop, fused_loop_applies
from .iiwa_station import IiwaStation, build_iiwa_station
from .loop import ServoLoop, build_loop, build_station
from .monitored_signals import MonitoredSample, MonitoredSignals
from .servo_controller import ServoController, build_servo_controller, make_controller, make_planner

__all__ = ["FreeCameraScene", "FreeFlyingStation", "FusedServoLoop", "IiwaStation", "MonitoredSample",
           "MonitoredSignals", "ServoController", "ServoLoop", "build_free_flying_station", "build_fused_loop",
           "build_iiwa_station", "build_loop", "build_run_loop", "build_servo_controller", "build_station",
           "fused_loop_applies", "make_controller", "make_planner"]

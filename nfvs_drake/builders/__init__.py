"""Diagram builders: stations (what carries and measures the camera), the servo
controller, and the loop that joins them by port name (see ``ports.py``)."""

from .free_camera_scene import FreeCameraScene
from .free_flying_station import FreeFlyingStation, build_free_flying_station
from .iiwa_station import IiwaStation, build_iiwa_station
from .loop import ServoLoop, build_loop, build_station
from .servo_controller import ServoController, build_servo_controller, make_controller, make_planner

__all__ = ["FreeCameraScene", "FreeFlyingStation", "IiwaStation", "ServoController", "ServoLoop",
           "build_free_flying_station", "build_iiwa_station", "build_loop", "build_servo_controller",
           "build_station", "make_controller", "make_planner"]

"""Where the modules of nfvs-drake 0.1 went in 0.2 (the layered package).

Importing an old module path raises ``ModuleNotFoundError`` with its replacement, instead
of a bare "No module named". ARCHITECTURE.md describes the layers.
"""

from __future__ import annotations

import importlib.abc
import sys

MOVED = {
    "nfvs_drake.camera_model": "nfvs_drake.core.camera_model",
    "nfvs_drake.rotations": "nfvs_drake.core.rotations",
    "nfvs_drake.homography": "nfvs_drake.core.homography (HomographyTracker was removed: it was unused)",
    "nfvs_drake.navigation_function": "nfvs_drake.core.navigation_function",
    "nfvs_drake.pose_image_map": "nfvs_drake.core.pose_image_map",
    "nfvs_drake.tracking_law": "nfvs_drake.core.tracking_law (tracking_law(estimator, features, ...) now takes "
                               "a HomographyEstimator first)",
    "nfvs_drake.time_scaling": "nfvs_drake.core.time_scaling",
    "nfvs_drake.baseline_laws": "nfvs_drake.core.baseline_laws (hbvs_twist is now hybrid_twist)",
    "nfvs_drake.marker_detection": "nfvs_drake.vision.marker_detection",
    "nfvs_drake.rendering": "nfvs_drake.vision.rendering (FreeCameraScene: nfvs_drake.builders.FreeCameraScene)",
    "nfvs_drake.robot_model": "nfvs_drake.robot.iiwa_model",
    "nfvs_drake.camera_pose_ik": "nfvs_drake.robot.camera_pose_ik",
    "nfvs_drake.joint_velocity": "nfvs_drake.robot.joint_velocity",
    "nfvs_drake.scenario": "nfvs_drake.scenarios",
    "nfvs_drake.free_flying_diagram": "nfvs_drake.builders (build_loop(scenario) builds any loop; "
                                      "make_planner / make_controller are there too)",
    "nfvs_drake.iiwa_diagram": "nfvs_drake.builders (build_loop, build_iiwa_station; MARKER_COLORS and "
                               "add_target_board: nfvs_drake.vision.target_board)",
    "nfvs_drake.simulation": "nfvs_drake.runs",
    "nfvs_drake.metrics": "nfvs_drake.runs.metrics",
    "nfvs_drake.plotting": "nfvs_drake.report.figures",
    "nfvs_drake.video": "nfvs_drake.report.video",
    "nfvs_drake.comparison": "nfvs_drake.report.comparison",
    "nfvs_drake.diagram_export": "nfvs_drake.report.diagram_export",
    "nfvs_drake.systems.baseline_controllers": "nfvs_drake.systems (BaselineController, GoalReference)",
}


class MovedModuleFinder(importlib.abc.MetaPathFinder):
    """Last on ``sys.meta_path``: reached only when no module of that name exists."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname in MOVED:
            raise ModuleNotFoundError(f"{fullname} moved in nfvs-drake 0.2: use {MOVED[fullname]}", name=fullname)
        return None


def install() -> None:
    if not any(isinstance(f, MovedModuleFinder) for f in sys.meta_path):
        sys.meta_path.append(MovedModuleFinder())


__all__ = ["MOVED", "MovedModuleFinder", "install"]

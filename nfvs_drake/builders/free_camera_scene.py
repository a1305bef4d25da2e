"""A scenario's target board seen by an RgbdSensor on a free-floating body: renders frames
at given camera poses, for calibration, detector tests and benchmarks."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from ..scenarios import Scenario
from ..vision.rendering import add_rgbd_sensor
from .scene_target import add_scenario_target


class FreeCameraScene:
    """``render(X_WC)`` → H×W×3 uint8 RGB of the scenario's board seen from the camera pose
    X_WC (camera axes +z forward, +x right, +y down). ``occluders``: extra visual geometry
    as (X_WO, shape, rgba) triples."""

    def __init__(self, scenario: Scenario, occluders=()):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        add_scenario_target(plant, scenario)
        for X_WO, shape, rgba in occluders:
            plant.RegisterVisualGeometry(plant.world_body(), X_WO, shape, f"occluder_{id(shape)}", np.asarray(rgba))
        body = plant.AddRigidBody("free_camera", SpatialInertia.SolidSphereWithMass(0.1, 0.02))
        plant.Finalize()
        self.plant, self.body = plant, body
        self.sensor = add_rgbd_sensor(builder, scene_graph, plant.GetBodyFrameIdOrThrow(body.index()),
                                      RigidTransform(), scenario.A(), scenario.camera.width, scenario.camera.height)
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self._plant_ctx = plant.GetMyContextFromRoot(self.context)
        self._sensor_ctx = self.sensor.GetMyContextFromRoot(self.context)

    def render(self, X_WC: RigidTransform) -> np.ndarray:
        self.plant.SetFreeBodyPose(self._plant_ctx, self.body, X_WC)
        img = self.sensor.color_image_output_port().Eval(self._sensor_ctx)
        return np.array(img.data[:, :, :3], copy=True)


__all__ = ["FreeCameraScene"]

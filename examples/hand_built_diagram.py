"""Build the visual-servo loop by hand with DiagramBuilder — the way a Drake user starts.

Wires NavigationFunctionPlanner, AdaptiveHomographyController and CameraKinematics for
the built-in task 4, simulates with Simulator, logs with VectorLogSink and plots the
feature error and the camera twist.

    python examples/hand_built_diagram.py --out out/hand_built.png
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator  # noqa: E402
from pydrake.systems.framework import DiagramBuilder  # noqa: E402
from pydrake.systems.primitives import LogVectorOutput  # noqa: E402

from nfvs_drake.core.navigation_function import NavigationFunction  # noqa: E402
from nfvs_drake.core.tracking_law import TrackingGains  # noqa: E402
from nfvs_drake.scenarios import builtin_scenarios  # noqa: E402
from nfvs_drake.systems import AdaptiveHomographyController, CameraKinematics, NavigationFunctionPlanner  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="out/hand_built.png")
    parser.add_argument("--duration", type=float, default=4.0)
    args = parser.parse_args()

    s = builtin_scenarios()["task4"]
    A, goal = s.A(), s.goal_features()
    g = s.gains

    builder = DiagramBuilder()
    nav = NavigationFunction(goal, g.K, g.kappa, s.image_bounds)
    planner = builder.AddSystem(NavigationFunctionPlanner(A, goal, s.n_star_prior, nav, g.k1))
    controller = builder.AddSystem(AdaptiveHomographyController(
        A, goal, s.n_star_prior, TrackingGains(tuple(g.K_v), tuple(g.K_omega), g.k2), s.z1_hat_initial_m))
    camera = builder.AddSystem(CameraKinematics(A, s.target_points_world(), s.X_WC_initial()))

    builder.Connect(camera.GetOutputPort("features"), planner.GetInputPort("features"))
    builder.Connect(camera.GetOutputPort("features"), controller.GetInputPort("features"))
    builder.Connect(planner.GetOutputPort("upsilon_d"), controller.GetInputPort("upsilon_d"))
    builder.Connect(planner.GetOutputPort("upsilon_d_dot"), controller.GetInputPort("upsilon_d_dot"))
    builder.Connect(controller.GetOutputPort("camera_twist"), camera.GetInputPort("camera_twist"))
    features_log = LogVectorOutput(camera.GetOutputPort("features"), builder, 0.01)
    twist_log = LogVectorOutput(controller.GetOutputPort("camera_twist"), builder, 0.01)
    diagram = builder.Build()

    simulator = Simulator(diagram)
    ApplySimulatorConfig(s.simulator, simulator)  # error-controlled RK3
    simulator.Initialize()  # the planner reads the first image here: p̄_d(0) = p̄(0)
    simulator.AdvanceTo(args.duration)

    ctx = simulator.get_context()
    f = features_log.FindLog(ctx)
    w = twist_log.FindLog(ctx)
    err = np.max(np.abs(f.data() - goal[:, None]), axis=0)
    print(f"final feature error after {args.duration} s: {err[-1]:.3g} px")

    fig, ax = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    ax[0].semilogy(f.sample_times(), err)
    ax[0].set_ylabel("max |p̄ − p̄*| [px]")
    ax[1].plot(w.sample_times(), w.data()[:3].T, label=["v_x", "v_y", "v_z"])
    ax[1].set_ylabel("v_c [m/s]")
    ax[1].set_xlabel("time [s]")
    ax[1].legend()
    fig.tight_layout()
    pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

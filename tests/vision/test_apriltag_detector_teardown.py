"""The tag detector is freed in the order the AprilTag C library needs: the detector (whose
destroy walks its tag families, apriltag_detector_clear_families) before the families. The
library binding's own __del__ frees the families first, a use-after-free (upstream
pupil-labs/apriltags#46) that segfaulted processes dropping detectors."""

import gc

from nfvs_drake.vision.apriltag_detection import _Detector


class _RecordingLib:
    def __init__(self, real, calls):
        self._real, self._calls = real, calls

    def __getattr__(self, name):
        real = getattr(self._real, name)
        if not name.endswith("_destroy"):
            return real
        calls = self._calls

        class _Fn:
            restype = None

            def __call__(self, *args):
                calls.append(name)
                return real(*args)
        return _Fn()


def test_the_detector_is_destroyed_before_its_tag_families():
    calls = []
    d = _Detector(families="tag36h11", nthreads=1, quad_decimate=2.0, refine_edges=1)
    d.libc = _RecordingLib(d.libc, calls)
    del d
    gc.collect()
    assert calls == ["apriltag_detector_destroy", "tag36h11_destroy"]


def test_many_detectors_are_built_used_and_dropped():
    import numpy as np
    image = (np.random.default_rng(0).random((120, 160)) * 255).astype(np.uint8)
    for _ in range(60):
        d = _Detector(families="tag36h11", nthreads=1, quad_decimate=2.0, refine_edges=1)
        assert d.detect(image) == []
        del d
    gc.collect()


def test_scenes_with_a_tag_detector_are_built_and_dropped_50_times_in_one_process():
    """The stress of issue 28 (a segfault within 25 drops with the library's teardown): 50
    free-camera AprilTag scenes, each with its TagBoardDetector, built, stepped and dropped."""
    from pydrake.systems.analysis import Simulator

    from nfvs_drake.builders import build_loop
    from nfvs_drake.scenarios import get_scenario

    for _ in range(50):
        loop = build_loop(get_scenario("apriltag_free"), log=False)
        sim = Simulator(loop.diagram)
        sim.Initialize()
        del sim, loop
        gc.collect()

"""The paper's mathematics in plain numpy (no Drake systems): pinhole model, rotations,
homography estimation and decomposition, navigation function, pose–image map, tracking
law, desired twist / time scaling, and the baseline laws. Everything here is tested
against independent truth (finite differences, ground-truth poses, OpenCV)."""

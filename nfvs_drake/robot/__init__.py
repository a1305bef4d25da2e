"""The arm that carries the camera: the shipped iiwa 14 model and its limits, camera-pose
inverse kinematics, and the limited twist-to-joint-velocity solver."""

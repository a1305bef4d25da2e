# Hand-eye calibration of the camera on the iiwa's flange: X_FC, the camera frame in the frame
# of iiwa_link_7 (translation m, rotation roll-pitch-yaw deg), as robot.camera_mount_file.
#   nfvs-drake run iiwa_apriltag --set 'robot.camera_mount_file: examples/calibration/camera_mount.yaml'
translation: [0.002, -0.001, 0.061]
rotation: {deg: [0.4, -0.3, 179.6]}

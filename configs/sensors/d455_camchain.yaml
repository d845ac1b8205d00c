# Intel RealSense D455 stereo (infrared) cameras, Kalibr camchain format.
# Intrinsics and radtan distortion from the paper's Table 3; 95 mm baseline.
# T_cam_imu: camera frame (z forward, x right, y down) from the IMU frame.
cam0:
  camera_model: pinhole
  intrinsics: [421.67055773095, 421.05204030899, 420.12834416868, 243.35375232525]
  distortion_model: radtan
  distortion_coeffs: [1.6686866642401e-3, -8.365170023851e-3, 6.3956192041132e-4, -5.319293698194e-4]
  resolution: [848, 480]
  timeshift_cam_imu: 0.0
  rostopic: /camera/infra1/image_rect_raw
  T_cam_imu:
    - [1.0, 0.0, 0.0, 0.0302]
    - [0.0, 1.0, 0.0, -0.0074]
    - [0.0, 0.0, 1.0, -0.0160]
    - [0.0, 0.0, 0.0, 1.0]
cam1:
  camera_model: pinhole
  intrinsics: [423.09967224877, 422.55428648402, 420.35236798662, 242.72487054559]
  distortion_model: radtan
  distortion_coeffs: [9.8558384426151e-4, -4.218173929427e-3, 1.0220456909956e-3, -1.450676474277e-3]
  resolution: [848, 480]
  timeshift_cam_imu: 0.0
  rostopic: /camera/infra2/image_rect_raw
  T_cn_cnm1:
    - [1.0, 0.0, 0.0, -0.095]
    - [0.0, 1.0, 0.0, 0.0]
    - [0.0, 0.0, 1.0, 0.0]
    - [0.0, 0.0, 0.0, 1.0]

0# xr_headset: a canted fisheye stereo pair of an XR headset, numbers chosen to look like
# current inside-out tracking headsets (not any one product's calibration): 640x480 equidistant
# (Kannala-Brandt) cameras with 108 x 82 degrees of view each, each turned 20 degrees outward,
# 10 cm apart. The IMU frame is x right, y up, z backward (towards the wearer).
cam0:
  T_cam_imu:
    - [0.939692620785908, 0.0, -0.342020143325669, 0.043564429606039]
    - [0.0, -1.0, 0.0, 0.0]
    - [-0.342020143325669, 0.0, -0.939692620785908, -0.026497933374143]
    - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [1]
  camera_model: pinhole
  distortion_coeffs: [-0.0121, 0.0042, -0.0015, 0.0002]
  distortion_model: equidistant
  intrinsics: [340.0, 340.0, 319.5, 239.5]
  resolution: [640, 480]
  rostopic: /cam0/image_raw
  timeshift_cam_imu: 0.0
cam1:
  T_cam_imu:
    - [0.939692620785908, 0.0, 0.342020143325669, -0.043564429606039]
    - [0.0, -1.0, 0.0, 0.0]
    - [0.342020143325669, 0.0, -0.939692620785908, -0.026497933374143]
    - [0.0, 0.0, 0.0, 1.0]
  T_cn_cnm1:
    - [0.766044443118978, 0.0, -0.64278760968654, -0.093969262078591]
    - [0.0, 1.0, 0.0, 0.0]
    - [0.64278760968654, 0.0, 0.766044443118978, -0.034202014332567]
    - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [0]
  camera_model: pinhole
  distortion_coeffs: [-0.0121, 0.0042, -0.0015, 0.0002]
  distortion_model: equidistant
  intrinsics: [340.0, 340.0, 319.5, 239.5]
  resolution: [640, 480]
  rostopic: /cam1/image_raw
  timeshift_cam_imu: 0.0

# General sensor definitions.
sensor_type: camera
comment: VI-Sensor cam0 (MT9M034)
# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [0.014865542982048563, -0.999880929698284, 0.004140296794206974, -0.0216401454975,
         0.9995572490081694, 0.014967213324960649, 0.025715529947981965, -0.064676986768,
         -0.025774436697419814, 0.0037561883579469834, 0.9996607271779513, 0.00981073058949,
         0, 0, 0, 1]

# Camera specific definitions.
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]


T_BS: {data: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [458, 457, 367, 248]
distortion_model: radtan
distortion_coefficients: [0, 0, 0, 0]

# IMU preset `ideal`: a perfect IMU, for follow mode and for checking a
# pipeline against the closed form. No figure is given, so every error term
# is zero on every axis: white noise, turn-on bias, bias instability,
# scale factor, misalignment, g-sensitivity (and no quantization).
# imu/data then equals the specific force and angular rate of the truth.
name: ideal
description: Perfect IMU (every error term zero)
sources:
  - "none: the zero-error reference"

# The estimator's IMU model set to the Xsens MTi preset's datasheet (sim/imu.py: IMU_PRESETS
# "mti"): white noise densities, the bias random walk whose Allan minimum is the bias
# instability, and the turn-on bias as the biases' initial 1σ.  For a scenario whose sensors
# carry that unit (`sensors: {imu: {preset: mti}}`): `icedock run MISSION --scenario FILE
# --localization docs/localization_eval/mti_imu.yaml` (docs/run.md, docs/sensors.md).
imu:
  gyro_noise_density: 1.22e-4     # rad/s/√Hz: 0.007 °/s/√Hz
  gyro_bias_walk: 1.67e-5         # rad/s²/√Hz: from the 10 °/h bias instability
  gyro_bias_sigma: 3.49e-3        # rad/s: 0.2 °/s
  accel_noise_density: 1.18e-3    # m/s²/√Hz: 0.12 mg/√Hz
  accel_bias_walk: 6.37e-5        # m/s³/√Hz: from the 0.03 mg bias instability
  accel_bias_sigma: 4.9e-2        # m/s²: 5 mg

# The estimator's IMU model set to the simulated unit's datasheet (sim/imu.py: IMU_PRESETS
# "kvh1750"): white noise densities, the bias random walk whose Allan minimum is the bias
# instability, and the turn-on bias as the biases' initial 1σ.  For `icedock replay LOG
# --config docs/localization_eval/kvh1750_imu.yaml` (docs/localization_eval.md).
imu:
  gyro_noise_density: 3.39e-6     # rad/s/√Hz: 0.7 °/h/√Hz
  gyro_bias_walk: 1.5e-8          # rad/s²/√Hz
  gyro_bias_sigma: 4.85e-6        # rad/s: 1 °/h
  accel_noise_density: 1.18e-3    # m/s²/√Hz: 0.12 mg/√Hz
  accel_bias_walk: 1.77e-4        # m/s³/√Hz
  accel_bias_sigma: 9.8e-3        # m/s²: 1 mg

"""What `wallbot calibrate` offers, importable without JAX or the toolbox (its --help reads it): the
measured folder's index file, the estimates it can fit (study/calibrate.KNOBS, in this order) and
the fit's defaults."""

RUNS_TOML = "runs.toml"
ESTIMATES = ("full_torque_error_deg", "friction", "lip_gap_um")
BIN_S = 0.25  # the runs are compared as means over bins this long (the model's contacts jitter step to step)
MAX_ITERS = 15  # Levenberg-Marquardt iterations at most
JITTER_REPLICAS = 8  # runs that measure the model's own jitter, at the start and at the fit
RESTARTS = 2  # fits started again where the first leaves a run unexplained
PREDICTED = ("climb_speed_m_s", "mean_power_w")  # what the fit predicts at the angles not measured, with 95 % intervals

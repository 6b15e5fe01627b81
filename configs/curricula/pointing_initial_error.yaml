# Curriculum over Pointing's initial error (train.py --curriculum, agents/curriculum.py):
# the initial attitude error and rate ranges grow linearly from small ones to the task's full
# ones (configs/tasks/pointing.yaml: 90 deg, 0.5 deg/s) over the first 500k training steps, then
# stay full. Measured against no curriculum at equal steps in docs/training.md ("Comparisons").
interpolate: linear
points:
  - {step: 0, initial_error_max_deg: 10.0, initial_rate_max_deg_s: 0.05}
  - {step: 500000, initial_error_max_deg: 90.0, initial_rate_max_deg_s: 0.5}

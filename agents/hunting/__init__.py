"""Hunting (paper 5.2): target prediction, intercept base point, potential points, assignment.

Pure functions and one sans-IO planner (`leader.HuntPlanner`); nothing here
reads a clock or does I/O. Modules, one job each:

- `prediction`: polynomial / constant-velocity fits of the target's track (5.2.1)
- `prediction_eval`: synthetic target paths and the RMSE comparison of the two
- `intercept`: bang-bang reach times t_d, t_phi and the encounter/base point (5.2.2)
- `formation`: `HuntingConfig`, potential points on the circle, capacity, validation (5.2.3)
- `assignment`: polar-order and bottleneck-optimal assignment of AUVs to points
- `leader`: replanning (`HuntPlanner`) and the follower's `goal_for`
"""

"""Hunting (paper 5.2): target prediction, intercept base point, potential points, assignment.

Pure functions and sans-IO objects; nothing here reads a clock or does I/O.
Modules, one job each:

- `prediction`: polynomial / constant-velocity fits of the target's track (5.2.1)
- `prediction_eval`: synthetic target paths and the RMSE comparison of the two
- `intercept`: bang-bang reach times t_d, t_phi and the encounter/base point (5.2.2)
- `formation`: `HuntingConfig`, potential points on the circle, capacity, validation (5.2.3)
- `assignment`: polar-order and bottleneck-optimal assignment of AUVs to points
- `ring`: the earliest ring every member can close in time (`earliest_ring`)
- `ring_choice`: which ring a replan lays, paper base point or slots, kept or new
  (`RingChooser`, its `RingContext`)
- `replan`: when the leader replans and why (`ReplanPolicy`)
- `leader`: the leader's replanning (`HuntPlanner`), composing the modules above
- `follower`: each AUV's goal under the replicated plan (`goal_for`, `SlotGoal`)
- `strategy`: the methods' hunting strategies, tracking and CPPPEA, as objects
  (`Strategy`, `build_strategy`)
"""

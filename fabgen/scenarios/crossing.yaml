# A user scenario for the Panda (format: fabgen/scenarios/files.py) with moving obstacles, one of each motion:
# a sphere sweeping past the hand at the goal at constant velocity (at t = 4 s), one circling above the goal,
# one moving back and forth below it. The planner sees their true position, velocity and acceleration each control period
# (`--observe position`: finite-difference estimates of the positions only).
#   fabgen sim generated/panda --scenario fabgen/scenarios/crossing.yaml
name: crossing
duration: 20.0
goal:
  position: [0.6, 0.0, 0.55]
  direction: [1.0, 0.0, 0.0]
obstacles:
  - {position: [0.5, -0.8, 0.62], radius: 0.06, motion: {type: linear, velocity: [0.0, 0.2, 0.0]}}
  - {position: [0.75, 0.0, 0.85], radius: 0.05,
     motion: {type: circular, center: [0.6, 0.0, 0.85], axis: [0, 0, 1], angular_velocity: 0.8}}
  - {position: [0.6, -0.3, 0.35], radius: 0.06,
     motion: {type: back_and_forth, direction: [1, 0, 0], amplitude: 0.15, period: 6.0}}

# A user scenario for the Panda (format: fabgen/scenarios/files.py) with boxes and a plane: reach between the two
# boards of a shelf (boxes: centre, half extents, yaw) next to a wall (the half-space y >= -0.4:
# normal . p >= offset). The shipped specs have one plane slot: a table the planner sees would be a second plane.
#   fabgen sim generated/panda --scenario fabgen/scenarios/shelf_and_wall.yaml
name: shelf_and_wall
duration: 20.0
goal:
  position: [0.62, -0.1, 0.4]
  direction: [1.0, 0.0, 0.0]
boxes:
  - {center: [0.65, -0.1, 0.21], half_extents: [0.15, 0.25, 0.01], yaw: 0.0}
  - {center: [0.65, -0.1, 0.6], half_extents: [0.15, 0.25, 0.01], yaw: 0.0}
planes:
  - {normal: [0, 1, 0], offset: -0.4}

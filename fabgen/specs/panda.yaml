# Franka Panda: the collision setup of the paper's experiments (optuna_fabrics), plus two spheres that
# cover panda_link5.
name: panda
robot: panda
joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
locked: {panda_finger_joint1: 0.0, panda_finger_joint2: 0.0}
collision_spheres:
  - {link: panda_link4, radius: 0.1}
  - {link: panda_link5, radius: 0.08}
  - {link: panda_link7, radius: 0.08}
  - {link: panda_link8, radius: 0.1}
  - {link: panda_hand, radius: 0.08}
  # beyond the paper's five: panda_link5's wrist-side hump reaches 0.13 m from the link origin, outside
  # the 0.08 m sphere; these two cover it (without them the mesh touches obstacles on the table)
  - {link: panda_link5, radius: 0.06, offset: [0, 0.075, 0]}
  - {link: panda_link5, radius: 0.065, offset: [0, 0.03, -0.16]}
  # self-collision only: the upper arm, which the hand must not hit
  - {link: panda_link2, radius: 0.1, obstacles: false}
self_collision_pairs:
  - [panda_hand, panda_link2]
  - [panda_hand, panda_link4]
max_obstacles: 10
# the table top (a plane) and a shelf (four boxes) of the table and shelf scenarios
max_planes: 1
max_boxes: 4
goal:
  link: panda_hand
  orientation: {axis: [0, 0, 1], length: 0.1}
leaves: {joint_limits: true, obstacles: true, self_collision: true}

"""ROS 2 for fabgen (the extra ``fabgen[ros]``): the planner as a node on a robot's topics, and a simulated robot on
the same topics.

Modules: :mod:`.parameters` (the bridge's ROS parameters, defined once), :mod:`.core` (the bridge's logic without
ROS: state, goal and world in, one safe command out), :mod:`.node` (``fabgen ros``, the rclpy node around it),
:mod:`.sim` (``fabgen ros-sim``: the MuJoCo episode behind the topics), :mod:`.cli`. Only :mod:`.node` and
:mod:`.sim` import rclpy; nothing here is imported by the rest of fabgen except the CLI's parsers.
"""

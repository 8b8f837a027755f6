"""ROS 2 for fabgen (the extra ``fabgen[ros]``): the planner as a node on a robot's topics, and a simulated robot on
the same topics.

Modules: :mod:`.parameters` (the bridge's ROS parameters, defined once), :mod:`.core` (the bridge's logic without
ROS: state, goal and world in, one safe command out), :mod:`.node` (``fabgen ros``, the rclpy node around it),
:mod:`.sim` (``fabgen ros-sim``: the MuJoCo episode behind the topics), :mod:`.tuning` (``fabgen tune --backend
ros``), :mod:`.cli`. Only :mod:`.node`, :mod:`.sim` and :mod:`.tuning` import rclpy; the rest of fabgen imports
this package only from its command line (``fabgen.cli`` the parsers, ``fabgen.tune.cli`` the tuning backend, on
use).
"""

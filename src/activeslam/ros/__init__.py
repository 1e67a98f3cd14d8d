"""ROS 2 bridge: the simulator and a trained agent as ROS 2 nodes, MCAP recordings.

``activeslam ros sim`` (:mod:`.sim_node`) runs one simulated robot and its SLAM as a
node; ``activeslam ros agent`` (:mod:`.agent_node`) runs a trained actor on depth
images; :mod:`.record` writes the same topics to an MCAP file without ROS
(``activeslam explore --record``). The interface (topics, types, frames, rates) is
:mod:`.topics`; the messages are built as plain dicts in :mod:`.messages`. Importing
this package imports neither rclpy nor torch (docs/ros.md).
"""

__all__: list[str] = []

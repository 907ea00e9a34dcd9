"""Who may publish on a topic: attribution of commands by the ROS graph.

Rclpy does not tell a subscriber which publisher sent a message, so a stage that must follow one
node only checks the graph: every publisher on the topic must be that node (name and namespace)
and the subscription must be matched to no more writers than those. Anything else means another
command source is on the topic; it has to go through a mux upstream instead.
"""
from __future__ import annotations

from typing import Optional

from rclpy.node import Node
from rclpy.subscription import Subscription

__all__ = ['foreign_publisher']


def foreign_publisher(node: Node, sub: Subscription, expected: str) -> Optional[str]:
    """The name of a publisher on ``sub`` other than node ``expected``; None when there is none.

    The expected node is looked up in ``node``'s namespace.
    """
    ns = node.get_namespace()
    ours = 0
    for info in node.get_publishers_info_by_topic(sub.topic_name):
        if info.node_name != expected or info.node_namespace != ns:
            return f'{info.node_namespace.rstrip("/")}/{info.node_name}'
        ours += 1
    if sub.get_publisher_count() > ours:
        return '(a publisher not yet in the ROS graph)'
    return None

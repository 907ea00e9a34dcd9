"""ROS plumbing every headchair package shares; no node, topic name or parameter lives here.

Modules: ``process`` (one process's rclpy life), ``params`` (parameter descriptors), ``qos``
(the QoS of every contract topic), ``stamps`` (header stamps to and from seconds).
"""
